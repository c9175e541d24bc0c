"""How a command-line tool ends: a diagnosed bad input is one line on stderr, a bug keeps its traceback.

The package and the tools raise `ValueError` / `FileNotFoundError` (and the other `OSError`s of a path) with a
message that names the file and the problem. Shown as a traceback, that message is buried under frames that
say nothing to a user. `run_tool` prints it as `error: <message>` and exits with 2 (argparse's code for bad
arguments). Whether an error was diagnosed is decided by where it was raised: in this package or in the
tool's own file. The same types raised inside numpy, torch or mmengine are not diagnoses of ours and keep
their traceback, as does every other exception.

Imports nothing beyond the standard library: the tools call it before torch is loaded.
"""
import os
import sys
from typing import Callable, Optional, Sequence

BAD_INPUT_EXIT_CODE = 2
_DIAGNOSED_TYPES = (ValueError, FileNotFoundError, FileExistsError, IsADirectoryError, NotADirectoryError,
                    PermissionError)
_PACKAGE_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _raised_in(err: BaseException, folders: Sequence[str]) -> bool:
    """Whether the innermost frame of `err`'s traceback is a file under one of `folders`."""
    tb = err.__traceback__
    if tb is None:
        return False
    while tb.tb_next is not None:
        tb = tb.tb_next
    path = os.path.abspath(tb.tb_frame.f_code.co_filename)
    return any(os.path.commonpath([path, folder]) == folder for folder in folders)


def diagnosed_message(err: BaseException, tool_file: str) -> Optional[str]:
    """The one-line message of a diagnosed bad input, or None for anything else (a bug).

    Args:
        err: the exception that ended the tool.
        tool_file: the tool's own script (its raises are diagnoses too).
    """
    if not isinstance(err, _DIAGNOSED_TYPES):
        return None
    if not _raised_in(err, [_PACKAGE_DIR, os.path.abspath(tool_file)]):
        return None
    return " ".join(str(err).split())


def run_tool(main: Callable[[], object]) -> None:
    """Runs a tool's `main()` and exits: 0, or `main`'s int; 2 with `error: <message>` for a bad input.

    Args:
        main: the tool's entry point, called without arguments (it reads sys.argv).
    """
    try:
        result = main()
    except Exception as err:  # noqa: BLE001  (re-raised unless it is a diagnosis)
        message = diagnosed_message(err, main.__code__.co_filename)
        if message is None:
            raise
        print(f"error: {message}", file=sys.stderr)
        sys.exit(BAD_INPUT_EXIT_CODE)
    sys.exit(result if isinstance(result, int) else 0)

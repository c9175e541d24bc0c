"""How a command-line tool ends: a diagnosed bad input is one line on stderr, a bug keeps its traceback.

The package and the tools raise `ValueError` / `FileNotFoundError` (and the other `OSError`s of a path) with a
message that names the file and the problem. Shown as a traceback, that message is buried under frames that
say nothing to a user. `run_tool` prints it as `error: <message>` and exits with 2 (argparse's code for bad
arguments). Whether an error was diagnosed is decided by where it was raised: in this package or in the
tool's own file. The same types raised inside numpy, torch or mmengine are not diagnoses of ours and keep
their traceback, as does every other exception.

Two kinds are diagnosed wherever they were raised, since they say nothing about the code: a full disk or
quota (ENOSPC, EDQUOT) and a refused write (EACCES, EPERM, EROFS), e.g. inside mmengine's log or vis backend.
Their line names the path (else the tool's declared output folder), what is complete on disk and how to go
on (`runtime.output_record`); a work dir held by another run (`runtime.work_dir_hold`) is a diagnosis too.

Imports nothing beyond the standard library and two runtime modules that import nothing else either: the
tools call it before torch is loaded.
"""
import errno
import os
import sys
from typing import Callable, Optional, Sequence

from rgd3d_plugin.runtime.output_record import NO_SPACE_ERRNOS, declared_outputs, is_storage_error, last_published
from rgd3d_plugin.runtime.work_dir_hold import WorkDirBusyError

BAD_INPUT_EXIT_CODE = 2
_DIAGNOSED_TYPES = (ValueError, FileNotFoundError, FileExistsError, IsADirectoryError, NotADirectoryError,
                    PermissionError, WorkDirBusyError)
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


def _saved_last() -> str:
    """What is complete on disk: the tool's own account, else the last file it completed, else nothing."""
    outputs = declared_outputs()
    if outputs is not None and outputs.saved_last is not None:
        try:
            account = outputs.saved_last()
        except Exception as err:  # noqa: BLE001 (the disk error is the message; this is only a detail)
            account = f"what was saved could not be read ({type(err).__name__}: {err})"
        if account:
            return account
    published = last_published()
    return f"the last file saved completely is {published}" if published else "nothing of this run is complete"


def storage_message(err: OSError) -> str:
    """The one line of an out-of-space or refused-write error: the path, what was saved last, how to go on."""
    outputs = declared_outputs()
    path = err.filename or (f"the outputs in {outputs.where}" if outputs is not None else "an output")
    name = errno.errorcode.get(err.errno, str(err.errno))
    fix = "free some space" if err.errno in NO_SPACE_ERRNOS else "make it writable (or choose another folder)"
    how = outputs.how_to_continue if outputs is not None else "rerun the same command"
    return f"{path}: {err.strerror or os.strerror(err.errno)} ({name}). Saved: {_saved_last()}. To go on, {fix}, " \
           f"then {how}."


def diagnosed_message(err: BaseException, tool_file: str) -> Optional[str]:
    """The one-line message of a diagnosed bad input or storage error, or None for anything else (a bug).

    Args:
        err: the exception that ended the tool.
        tool_file: the tool's own script (its raises are diagnoses too).
    """
    if is_storage_error(err):
        return " ".join(storage_message(err).split())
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

"""Replacing a file whole or not at all: the one write behind every result, JSON and checkpoint file.

The content goes to a new temporary file in the destination's folder (same file system, so the rename
is atomic on POSIX), is flushed and fsynced, and is renamed onto the destination; the folder is then
fsynced so that the rename itself survives a power loss. A reader, or a rerun after a kill at any
moment, sees the old file or the complete new one, never a truncated one; a failed write removes its
temporary file. No torch or mmengine import: tools use it before torch is loaded.
"""
import os
import secrets
from typing import BinaryIO, Callable, Union

from rgd3d_plugin.runtime.output_record import note_published

Content = Union[str, bytes, Callable[[BinaryIO], None]]


def publish(written_path: str, path: str) -> None:
    """Flushes the complete file `written_path` to disk and renames it to `path` in one atomic step.

    Args:
        written_path: a fully written file in the same folder (file system) as `path`.
        path: the destination; an existing file there is replaced.
    """
    with open(written_path, "rb") as f:
        os.fsync(f.fileno())
    os.replace(written_path, path)
    folder = os.open(os.path.dirname(os.path.abspath(path)), os.O_RDONLY)
    try:
        os.fsync(folder)  # make the rename itself durable
    finally:
        os.close(folder)
    note_published(path)


def _new_temporary(path: str):
    """(name, binary file object) of a new file beside `path`; mode 0o666 less the umask, like `open(path, 'w')`."""
    folder, name = os.path.split(os.path.abspath(path))
    while True:
        temporary = os.path.join(folder, f".{name}.{secrets.token_hex(6)}.tmp")
        try:
            fd = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:  # a name another writer drew at the same moment: draw again
            continue
        return temporary, os.fdopen(fd, "wb")


def atomic_write(path: Union[str, os.PathLike], content: Content) -> None:
    """Writes `content` to `path` atomically and durably (temporary file, fsync, rename, folder fsync).

    Args:
        path: the destination file; its folder must exist. An existing file is replaced.
        content: text (written as UTF-8), bytes, or a function that writes into the binary file object
            it is given (e.g. `lambda f: torch.save(obj, f)`).

    Raises:
        TypeError: if `content` is none of these; nothing is written.
        OSError: if the folder is missing or not writable, or the disk is full; `path` is left as it was, and
            the error names it when the system did not (a failed `write` names no file).
    """
    path = os.fspath(path)
    if not isinstance(content, (str, bytes)) and not callable(content):
        raise TypeError(f"atomic_write({path!r}): content must be str, bytes or a function of a binary file, "
                        f"got {type(content).__name__}")
    temporary, f = _new_temporary(path)
    try:
        with f:
            if callable(content):
                content(f)
            else:
                f.write(content.encode("utf-8") if isinstance(content, str) else content)
        publish(temporary, path)
    except BaseException as err:  # an interrupt too: never leave the temporary file behind
        if os.path.exists(temporary):
            os.remove(temporary)
        if isinstance(err, OSError) and err.filename is None:
            err.filename = path
        raise

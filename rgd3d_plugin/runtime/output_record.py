"""What a tool writes and what it has saved completely so far: the facts behind a full-disk error's message.

When a tool's write fails for lack of space or permission, its user needs three things: which path, what is
safely on disk, and how to go on. The tool declares where its outputs go and how to continue
(`declare_outputs`), with a function that tells what was saved last (for training: the newest complete
checkpoint, read from the work dir when asked); `runtime.atomic_write.publish` notes every file it completes
(`note_published`), the fallback for tools that declare nothing more. `rgd3d_plugin.cli.errors.run_tool`
reads both. One record per process (a tool is one process). No torch or mmengine import.
"""
import errno
from typing import Callable, NamedTuple, Optional

NO_SPACE_ERRNOS = (errno.ENOSPC, errno.EDQUOT)
NOT_ALLOWED_ERRNOS = (errno.EACCES, errno.EPERM, errno.EROFS)


def is_storage_error(err: BaseException) -> bool:
    """Whether `err` is a full disk or quota, or a refused write: the machine's state, never a bug."""
    return isinstance(err, OSError) and err.errno in NO_SPACE_ERRNOS + NOT_ALLOWED_ERRNOS


class Outputs(NamedTuple):
    """A tool's outputs.

    Fields:
        where: the folder (or file) its outputs go to.
        how_to_continue: what to do once space or permissions are fixed, e.g. "rerun the same command
            with --resume auto".
        saved_last: a function giving a sentence on what is complete on disk (e.g. "the last complete
            checkpoint is .../epoch_3.pth"), or None when it knows of nothing; called only on an error.
    """
    where: str
    how_to_continue: str
    saved_last: Optional[Callable[[], Optional[str]]] = None


_declared: Optional[Outputs] = None
_published: Optional[str] = None


def declare_outputs(where: str, how_to_continue: str = "rerun the same command",
                    saved_last: Optional[Callable[[], Optional[str]]] = None) -> None:
    """Declares this process's outputs (the last declaration wins)."""
    global _declared
    _declared = Outputs(where, how_to_continue, saved_last)


def declared_outputs() -> Optional[Outputs]:
    """The outputs declared by the running tool, or None."""
    return _declared


def note_published(path: str) -> None:
    """Records that `path` was just written completely (called by `runtime.atomic_write.publish`)."""
    global _published
    _published = path


def last_published() -> Optional[str]:
    """The file this process completed last through `runtime.atomic_write`, or None."""
    return _published

"""One run per work dir: a run holds its work dir while it lives, and a second run on it is refused.

The hold is an exclusive `fcntl.flock` on `<work dir>/.rgd3d_run.lock`, which the kernel releases when the
holding process ends in any way (exit, exception, SIGKILL; a power cut leaves no process at all), so no hold
outlives its run and nothing has to be cleaned up before `--resume auto`. The lock file also names the run
that holds it (pid, host, start time, command), for the message of the refused one; it is never deleted (a
deleted lock file would let two runs lock two different files). A DDP run takes the hold once, on rank 0:
the other ranks belong to the same run. No torch or mmengine import: the tools take the hold before anything
is built.
"""
import contextlib
import fcntl
import json
import os
import socket
import sys
import time
from typing import Iterator, Optional, Sequence

LOCK_NAME = ".rgd3d_run.lock"
_READ_HOLDER_TRIES = 20  # the holder writes its description right after locking: wait for it briefly


class WorkDirBusyError(RuntimeError):
    """The work dir is held by another live run (nothing of this run was written there)."""


def _description(command: Sequence[str]) -> dict:
    return dict(pid=os.getpid(), host=socket.gethostname(),
                started=time.strftime("%Y-%m-%d %H:%M:%S %Z", time.localtime()), command=" ".join(command))


def _holder(fd: int) -> str:
    """The holding run as `pid P on HOST since TIME: COMMAND`, read from the lock file."""
    for _ in range(_READ_HOLDER_TRIES):
        os.lseek(fd, 0, os.SEEK_SET)
        text = os.read(fd, 1 << 16).decode("utf-8", errors="replace").strip()
        if text:
            break
        time.sleep(0.05)
    try:
        run = json.loads(text)
        return f"pid {run['pid']} on {run['host']} since {run['started']}: {run['command']}"
    except (ValueError, KeyError, TypeError):
        return "a run that has not described itself yet"


@contextlib.contextmanager
def hold_work_dir(work_dir: str, command: Optional[Sequence[str]] = None) -> Iterator[str]:
    """Holds `work_dir` for the calling process during the `with` block (creating the folder if needed).

    Args:
        work_dir: the run's work directory.
        command: the command line that names the run in the lock file (default `sys.argv`).

    Yields:
        The lock file's path.

    Raises:
        WorkDirBusyError: if another live process holds `work_dir`; the message names the folder and that
            run. Nothing is written then.
    """
    os.makedirs(work_dir, exist_ok=True)
    path = os.path.join(work_dir, LOCK_NAME)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise WorkDirBusyError(
                f"work dir {work_dir} is in use by another run ({_holder(fd)}); wait until it ends, or give this "
                f"run another --work-dir (it wrote nothing)") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(_description(command if command is not None else sys.argv)) + "\n").encode(), 0)
        try:
            yield path
        finally:
            os.ftruncate(fd, 0)  # the run is over: the file names no one
    finally:
        os.close(fd)  # releases the lock

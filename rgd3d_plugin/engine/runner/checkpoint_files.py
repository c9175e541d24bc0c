"""Crash-safe checkpoint files: the name a checkpoint is written under before `runtime.atomic_write.publish`
renames it (a kill at any moment leaves the previous file or the complete new one), and the newest complete
checkpoint of a run."""
import os
import os.path as osp
import re
from typing import Optional

from mmengine.logging import print_log

# What mmengine's CheckpointHook names its files (filename_tmpl 'epoch_{}.pth' / 'iter_{}.pth').
_CKPT_NAME = re.compile(r"^(epoch|iter)_(\d+)\.pth$")


def partial_name(filename: str) -> str:
    """Name of the file a checkpoint is written to before it is published (never matches `*.pth`)."""
    return f".{filename}.partial"


def find_resumable_checkpoint(work_dir: str) -> Optional[str]:
    """The checkpoint `--resume` should continue from, or None when the run has none.

    Uses the path in `work_dir/last_checkpoint` (mmengine's record) when it names an existing file;
    otherwise (record missing, empty or truncated by a kill, file gone) the newest `epoch_N.pth` /
    `iter_N.pth` in `work_dir`, by modification time.

    Args:
        work_dir: the run's work directory.
    """
    record = osp.join(work_dir, "last_checkpoint")
    named = ""
    if osp.isfile(record):
        with open(record) as f:
            named = f.read().strip()
        if named and osp.isfile(named):
            return named
    candidates = [osp.join(work_dir, name) for name in os.listdir(work_dir) if _CKPT_NAME.match(name)] \
        if osp.isdir(work_dir) else []
    if not candidates:
        return None
    newest = max(candidates, key=lambda path: (osp.getmtime(path), path))
    print_log(f"{record} names {named!r}, which is not a checkpoint file; resuming from the newest "
              f"checkpoint in the work dir instead: {newest}", logger="current", level=30)
    return newest

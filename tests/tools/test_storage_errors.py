"""A full disk or a refused write while tools/train.py writes its outputs: one `error:` line naming the path, the
last complete checkpoint and how to go on (`--resume auto`), exit 2; the checkpoints stay intact and the resumed
run finishes. Once with a stubbed write (ENOSPC, EACCES) at the second checkpoint, once on a real 120 KB tmpfs."""
import os
import re
import subprocess
import sys
import textwrap

import pytest

from rgd3d_plugin.runtime.checkpoint_loading import load_from_local_safe
from tests import REPO_ROOT
from tests.no_skip import skip_machine_lacks
from tests.toy import TOY_RUNTIME_CONFIG as TOY

pytestmark = pytest.mark.slow  # subprocess training runs, a few seconds each

TRAIN = str(REPO_ROOT / "tools" / "train.py")

# tools/train.py, run as itself, with mmengine's file write failing on the checkpoint whose name contains
# argv[2], with errno argv[1], after half of it reached the disk (as write() fails: no file name).
_TRAIN_WITH_FAILING_WRITE = textwrap.dedent("""
    import errno, os, runpy, sys
    from mmengine.fileio import LocalBackend

    code, name = getattr(errno, sys.argv.pop(1)), sys.argv.pop(1)
    put = LocalBackend.put

    def failing_put(self, obj, filepath):
        if name not in os.path.basename(str(filepath)):
            return put(self, obj, filepath)
        with open(filepath, "wb") as f:
            f.write(obj[: len(obj) // 2])
        raise OSError(code, os.strerror(code))

    LocalBackend.put = failing_put
    sys.argv[0] = TRAIN
    runpy.run_path(TRAIN, run_name="__main__")
""").replace("TRAIN", repr(TRAIN))


def _env():
    env = dict(os.environ, OMP_NUM_THREADS="1")
    env["PYTHONPATH"] = os.pathsep.join([str(REPO_ROOT), env.get("PYTHONPATH", "")])
    return env


def _run(*args):
    return subprocess.run([sys.executable, *map(str, args)], env=_env(), capture_output=True, text=True,
                          timeout=300)


def _error_line(proc) -> str:
    """The tool's one diagnosis: exit 2, no traceback, `error:` the last line of stderr."""
    assert proc.returncode == 2, proc.stdout[-2000:] + proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr and "Logging error" not in proc.stderr, proc.stderr[-3000:]
    line = proc.stderr.strip().splitlines()[-1]
    assert line.startswith("error: "), proc.stderr[-3000:]
    return line


def _checkpoints(work_dir):
    """epoch_N.pth in the work dir, by N."""
    names = [name for name in os.listdir(work_dir) if re.match(r"^epoch_\d+\.pth$", name)]
    return sorted(names, key=lambda name: int(name[6:-4]))


def test_a_full_disk_at_a_checkpoint_is_one_line_and_resume_finishes(tmp_path):
    work_dir = tmp_path / "work"
    proc = _run("-c", _TRAIN_WITH_FAILING_WRITE, "ENOSPC", "epoch_2", TOY, "--work-dir", work_dir)
    assert _error_line(proc) == (
        f"error: {work_dir / 'epoch_2.pth'}: No space left on device (ENOSPC). Saved: the last complete checkpoint "
        f"is {work_dir / 'epoch_1.pth'}. To go on, free some space, then rerun the same command with --resume auto.")
    # The failed checkpoint left nothing behind (no partial file), the complete one loads.
    assert _checkpoints(work_dir) == ["epoch_1.pth"] and not (work_dir / ".epoch_2.pth.partial").exists()
    assert load_from_local_safe(str(work_dir / "epoch_1.pth"))["meta"]["epoch"] == 1
    resumed = _run(TRAIN, TOY, "--work-dir", work_dir, "--resume", "auto")
    assert resumed.returncode == 0, resumed.stdout[-2000:] + resumed.stderr[-2000:]
    assert "resumed epoch: 1," in resumed.stdout
    assert _checkpoints(work_dir) == ["epoch_1.pth", "epoch_2.pth", "epoch_3.pth"]


def test_a_refused_write_is_one_line_naming_the_path(tmp_path):
    work_dir = tmp_path / "work"
    proc = _run("-c", _TRAIN_WITH_FAILING_WRITE, "EACCES", "epoch_2", TOY, "--work-dir", work_dir)
    assert _error_line(proc) == (
        f"error: {work_dir / 'epoch_2.pth'}: Permission denied (EACCES). Saved: the last complete checkpoint is "
        f"{work_dir / 'epoch_1.pth'}. To go on, make it writable (or choose another folder), then rerun the same "
        f"command with --resume auto.")


def test_a_real_full_tmpfs_is_one_line_and_every_checkpoint_stays_intact(tmp_path):
    mount = tmp_path / "small_disk"
    mount.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=120k", "tmpfs", str(mount)], capture_output=True,
                             text=True)
    if mounted.returncode != 0:
        skip_machine_lacks(f"permission to mount a tmpfs (`mount -t tmpfs` needs root or CAP_SYS_ADMIN: "
                           f"{mounted.stderr.strip()})")
    try:
        work_dir = mount / "work"
        proc = _run(TRAIN, TOY, "--work-dir", work_dir, "--cfg-options", "train_cfg.max_epochs=1000")
        line = _error_line(proc)
        assert re.match(rf"error: {re.escape(str(mount))}/\S+: No space left on device \(ENOSPC\)\. ", line) or \
            line.startswith(f"error: the outputs in {work_dir}: No space left on device (ENOSPC). "), line
        assert line.endswith("To go on, free some space, then rerun the same command with --resume auto.")
        named = re.search(r"the last complete checkpoint is (\S+)\. To go on", line).group(1)
        epochs = [load_from_local_safe(str(work_dir / name))["meta"]["epoch"] for name in _checkpoints(work_dir)]
        assert epochs == list(range(1, len(epochs) + 1)) and len(epochs) >= 1  # every checkpoint loads
        assert named == str(work_dir / f"epoch_{epochs[-1]}.pth")
        subprocess.run(["mount", "-o", "remount,size=8m", str(mount)], check=True)  # space freed
        resumed = _run(TRAIN, TOY, "--work-dir", work_dir, "--resume", "auto", "--cfg-options",
                       f"train_cfg.max_epochs={epochs[-1] + 1}")
        assert resumed.returncode == 0, resumed.stdout[-2000:] + resumed.stderr[-2000:]
        assert f"resumed epoch: {epochs[-1]}," in resumed.stdout
        assert _checkpoints(work_dir)[-1] == f"epoch_{epochs[-1] + 1}.pth"
    finally:
        subprocess.run(["umount", str(mount)], check=True)

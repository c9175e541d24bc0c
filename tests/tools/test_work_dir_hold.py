"""One run per work dir, through the real tools: a second tools/train.py or tools/test.py on a dir that a live run
holds ends at once (one `error:` line naming the dir and the holder, exit 2, nothing written); a SIGKILLed holder
leaves no stuck hold (`--resume auto` just works); a DDP run's ranks share one hold."""
import json
import os
import re
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from rgd3d_plugin.cli.errors import diagnosed_message
from rgd3d_plugin.runtime.work_dir_hold import LOCK_NAME, WorkDirBusyError
from rgd3d_plugin.testing.scripts import load_script
from tests import REPO_ROOT
from tests.toy import TOY_RUNTIME_CONFIG as TOY

pytestmark = pytest.mark.slow  # subprocess runs of the tools, a few seconds each

TRAIN, TEST = str(REPO_ROOT / "tools" / "train.py"), str(REPO_ROOT / "tools" / "test.py")
_RUN_DIR = re.compile(r"^\d{8}_\d{6}$")  # the log folder mmengine makes per run (its timestamp)

_HOLDER = textwrap.dedent("""
    import sys, time
    from rgd3d_plugin.runtime.work_dir_hold import hold_work_dir

    with hold_work_dir(sys.argv[1], ["an earlier run"]):
        print("held", flush=True)
        time.sleep(120)
""")


def _env(**extra):
    env = dict(os.environ, OMP_NUM_THREADS="1", **extra)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO_ROOT), env.get("PYTHONPATH", "")])
    return env


def _run(*args, timeout=120):
    return subprocess.run([sys.executable, *map(str, args)], env=_env(), capture_output=True, text=True,
                          timeout=timeout)


def _error_line(proc) -> str:
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stdout[-2000:] + proc.stderr[-3000:]
    line = proc.stderr.strip().splitlines()[-1]
    assert line.startswith("error: "), proc.stderr
    return line


def _wait_for(condition, what, timeout=90):
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.05)


def _run_dirs(work_dir):
    return sorted(p.name for p in work_dir.iterdir() if _RUN_DIR.match(p.name))


def test_a_second_run_is_refused_and_a_sigkilled_holder_leaves_no_stuck_hold(tmp_path):
    work_dir = tmp_path / "work"
    log_file = tmp_path / "first.log"
    with open(log_file, "w") as log:
        first = subprocess.Popen([sys.executable, TRAIN, str(TOY), "--work-dir", str(work_dir), "--cfg-options",
                                  "train_cfg.max_epochs=500"], env=_env(), stdout=log, stderr=subprocess.STDOUT)
    try:
        _wait_for(lambda: (work_dir / "epoch_1.pth").exists() or first.poll() is not None, "the first checkpoint")
        assert first.poll() is None, log_file.read_text()[-3000:]
        before = _run_dirs(work_dir)
        second = _run(TRAIN, TOY, "--work-dir", work_dir)
        test_tool = load_script(TEST, "test_tool_on_a_held_dir")  # tools/test.py in-process: its main(argv)
        with pytest.raises(WorkDirBusyError) as tester:
            test_tool.main([str(a) for a in (TOY, work_dir / "epoch_1.pth", "--work-dir", work_dir, "--out",
                                             tmp_path / "out")])
        assert first.poll() is None, "the first run must still hold the dir while the others are refused"
        for line in (_error_line(second), "error: " + diagnosed_message(tester.value, TEST)):
            assert line.startswith(f"error: work dir {work_dir} is in use by another run (pid {first.pid} on ")
            assert f"{TRAIN} {TOY} --work-dir {work_dir} --cfg-options train_cfg.max_epochs=500)" in line
        # Neither refused run wrote anything: no log folder of its own, no results.
        assert _run_dirs(work_dir) == before == _run_dirs(work_dir)[:1] and not (tmp_path / "out").exists()
    finally:
        first.send_signal(signal.SIGKILL)
        first.wait(timeout=30)
    assert first.returncode == -signal.SIGKILL
    epoch = int(re.search(r"epoch_(\d+)\.pth", (work_dir / "last_checkpoint").read_text()).group(1))
    resumed = _run(TRAIN, TOY, "--work-dir", work_dir, "--resume", "auto", "--cfg-options",
                   f"train_cfg.max_epochs={epoch + 1}")
    assert resumed.returncode == 0, resumed.stdout[-2000:] + resumed.stderr[-2000:]
    assert f"resumed epoch: {epoch}," in resumed.stdout and (work_dir / f"epoch_{epoch + 1}.pth").is_file()
    assert (work_dir / LOCK_NAME).read_text() == ""  # the resumed run ended and released its hold


def test_a_ddp_run_is_refused_on_a_held_dir_and_its_ranks_share_their_own_hold(tmp_path):
    held, free = tmp_path / "held", tmp_path / "free"
    def dist(work_dir, port):  # what tools/dist_train.sh runs, with this interpreter
        return [sys.executable, "-m", "torch.distributed.run", "--nproc_per_node", "2", "--master_port", port,
                TRAIN, str(TOY), "--launcher", "pytorch", "--work-dir", str(work_dir), "--seed", "0",
                "--cfg-options", "train_cfg.max_epochs=1", "env_cfg.dist_cfg.timeout=60"]

    holder = subprocess.Popen([sys.executable, "-c", _HOLDER, str(held)], stdout=subprocess.PIPE, text=True,
                              env=_env())
    try:
        assert holder.stdout.readline().strip() == "held"
        refused = subprocess.run(dist(held, "29531"), env=_env(), capture_output=True, text=True, timeout=120)
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait(timeout=30)
    assert refused.returncode != 0
    assert f"error: work dir {held} is in use by another run (pid {holder.pid} on " in refused.stderr
    assert sorted(os.listdir(held)) == [LOCK_NAME]  # rank 0 refused before any rank wrote anything

    # On a free dir the two ranks run as one: rank 0 holds it for both, and the run completes.
    log_file = tmp_path / "ddp.log"
    with open(log_file, "w") as log:  # a file, not a pipe nobody reads while polling
        run = subprocess.Popen(dist(free, "29533"), env=_env(), stdout=log, stderr=subprocess.STDOUT)
    holders = set()
    while run.poll() is None:  # who holds the dir while the run lives
        text = (free / LOCK_NAME).read_text() if (free / LOCK_NAME).exists() else ""
        try:
            holders.add(json.loads(text)["pid"])
        except ValueError:  # not held yet (or no more), or read between the holder's truncate and write
            pass
        time.sleep(0.05)
    assert run.returncode == 0, log_file.read_text()[-3000:]
    assert len(holders) == 1 and (free / "epoch_1.pth").is_file() and (free / LOCK_NAME).read_text() == ""

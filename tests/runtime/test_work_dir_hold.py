"""One run per work dir (rgd3d_plugin.runtime.work_dir_hold): a held dir refuses a second holder and names the
first; the hold ends with its process, however it ends (SIGKILL included)."""
import json
import os
import signal
import subprocess
import sys
import textwrap

import pytest

from rgd3d_plugin.runtime.work_dir_hold import LOCK_NAME, WorkDirBusyError, hold_work_dir
from tests import REPO_ROOT

_HOLDER = textwrap.dedent("""
    import sys, time
    from rgd3d_plugin.runtime.work_dir_hold import hold_work_dir

    with hold_work_dir(sys.argv[1], ["holder", "--work-dir", sys.argv[1]]):
        print("held", flush=True)
        time.sleep(120)
""")


def test_a_held_dir_refuses_a_second_hold_and_names_the_holder(tmp_path):
    work_dir = tmp_path / "run"
    with hold_work_dir(str(work_dir), ["tools/train.py", "cfg.py"]) as lock:
        assert lock == str(work_dir / LOCK_NAME)
        record = json.loads((work_dir / LOCK_NAME).read_text())
        assert record["pid"] == os.getpid() and record["command"] == "tools/train.py cfg.py"
        # A second open file of the same lock conflicts even within one process (flock is per open file).
        with pytest.raises(WorkDirBusyError) as refused:
            with hold_work_dir(str(work_dir), ["second"]):
                pytest.fail("the second hold must not start")
        message = str(refused.value)
        assert message.startswith(f"work dir {work_dir} is in use by another run (pid {os.getpid()} on ")
        assert "tools/train.py cfg.py" in message and "it wrote nothing" in message
    assert (work_dir / LOCK_NAME).read_text() == ""  # released: the file names no one
    with hold_work_dir(str(work_dir), ["third"]):
        assert json.loads((work_dir / LOCK_NAME).read_text())["command"] == "third"


def test_an_exception_in_the_run_releases_the_hold(tmp_path):
    with pytest.raises(KeyError):
        with hold_work_dir(str(tmp_path)):
            raise KeyError("boom")
    with hold_work_dir(str(tmp_path)):
        pass


def test_a_sigkilled_holder_leaves_no_stuck_hold(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
    holder = subprocess.Popen([sys.executable, "-c", _HOLDER, str(tmp_path)], stdout=subprocess.PIPE, text=True,
                              env=env)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(WorkDirBusyError, match=rf"pid {holder.pid} on .*: holder --work-dir {tmp_path}\)"):
            with hold_work_dir(str(tmp_path)):
                pass
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait(timeout=30)
    assert holder.returncode == -signal.SIGKILL
    # The kernel released the lock with the process; the stale description does not matter.
    assert json.loads((tmp_path / LOCK_NAME).read_text())["pid"] == holder.pid
    with hold_work_dir(str(tmp_path), ["after the kill"]):
        assert json.loads((tmp_path / LOCK_NAME).read_text())["pid"] == os.getpid()

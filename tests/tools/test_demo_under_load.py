"""The full demo reaches its target with an eighth of its training budget while another job holds a CPU core.

The competing job is a busy loop in its own session (like another user's job: `nice` does not reach
across sessions). The demo runs under the project's own thread policy, so the test clears the OpenMP
variables it may have inherited. About 3 minutes on 2 cores. An eighth of the budget (75 s; the test ran with half,
then a quarter) asks more of the planner and of the model, in less time: the same assertions, on a smaller
training budget (Car 3D AP 77.7 with it on 25 Dec 2026, against the target of 50).
"""
import json
import os
import subprocess
import sys

import pytest

from rgd3d_plugin.runtime.checkpoint_loading import load_from_local_safe
from rgd3d_plugin.runtime.threads import THREADS_ENV
from rgd3d_plugin.testing.scripts import load_script
from tests import REPO_ROOT

pytestmark = [pytest.mark.slow, pytest.mark.alone]  # its busy loop must be the only other job

demo = load_script(REPO_ROOT / "tools" / "demo.py", "demo_tool")


def test_demo_reaches_the_target_with_an_eighth_of_the_budget_on_a_busy_machine(tmp_path):
    budget = demo.MODES["full"]["train_budget_s"] / 8
    env = {k: v for k, v in os.environ.items()
           if k not in ("OMP_NUM_THREADS", "OMP_WAIT_POLICY", "GOMP_SPINCOUNT", THREADS_ENV)}
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"], start_new_session=True)
    try:
        proc = subprocess.run([sys.executable, str(REPO_ROOT / "tools" / "demo.py"), "--work-dir", str(tmp_path),
                               "--train-budget", str(budget)], env=env, cwd=REPO_ROOT, capture_output=True, text=True,
                              timeout=1800)
    finally:
        busy.kill()
        busy.wait()
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log[-4000:]
    car_ap = json.loads((tmp_path / "metrics.json").read_text())[demo.CAR_AP_KEY]
    assert car_ap >= demo.CAR_AP_TARGET, log[-4000:]
    assert "TrainTimeBudgetHook: " in log and " iterations planned " in log  # planned to the budget, and says so
    # The learning rate reached the cosine's final value: the last checkpoint's optimizer holds eta_min.
    checkpoint = load_from_local_safe((tmp_path / "train" / "last_checkpoint").read_text().strip())
    cosine = checkpoint["param_schedulers"][-1]
    assert cosine["last_step"] == cosine["T_max"]
    assert checkpoint["optimizer"]["param_groups"][0]["lr"] == pytest.approx(cosine["eta_min"], rel=1e-6)

"""dev/benchmark_eval.py runs end to end on a tiny set and writes its JSON, with and without the devkit."""
import json
import os
import subprocess
import sys

import pytest

from rgd3d_plugin.evaluation import kitti_eval
from rgd3d_plugin.testing.synthetic_annos import make_synthetic_annos
from rgd3d_plugin.testing.vod_devkit import DEVKIT_PYTHON_ENV
from tests import REPO_ROOT


def _run_tool(out, *extra, env=None):
    # Run as `python dev/benchmark_eval.py`, the way it imports its neighbour dev/benchlib.py.
    proc = subprocess.run([sys.executable, str(REPO_ROOT / "dev" / "benchmark_eval.py"), "--frames", "6", "--repeats",
                           "1", "--seed", "4", "--json", str(out), *extra], capture_output=True, text=True,
                          timeout=600, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(out.read_text()), proc.stdout


def test_benchmark_tool_writes_json(tmp_path):
    result, stdout = _run_tool(tmp_path / "bench.json", "--no-devkit")
    assert result["frames"] == 6 and result["ours_folders_s"] > 0
    gt, dt = make_synthetic_annos(6, seed=4)
    assert result["ours"] == kitti_eval(gt, dt, protocol="vod", vod_devkit_1_0_3=True)
    assert "devkit_warm_s" not in result  # --no-devkit
    assert "ours, vod, from folders" in stdout


@pytest.mark.slow
def test_benchmark_tool_finds_the_devkit_by_default(tmp_path, vod_devkit_python):
    result, _ = _run_tool(tmp_path / "bench.json", env=dict(os.environ, **{DEVKIT_PYTHON_ENV: vod_devkit_python}))
    assert result["devkit_warm_s"] > 0
    assert result["max_abs_ap_difference"] == 0.0
    assert result["devkit"]["entire_area"]["Car_3d_all"] == pytest.approx(result["ours"]["entire_area"]["Car_3d"])

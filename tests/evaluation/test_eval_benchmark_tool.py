"""dev/benchmark_eval.py runs end to end on a tiny set and writes its JSON."""
import json
import pathlib
import subprocess
import sys

from rgd3d_plugin.evaluation import kitti_eval
from rgd3d_plugin.evaluation.synthetic import make_synthetic_annos

REPO = pathlib.Path(__file__).resolve().parents[2]


def test_benchmark_tool_writes_json(tmp_path):
    out = tmp_path / "bench.json"
    # A script run as `python dev/benchmark_eval.py`, the way it imports its neighbour dev/benchlib.py.
    proc = subprocess.run([sys.executable, str(REPO / "dev" / "benchmark_eval.py"), "--frames", "6", "--repeats",
                           "1", "--seed", "4", "--json", str(out)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    result = json.loads(out.read_text())
    assert result["frames"] == 6 and result["ours_folders_s"] > 0
    gt, dt = make_synthetic_annos(6, seed=4)
    assert result["ours"] == kitti_eval(gt, dt, protocol="vod", vod_devkit_1_0_3=True)
    assert "devkit_warm_s" not in result  # no --devkit-python given
    assert "ours, vod, from folders" in proc.stdout

"""tools/benchmark_eval.py runs end to end on a tiny set and writes its JSON, with and without the devkit."""
import importlib.util
import json
import pathlib
import sys

import pytest

from rgd3d_plugin.evaluation import kitti_eval
from rgd3d_plugin.testing.synthetic_annos import make_synthetic_annos
from rgd3d_plugin.testing.vod_devkit import DEVKIT_PYTHON_ENV

REPO = pathlib.Path(__file__).resolve().parents[2]


def _run_tool(monkeypatch, out, *extra):
    spec = importlib.util.spec_from_file_location("benchmark_eval_tool", REPO / "tools" / "benchmark_eval.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    monkeypatch.setattr(sys, "argv", ["benchmark_eval.py", "--frames", "6", "--repeats", "1", "--seed", "4",
                                      "--json", str(out), *extra])
    tool.main()
    return json.loads(out.read_text())


def test_benchmark_tool_writes_json(tmp_path, monkeypatch, capsys):
    result = _run_tool(monkeypatch, tmp_path / "bench.json", "--no-devkit")
    assert result["frames"] == 6 and result["ours_folders_s"] > 0
    gt, dt = make_synthetic_annos(6, seed=4)
    assert result["ours"] == kitti_eval(gt, dt, protocol="vod", vod_devkit_1_0_3=True)
    assert "devkit_warm_s" not in result  # --no-devkit
    assert "ours, vod, from folders" in capsys.readouterr().out


@pytest.mark.slow
def test_benchmark_tool_finds_the_devkit_by_default(tmp_path, monkeypatch, vod_devkit_python):
    monkeypatch.setenv(DEVKIT_PYTHON_ENV, vod_devkit_python)
    result = _run_tool(monkeypatch, tmp_path / "bench.json")
    assert result["devkit_warm_s"] > 0
    assert result["max_abs_ap_difference"] == 0.0
    assert result["devkit"]["entire_area"]["Car_3d_all"] == pytest.approx(result["ours"]["entire_area"]["Car_3d"])

"""The whole detector in OpenVINO (fp32) against eager inference_detector, within the `.pt2` package's parity
tolerances (1e-4 m, 1e-4 rad, 1e-5), on synthetic and the three real VoD frames; the folder's contents; the
loader in a process where torch and mmengine cannot be imported; and the errors a user meets."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest
import torch

from rgd3d_plugin.deploy import load
from tests import REPO_ROOT
from tests.deploy.helpers import DEMO_CONFIG, assert_parity, eager, raw_frame, real_frames, synthetic_frames

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def demo_model(demo_checkpoint):
    from rgd3d_plugin.apis import init_detector

    return init_detector(str(DEMO_CONFIG), str(demo_checkpoint))


def test_the_export_tool_writes_the_folder_and_checks_it(openvino_fp32):
    folder, stdout = openvino_fp32
    assert f"wrote {folder} (OpenVINO " in stdout and ", fp32) in" in stdout
    assert "raw points [N, 7] (x, y, z, RCS, v_r, v_r_compensated, time)" in stdout
    assert "'labels_equal': True" in stdout.split("check on the example frame")[1]
    manifest = json.loads((folder / "rgd3d_model.json").read_text())
    assert manifest["point_dim"] == 7 and manifest["detector_point_dim"] == 7
    assert manifest["class_names"] == ["Car", "Pedestrian", "Cyclist"] and manifest["precision"] == "fp32"
    assert manifest["point_features"][3] == "RCS" and manifest["config"] == str(DEMO_CONFIG)
    assert manifest["dataset_type"] == "VoDDataset" and len(manifest["kitti_limit_range"]) == 6
    for name in ("preprocess.xml", "preprocess.bin", "detector.xml", "detector.bin", "dense.xml",
                 manifest["ops_library"]):
        assert (folder / name).is_file(), name
    # The compiled ops are in the model as extension ops, not approximated by OpenVINO's own.
    xml = (folder / "detector.xml").read_text()
    for op in ("BevGaussianSplat", "RadiusNeighbors", "CircleNms"):
        assert f'type="{op}"' in xml, op


def test_fp32_equals_eager_on_synthetic_frames(openvino_fp32, demo_model, demo_dir):
    runner = load(str(openvino_fp32[0]))
    boxes = 0
    for path in synthetic_frames(demo_dir, 10):
        points = raw_frame(path)
        got = runner(points.numpy())
        assert_parity(got, eager(demo_model, points), path.name)
        boxes += len(got[0])
    assert boxes > 10 * 10  # the trained model detects: the comparison covers many boxes


def test_fp32_equals_eager_on_the_real_frames(openvino_fp32, demo_model, vod_example):
    runner = load(str(openvino_fp32[0]))
    for path in real_frames(vod_example):
        points = raw_frame(path)
        assert_parity(runner(points.numpy()), eager(demo_model, points), path.name)


def test_frames_the_preprocessing_empties_or_dirties(openvino_fp32, demo_model, vod_example):
    runner = load(str(openvino_fp32[0]))
    points = raw_frame(real_frames(vod_example)[0]).numpy()
    for empty in (points[:0], points[:5] * np.array([-1.0, 1, 1, 1, 1, 1, 1], np.float32)):  # none, or all behind
        boxes, scores, labels = runner(empty)
        assert boxes.shape == (0, 7) and scores.shape == (0,) and labels.dtype == np.int64
    dirty = np.concatenate([points[:10], np.full((3, 7), np.nan, np.float32), points[10:]])
    dirty[0, 5] = np.inf
    want = eager(demo_model, torch.from_numpy(np.concatenate([points[1:10], points[10:]])))
    assert_parity(runner(dirty), want, "NaN / Inf rows")
    assert runner(points[:1])[0].shape[1] == 7  # one point is a valid frame


def test_the_loaders_errors(openvino_fp32, tmp_path):
    folder = openvino_fp32[0]
    runner = load(str(folder))
    with pytest.raises(ValueError, match=r"points must have shape \[N, 7\] \(the model's raw point columns: x, y, z, "
                                         r"RCS, v_r, v_r_compensated, time\), got \[4, 5\]"):
        runner(np.zeros((4, 5), np.float32))
    with pytest.raises(ValueError, match=r"points must be float32, got float64"):
        runner(np.zeros((4, 7)))
    with pytest.raises(ValueError, match=r"not an exported OpenVINO model folder \(no rgd3d_model\.json"):
        load(str(tmp_path))
    partial = tmp_path / "partial"
    partial.mkdir()
    (partial / "rgd3d_model.json").write_text((folder / "rgd3d_model.json").read_text())
    with pytest.raises(FileNotFoundError, match=r"partial: the exported model folder lacks preprocess\.xml"):
        load(str(partial))
    (partial / "rgd3d_model.json").write_bytes(b"\x00\xff junk")
    with pytest.raises(ValueError, match=r"rgd3d_model\.json: not a valid manifest"):
        load(str(partial))
    with pytest.raises(ValueError, match=r"runs on the CPU, not on cuda"):
        load(str(folder), device="cuda")


_BLOCKED = """
import sys, json
for name in sys.argv[3].split(","):
    sys.modules[name] = None  # any `import <name>` now raises ImportError
import numpy as np
import rgd3d_plugin.deploy as deploy
runner = deploy.load(sys.argv[1])
points = np.fromfile(sys.argv[2], dtype=np.float32).reshape(-1, runner.point_dim)
boxes, scores, labels = runner(points)
loaded = sorted(m for m in sys.modules if m.split(".")[0] in ("torch", "mmengine") and sys.modules[m] is not None)
print(json.dumps(dict(boxes=boxes.tolist(), scores=scores.tolist(), labels=labels.tolist(), modules=loaded)))
"""


def _run_blocked(folder, frame, blocked):
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
    return subprocess.run([sys.executable, "-c", _BLOCKED, str(folder), str(frame), ",".join(blocked)],
                          capture_output=True, text=True, env=env, timeout=300)


def test_the_folder_runs_where_torch_and_mmengine_cannot_be_imported(openvino_fp32, demo_model, vod_example):
    frame = real_frames(vod_example)[0]
    proc = _run_blocked(openvino_fp32[0], frame, ["torch", "mmengine"])
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.splitlines()[-1])
    assert out["modules"] == []
    got = (np.array(out["boxes"], np.float32).reshape(-1, 7), np.array(out["scores"], np.float32),
           np.array(out["labels"]))
    assert_parity(got, eager(demo_model, raw_frame(frame)), frame.name)


def test_a_missing_openvino_is_a_clear_error(openvino_fp32, vod_example, demo_checkpoint, tmp_path):
    proc = _run_blocked(openvino_fp32[0], real_frames(vod_example)[0], ["openvino"])
    assert proc.returncode != 0
    assert "the OpenVINO backend needs the `openvino` package, which is not installed" in proc.stderr
    assert "pip install 'rgd3d_plugin[openvino]'" in proc.stderr
    tool = ("import runpy, sys; sys.modules['openvino'] = None; sys.argv = sys.argv[1:]; "
            "runpy.run_path(sys.argv[0], run_name='__main__')")
    proc = subprocess.run([sys.executable, "-c", tool, str(REPO_ROOT / "tools" / "export.py"), str(DEMO_CONFIG),
                           str(demo_checkpoint), "--backend", "openvino", "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=300, cwd=REPO_ROOT,
                          env=dict(os.environ, PYTHONPATH=str(REPO_ROOT)))
    assert proc.returncode == 2, proc.stderr[-3000:]
    assert "error: the OpenVINO backend needs the `openvino` package" in proc.stderr
    assert "Traceback" not in proc.stderr and not (tmp_path / "out").exists()

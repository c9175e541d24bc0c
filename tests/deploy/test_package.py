"""The exported packages against eager inference_detector (parity tolerances 1e-4 m, 1e-4 rad, 1e-5) on the
three real VoD frames and 20 synthetic frames, in a process where mmengine cannot be imported, and their errors."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest
import torch

from rgd3d_plugin.deploy import load
from tests import REPO_ROOT
from tests.deploy.helpers import (
    DEMO_CONFIG,
    assert_parity,
    canonical,
    eager,
    raw_frame,
    real_frames,
    run_tool,
    synthetic_frames,
)
from tests.no_skip import skip_machine_lacks


@pytest.fixture(scope="module")
def demo_model(demo_checkpoint):
    from rgd3d_plugin.apis import init_detector

    return init_detector(str(DEMO_CONFIG), str(demo_checkpoint))


@pytest.mark.slow
def test_the_export_tool_reports_and_checks_the_package(demo_package):
    path, stdout = demo_package
    assert f"wrote {path}" in stdout and "MiB, fp32) in" in stdout
    assert "raw points [N, 7] (x, y, z, RCS, v_r, v_r_compensated, time)" in stdout
    assert "in-graph preprocessing: drop non-finite rows, normalise, keep use_dim, range filter" in stdout
    check = stdout.split("check on the example frame")[1]
    assert "'labels_equal': True" in check
    runner = load(str(path))
    assert runner.point_dim == 7 and runner.class_names == ["Car", "Pedestrian", "Cyclist"]
    assert runner.precision == "fp32" and runner.metadata["rgd3d.config"] == str(DEMO_CONFIG)
    assert json.loads(runner.metadata["rgd3d.point_features"])[3] == "RCS"


def _boxes_of_package_equal_to_eager(package, model, frames):
    """Asserts parity of the package and eager on every point file of `frames`; returns the number of boxes."""
    runner = load(str(package))
    boxes = 0
    for path in frames:
        points = raw_frame(path)
        got, want = runner(points), eager(model, points)
        assert_parity(got, want, path.name)
        boxes += len(got[0])
    return boxes


@pytest.mark.slow
def test_demo_package_equals_eager_on_synthetic_frames(demo_package, demo_model, demo_dir):
    frames = synthetic_frames(demo_dir)
    boxes = _boxes_of_package_equal_to_eager(demo_package[0], demo_model, frames)
    assert boxes > 10 * len(frames)  # the trained model detects: the comparison covers many boxes


@pytest.mark.slow
def test_demo_package_equals_eager_on_the_real_frames(vod_example, demo_package, demo_model):
    assert _boxes_of_package_equal_to_eager(demo_package[0], demo_model, real_frames(vod_example)) > 0


@pytest.mark.slow
def test_pillar_package_equals_eager_on_random_frames(pillar_model_and_package):
    model, path = pillar_model_and_package
    runner = load(str(path))
    gen = torch.Generator().manual_seed(5)
    lo, extent = torch.tensor([0, -25.0, -3]), torch.tensor([50.0, 50, 4])
    for n in (30, 500):
        points = torch.cat([torch.rand(n, 3, generator=gen) * extent + lo, torch.randn(n, 4, generator=gen)], 1)
        assert_parity(runner(points), eager(model, points), f"{n} random points")


@pytest.mark.slow
def test_pillar_package_equals_eager_on_the_real_frames(vod_example, pillar_model_and_package):
    model, path = pillar_model_and_package
    runner = load(str(path))
    for frame in real_frames(vod_example):
        points = raw_frame(frame)
        assert_parity(runner(points), eager(model, points), frame.name)


@pytest.mark.slow
def test_frames_the_preprocessing_empties_or_dirties(vod_example, demo_package, demo_model):
    runner = load(str(demo_package[0]))
    points = raw_frame(real_frames(vod_example)[0])
    for empty in (points[:0], points[:5] * torch.tensor([-1.0, 1, 1, 1, 1, 1, 1])):  # none, or all behind
        if len(empty):
            assert (empty[:, 0] < 0).all()
        boxes, scores, labels = runner(empty)
        assert boxes.shape == (0, 7) and scores.shape == (0,) and labels.dtype == torch.int64
    dirty = torch.cat([points[:10], torch.full((3, 7), float("nan")), points[10:]])
    dirty[0, 5] = float("inf")
    assert_parity(runner(dirty), eager(demo_model, torch.cat([points[1:10], points[10:]])), "NaN / Inf rows")
    single = runner(points[:1])
    assert single[0].shape[1] == 7  # one point is a valid frame


@pytest.mark.slow
def test_runner_input_errors(demo_package, tmp_path):
    runner = load(str(demo_package[0]))
    with pytest.raises(ValueError, match=r"points must have shape \[N, 7\] \(the package's raw point columns\), "
                                         r"got \[4, 5\]"):
        runner(torch.zeros(4, 5))
    with pytest.raises(ValueError, match=r"points must be float32, got torch.float64"):
        runner(torch.zeros(4, 7, dtype=torch.float64))
    with pytest.raises(TypeError, match=r"points must be a torch.Tensor \[N, 7\], got ndarray"):
        runner(np.zeros((4, 7), np.float32))
    with pytest.raises(FileNotFoundError, match=r"exported package not found: .*nope\.pt2"):
        load(str(tmp_path / "nope.pt2"))
    (tmp_path / "junk.pt2").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match=r"junk\.pt2: not a detector package of tools/export\.py"):
        load(str(tmp_path / "junk.pt2"))


_NO_MMENGINE = """
import sys, json
sys.modules["mmengine"] = None  # any `import mmengine` now raises ImportError
try:
    import mmengine
except ImportError:
    pass
else:
    raise SystemExit("mmengine is importable")
import numpy as np, torch
import rgd3d_plugin.deploy as deploy
runner = deploy.load(sys.argv[1])
points = torch.from_numpy(np.fromfile(sys.argv[2], dtype=np.float32).reshape(-1, runner.point_dim))
boxes, scores, labels = runner(points)
loaded = sorted(m for m in sys.modules if m.startswith(("rgd3d_plugin", "mmengine")) and sys.modules[m] is not None)
print(json.dumps(dict(boxes=boxes.tolist(), scores=scores.tolist(), labels=labels.tolist(), modules=loaded)))
"""


@pytest.mark.slow
def test_the_package_runs_where_mmengine_cannot_be_imported(vod_example, demo_package):
    # Both runs at one thread. At two, the package's outputs vary in their last bits from run to run, in one
    # process too, whenever another process holds a core (measured: 3 of 4 runs differed beside a busy loop,
    # 0 of 4 at one thread), and the suite runs on two workers.
    path = real_frames(vod_example)[1]
    env = dict(os.environ, OMP_NUM_THREADS="1",
               PYTHONPATH=os.pathsep.join([str(REPO_ROOT), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run([sys.executable, "-c", _NO_MMENGINE, str(demo_package[0]), str(path)], env=env,
                          capture_output=True, text=True, timeout=300, cwd=REPO_ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert not any(m.startswith(("mmengine", "rgd3d_plugin.models", "rgd3d_plugin.datasets", "rgd3d_plugin.apis"))
                   for m in out["modules"])
    got = canonical(np.array(out["boxes"], np.float32), np.array(out["scores"], np.float32), np.array(out["labels"]))
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        want = canonical(*load(str(demo_package[0]))(raw_frame(path)))
    finally:
        torch.set_num_threads(threads)
    assert len(got[0]) > 0 and all(np.array_equal(g, w) for g, w in zip(got, want))


@pytest.mark.slow
def test_a_bf16_package(vod_example, demo_checkpoint, demo_model, tmp_path):
    from rgd3d_plugin.apis import init_detector
    from rgd3d_plugin.precision import bf16_supported

    if not bf16_supported(torch.device("cpu")):
        skip_machine_lacks("a CPU with native bf16 (the export falls back to fp32)")
    path = tmp_path / "rgd3d_demo_bf16.pt2"
    stdout = run_tool("export.py", DEMO_CONFIG, demo_checkpoint, "--out", path, "--precision", "bf16")
    assert "MiB, bf16) in" in stdout
    runner = load(str(path))
    assert runner.precision == "bf16"
    bf16_model = init_detector(str(DEMO_CONFIG), str(demo_checkpoint), precision="bf16")
    for frame in real_frames(vod_example):
        points = raw_frame(frame)
        got, want, fp32 = runner(points), eager(bf16_model, points), eager(demo_model, points)
        assert got[0].dtype == torch.float32 and len(got[0]) > 0
        # bf16 rounding reorders near-equal candidates; the confident detections agree with eager bf16 and fp32.
        for ref in (want, fp32):
            top, ref_top = got[1].max(), ref[1].max()
            assert abs(float(top) - float(ref_top)) < 0.02, frame.name
            best = got[0][got[1].argmax(), :3]
            assert torch.linalg.vector_norm(ref[0][:, :3] - best, dim=1).min() < 0.2, frame.name


@pytest.mark.slow
def test_infer_with_the_package_writes_what_config_and_checkpoint_write(demo_package, demo_checkpoint, vod_example,
                                                                        tmp_path):
    frames = real_frames(vod_example)
    calib = vod_example / "radar" / "training" / "calib"
    run_tool("infer.py", DEMO_CONFIG, demo_checkpoint, *frames, "--calib", calib, "--out-dir", tmp_path / "eager")
    out = run_tool("infer.py", demo_package[0], *frames, "--calib", calib, "--out-dir", tmp_path / "pt2")
    assert "3 frame(s)" in out and f"(fp32, {demo_package[0]})" in out
    for frame in frames:
        want, got = (json.loads((tmp_path / run / f"{frame.stem}.json").read_text()) for run in ("eager", "pt2"))
        assert set(got) == set(want) | {"model"}
        assert {k: got[k] for k in want if not k.endswith("_3d") and k != "label_names"} == \
            {k: want[k] for k in want if not k.endswith("_3d") and k != "label_names"}
        predictions = [(np.array(r["bboxes_3d"], np.float32).reshape(-1, 7), np.array(r["scores_3d"], np.float32),
                        np.array(r["labels_3d"])) for r in (got, want)]
        assert_parity(predictions[0], predictions[1], frame.name)
        assert (tmp_path / "pt2" / "kitti" / f"{frame.stem}.txt").is_file()

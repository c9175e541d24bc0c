"""The user's tools on an OpenVINO folder: tools/infer.py MODEL writes the files that CONFIG CHECKPOINT writes
(the same boxes within the parity tolerances), and tools/benchmark.py --exported DIR times it beside eager
with its dense part alone and its convolutions' share."""
import json
import subprocess
import sys

import numpy as np
import pytest

from tests import REPO_ROOT
from tests.deploy.helpers import DEMO_CONFIG, assert_parity, real_frames, run_tool

pytestmark = pytest.mark.slow


def _records(folder):
    return {path.stem: json.loads(path.read_text()) for path in sorted(folder.glob("*.json"))}


def _predictions(record):
    return (np.array(record["bboxes_3d"], np.float32).reshape(-1, 7), np.array(record["scores_3d"], np.float32),
            np.array(record["labels_3d"]))


def test_infer_with_the_folder_writes_what_config_and_checkpoint_write(openvino_fp32, demo_checkpoint, vod_example,
                                                                        tmp_path):
    folder = openvino_fp32[0]
    frames = real_frames(vod_example)
    calib = vod_example / "radar" / "training" / "calib"
    run_tool("infer.py", DEMO_CONFIG, demo_checkpoint, *frames, "--calib", calib, "--out-dir", tmp_path / "eager")
    out = run_tool("infer.py", folder, *frames, "--calib", calib, "--out-dir", tmp_path / "ov", "--show")
    assert "3 frame(s)" in out and "(fp32, " in out
    eager, exported = _records(tmp_path / "eager"), _records(tmp_path / "ov")
    assert set(eager) == set(exported) == {f.stem for f in frames}
    for frame, want in eager.items():
        got = exported[frame]
        assert set(got) == set(want) | {"model"} and got["model"] == str(folder)
        for key in ("frame", "source", "config", "precision", "class_names", "box_format", "score_thr"):
            assert got[key] == want[key], (frame, key)
        assert got["checkpoint"] == want["checkpoint"]
        assert_parity(_predictions(got), _predictions(want), frame)
        kitti = [(tmp_path / run / "kitti" / f"{frame}.txt").read_text().splitlines() for run in ("eager", "ov")]
        assert len(kitti[0]) == len(kitti[1]) > 0, frame  # the same boxes survive the camera and range checks
        assert (tmp_path / "ov" / f"{frame}_bev.png").stat().st_size > 1000
    proc = subprocess.run([sys.executable, str(REPO_ROOT / "tools" / "infer.py"), str(folder), str(frames[0]),
                           "--out-dir", str(tmp_path / "x"), "--precision", "fp32", "--batch-size", "2"],
                          capture_output=True, text=True, timeout=300, cwd=REPO_ROOT)
    assert proc.returncode == 2 and "--precision, --batch-size: an exported model is run as it was" in proc.stderr
    assert not (tmp_path / "x").exists()


def test_benchmark_times_the_folder_and_its_dense_part_in_one_run(openvino_fp32, demo_dir, demo_checkpoint):
    data = demo_dir / "data" / "synthetic_vod"
    out = run_tool("benchmark.py", DEMO_CONFIG, demo_checkpoint, "--samples", 3, "--warmup", 1, "--stage-samples", 2,
                   "--exported", openvino_fp32[0], "--conv-profile", "--json",
                   "--cfg-options", f"test_dataloader.dataset.data_root={data}")
    modes = json.loads(out.strip().splitlines()[-1])["modes"]
    assert set(modes) == {"eager fp32", "openvino fp32", "openvino fp32 dense part alone"}
    whole, dense = modes["openvino fp32"], modes["openvino fp32 dense part alone"]
    assert whole["vs_dense_part_alone"] == pytest.approx(whole["ms_per_frame"] / dense["ms_per_frame"])
    assert whole["speedup_vs_eager_fp32"] == pytest.approx(modes["eager fp32"]["ms_per_frame"] / whole["ms_per_frame"])
    # OpenVINO's own counters: the convolutions are a positive part of the frame, of the eager model's FLOPs.
    assert 0 < whole["conv_share"] <= 1 and whole["conv_gflop"] == modes["eager fp32"]["conv_gflop"]
    assert whole["conv_gflops_per_s"] == pytest.approx(whole["conv_gflop"] / (whole["conv_ms"] / 1e3))

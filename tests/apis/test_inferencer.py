"""RadarDet3DInferencer and tools/infer.py: what they write per frame, checked against the predictions and the
KITTI geometry written out here, and their errors."""
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
import torch

from rgd3d_plugin.apis import RadarDet3DInferencer, inference_detector
from rgd3d_plugin.datasets.kitti_io import read_calib, read_label
from rgd3d_plugin.registry import INFERENCERS
from tests import REPO_ROOT
from tests.apis.helpers import DEMO_CONFIG


@pytest.fixture(scope="module")
def checkpoint(demo_model, tmp_path_factory):
    path = tmp_path_factory.mktemp("ckpt") / "seeded.pth"
    torch.save(dict(state_dict=demo_model.state_dict(), meta=dict()), path)
    return path


@pytest.fixture(scope="module")
def inferencer(checkpoint, vod_example):
    return RadarDet3DInferencer(str(DEMO_CONFIG), str(checkpoint), device="cpu", show_progress=False,
                                calib=str(vod_example / "radar" / "training" / "calib"))


def _velodyne(vod_example):
    return vod_example / "radar" / "training" / "velodyne"


def test_it_is_registered_and_built_by_name(checkpoint):
    inferencer = INFERENCERS.build(dict(type="RadarDet3DInferencer", model=str(DEMO_CONFIG),
                                        weights=str(checkpoint), device="cpu", show_progress=False))
    assert isinstance(inferencer, RadarDet3DInferencer) and inferencer.class_names == ["Car", "Pedestrian", "Cyclist"]


def _median_score(demo_model, vod_example):
    calib = vod_example / "radar" / "training" / "calib"
    result, _ = inference_detector(demo_model, _velodyne(vod_example) / "00549.bin", calib=calib)
    return float(result.pred_instances_3d.scores_3d.median())


def test_json_files_hold_the_predictions_above_the_threshold(inferencer, demo_model, vod_example, tmp_path):
    thr = _median_score(demo_model, vod_example)
    out = inferencer(str(_velodyne(vod_example)), out_dir=str(tmp_path), score_thr=thr)
    assert [r["frame"] for r in out["predictions"]] == ["00549", "01047", "01201"]
    calib = vod_example / "radar" / "training" / "calib"
    for frame in ("00549", "01047", "01201"):
        record = json.loads((tmp_path / f"{frame}.json").read_text())
        want = inference_detector(demo_model, _velodyne(vod_example) / f"{frame}.bin", calib=calib)[0].pred_instances_3d
        keep = want.scores_3d >= thr
        if frame == "00549":
            assert 0 < int(keep.sum()) < len(keep)  # the threshold removes some boxes, not all
        np.testing.assert_array_equal(np.array(record["bboxes_3d"], np.float32), want.bboxes_3d[keep].numpy())
        np.testing.assert_array_equal(np.array(record["scores_3d"], np.float32), want.scores_3d[keep].numpy())
        assert record["labels_3d"] == want.labels_3d[keep].tolist()
        assert record["label_names"] == [["Car", "Pedestrian", "Cyclist"][i] for i in record["labels_3d"]]
        assert record["config"] == str(DEMO_CONFIG) and record["checkpoint"].endswith("seeded.pth")
        assert record["precision"] == "fp32" and record["source"].endswith(f"{frame}.bin")


def _radar_to_camera(box, calib):
    """A radar box's bottom centre in the camera frame and its rotation_y, from the definitions (ref §4)."""
    mat = calib["R0_rect"] @ calib["Tr_velo_to_cam"]
    x, y, z = (mat @ np.array([box[0], box[1], box[2], 1.0]))[:3]
    ry = -box[6] - math.pi / 2
    return np.array([x, y, z]), (ry + math.pi) % (2 * math.pi) - math.pi


def test_kitti_files_are_the_boxes_in_the_camera_frame(inferencer, vod_example, tmp_path):
    inferencer(str(_velodyne(vod_example)), out_dir=str(tmp_path))
    for frame in ("00549", "01047", "01201"):
        record = json.loads((tmp_path / f"{frame}.json").read_text())
        labels = read_label(str(tmp_path / "kitti" / f"{frame}.txt"))
        calib = read_calib(str(vod_example / "radar" / "training" / "calib" / f"{frame}.txt"))
        assert 0 < len(labels["name"]) < len(record["bboxes_3d"])  # boxes off the image are dropped
        camera = [_radar_to_camera(box, calib) for box in record["bboxes_3d"]]
        for name, loc, dims, ry, score in zip(labels["name"], labels["location"], labels["dimensions"],
                                              labels["rotation_y"], labels["score"]):
            k = int(np.argmin([np.abs(loc - want_loc).max() for want_loc, _ in camera]))
            box, (want_loc, want_ry) = record["bboxes_3d"][k], camera[k]
            np.testing.assert_allclose(loc, want_loc, atol=1e-6)
            assert score == pytest.approx(record["scores_3d"][k], abs=1e-7)
            np.testing.assert_allclose(dims, [box[3], box[5], box[4]], atol=1e-6)  # (l, h, w) = (dx, dz, dy)
            assert abs((ry - want_ry + math.pi) % (2 * math.pi) - math.pi) < 1e-6
            assert name == record["label_names"][k]


def test_pictures_on_request_and_arrays_get_index_ids(checkpoint, tmp_path):
    inferencer = RadarDet3DInferencer(str(DEMO_CONFIG), str(checkpoint), device="cpu", show_progress=False)
    rng = np.random.default_rng(0)
    frames = [np.concatenate([rng.uniform([1, -20, -2], [45, 20, 1], (n, 3)), rng.normal(size=(n, 4))], 1)
              .astype(np.float32) for n in (50, 80)]
    out = inferencer(frames, out_dir=str(tmp_path), draw_bev=True, batch_size=2)
    assert out["visualization"] == [str(tmp_path / "000000_bev.png"), str(tmp_path / "000001_bev.png")]
    assert all(os.path.getsize(p) > 1000 for p in out["visualization"])
    assert sorted(os.listdir(tmp_path)) == ["000000.json", "000000_bev.png", "000001.json", "000001_bev.png"]
    # Batch 1 and no out_dir (nothing written): the same boxes up to the float rounding of batched attention.
    samples = inferencer(frames, return_datasamples=True)["predictions"]
    torch.testing.assert_close(samples[1].pred_instances_3d.bboxes_3d,
                               torch.tensor(json.loads((tmp_path / "000001.json").read_text())["bboxes_3d"]),
                               rtol=0, atol=1e-4)


def test_input_errors(inferencer, vod_example, tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "readme.txt").write_text("no points here")
    frame = _velodyne(vod_example) / "00549.bin"
    for folder in ("a", "b"):
        (tmp_path / folder / "00549.bin").write_bytes(frame.read_bytes())
    with pytest.raises(ValueError, match=r"two inputs have the frame id '00549' \(.*a/00549\.bin and .*b/00549\.bin\)"):
        inferencer([str(tmp_path / "a"), str(tmp_path / "b")], out_dir=str(tmp_path / "out"))
    assert not (tmp_path / "out").exists()  # refused before anything was written
    with pytest.raises(ValueError, match=r"notes: the folder holds no point files \(\.bin, \.npy, \.pcd\)"):
        inferencer(str(tmp_path / "notes"))
    with pytest.raises(FileNotFoundError, match=r"input not found: .*nothing\.bin"):
        inferencer(str(tmp_path / "nothing.bin"))
    with pytest.raises(ValueError, match=r"batch_size must be >= 1, got 0"):
        inferencer(str(frame), batch_size=0)


def _infer_tool(*args):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO_ROOT), os.environ.get("PYTHONPATH", "")]))
    return subprocess.run([sys.executable, str(REPO_ROOT / "tools" / "infer.py"), *map(str, args)], env=env,
                          capture_output=True, text=True, timeout=300, cwd=REPO_ROOT)


@pytest.mark.slow
def test_the_infer_tool_writes_every_output(checkpoint, vod_example, tmp_path):
    frames = [_velodyne(vod_example) / f"{frame}.bin" for frame in ("00549", "01047")]
    calib = vod_example / "radar" / "training" / "calib"
    proc = _infer_tool(DEMO_CONFIG, checkpoint, *frames, "--out-dir", tmp_path, "--calib", calib, "--show",
                       "--score-thr", "0.1")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert sorted(p.name for p in tmp_path.rglob("*") if p.is_file()) == \
        ["00549.json", "00549.txt", "00549_bev.png", "01047.json", "01047.txt", "01047_bev.png"]
    total = sum(len(json.loads((tmp_path / f"{f}.json").read_text())["bboxes_3d"]) for f in ("00549", "01047"))
    assert f"2 frame(s), {total} box(es) with score >= 0.1 (fp32)" in proc.stdout


@pytest.mark.slow
def test_the_infer_tool_names_a_bad_input(checkpoint, tmp_path):
    (tmp_path / "frame.ply").write_text("ply")
    proc = _infer_tool(DEMO_CONFIG, checkpoint, tmp_path / "frame.ply", "--out-dir", tmp_path / "out")
    # A diagnosed bad input: one line naming the file, exit code 2, no traceback (rgd3d_plugin.cli.errors).
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert proc.stderr.strip().splitlines()[-1].startswith("error: ") and \
        "frame.ply: unknown point file extension '.ply'" in proc.stderr.strip().splitlines()[-1]
    proc = _infer_tool(DEMO_CONFIG, tmp_path / "none.pth", tmp_path / "frame.ply", "--out-dir", tmp_path / "out")
    assert proc.returncode == 2 and "checkpoint" in proc.stderr and "none.pth does not exist" in proc.stderr

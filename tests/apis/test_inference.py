"""init_detector / inference_detector: the same predictions as the dataset path of tools/test.py, every frame
format, the camera crop, and a clear error for every bad input."""

import numpy as np
import pytest
import torch
from mmengine.dataset import pseudo_collate

from rgd3d_plugin import precision
from rgd3d_plugin.apis import inference_detector, init_detector
from rgd3d_plugin.apis.pipeline import FramePipeline
from rgd3d_plugin.datasets.info_builder import create_infos, vod_layout
from rgd3d_plugin.precision import model_precision
from tests.apis.helpers import DEMO_CONFIG

VOD_FIELDS = ("x", "y", "z", "RCS", "v_r", "v_r_compensated", "time")


def _frames(vod_example):
    return sorted((vod_example / "radar" / "training" / "velodyne").glob("*.bin"))


def _same(a, b):
    pa, pb = a.pred_instances_3d, b.pred_instances_3d
    return all(torch.equal(getattr(pa, k), getattr(pb, k)) for k in ("bboxes_3d", "scores_3d", "labels_3d"))


def _synthetic_frame(n=300, seed=1):
    rng = np.random.default_rng(seed)
    xyz = rng.uniform([1, -20, -2], [45, 20, 1.5], (n, 3))
    feats = np.stack([rng.normal(-12, 13, n), rng.normal(-2.8, 1.9, n), rng.normal(0, 1.9, n), np.zeros(n)], 1)
    return np.concatenate([xyz, feats], 1).astype(np.float32)


def write_pcd(path, points, names, binary):
    header = (f"VERSION 0.7\nFIELDS {' '.join(names)}\nSIZE {' '.join(['4'] * len(names))}\n"
              f"TYPE {' '.join(['F'] * len(names))}\nCOUNT {' '.join(['1'] * len(names))}\nWIDTH {len(points)}\n"
              f"HEIGHT 1\nPOINTS {len(points)}\nDATA {'binary' if binary else 'ascii'}\n")
    if binary:
        path.write_bytes(header.encode() + np.ascontiguousarray(points, dtype="<f4").tobytes())
    else:
        path.write_text(header + "".join(" ".join(repr(float(v)) for v in row) + "\n" for row in points))


def test_predictions_equal_the_dataset_path_of_tools_test(demo_model, vod_example, tmp_path):
    """create_data's FOV-cropped frames through the test dataset and test_step (what tools/test.py runs) vs the
    raw point files with the calibration folder."""
    from rgd3d_plugin.registry import DATASETS

    create_infos(vod_layout(str(vod_example), radar_scans=1), str(tmp_path), progress=False)
    dataset_cfg = dict(demo_model.cfg.test_dataloader.dataset, data_root=str(tmp_path),
                       ann_file="vod_radar_infos_val.pkl")
    dataset = DATASETS.build(dataset_cfg)
    calib = vod_example / "radar" / "training" / "calib"
    assert len(dataset) == 3
    for i in range(len(dataset)):
        sample = dataset[i]
        frame = sample["data_samples"].metainfo["sample_idx"]
        want = demo_model.test_step(pseudo_collate([sample]))[0]
        got, data = inference_detector(demo_model, vod_example / "radar" / "training" / "velodyne" / f"{frame}.bin",
                                       calib=calib)
        assert torch.equal(data["inputs"]["points"], sample["inputs"]["points"])  # what the model was given
        assert len(want.pred_instances_3d) > 0 and _same(got, want), frame
        assert got.metainfo["sample_idx"] == frame and got.metainfo["image_shape"] == (1216, 1936)


def test_every_frame_format_gives_the_same_boxes(demo_model, tmp_path):
    points = _synthetic_frame()
    points.tofile(tmp_path / "f.bin")
    np.save(tmp_path / "f.npy", points.astype(np.float64))  # any real dtype
    write_pcd(tmp_path / "ascii.pcd", points, VOD_FIELDS, binary=False)
    # Another field order and other names, mapped by pcd_fields.
    order = [6, 0, 4, 1, 5, 2, 3]
    write_pcd(tmp_path / "renamed.pcd", points[:, order], ["t", "x", "doppler", "y", "vc", "z", "rcs"], binary=True)
    want, _ = inference_detector(demo_model, str(tmp_path / "f.bin"))
    assert len(want.pred_instances_3d) > 0
    for frame in (tmp_path / "f.npy", tmp_path / "ascii.pcd", points, torch.from_numpy(points)):
        assert _same(inference_detector(demo_model, frame)[0], want)
    renamed, _ = inference_detector(demo_model, tmp_path / "renamed.pcd",
                                    pcd_fields=["x", "y", "z", "rcs", "doppler", "vc", "t"])
    assert _same(renamed, want)
    # mmdet3d 1.4's shapes: (result, data) for one frame, two lists for a list.
    several, datas = inference_detector(demo_model, [tmp_path / "f.bin", points])
    assert isinstance(several, list) and len(several) == 2 and all(_same(s, want) for s in several)
    assert isinstance(datas, list) and len(datas) == 2
    assert torch.equal(datas[0]["inputs"]["points"], datas[1]["inputs"]["points"])
    assert datas[0]["data_samples"].metainfo["lidar_path"] == str(tmp_path / "f.bin")


def test_nan_points_are_dropped_and_counted(demo_model, tmp_path, log_messages):
    points = _synthetic_frame()
    nan_row = np.full((1, 7), np.nan, np.float32)
    inf_row = np.ones((1, 7), np.float32)
    inf_row[0, 4] = np.inf  # one non-finite value in a feature column is enough
    dirty = np.concatenate([points[:5], nan_row, points[5:100], inf_row, points[100:]])
    dirty.tofile(tmp_path / "dirty.bin")
    got, _ = inference_detector(demo_model, tmp_path / "dirty.bin")
    assert _same(got, inference_detector(demo_model, points)[0])
    assert any(m.endswith("dirty.bin: dropped 2 of 302 points with NaN or Inf values") for m in log_messages)


def test_an_empty_file_gives_an_empty_result(demo_model, tmp_path):
    (tmp_path / "empty.bin").write_bytes(b"")
    result, _ = inference_detector(demo_model, tmp_path / "empty.bin")
    assert result.pred_instances_3d.bboxes_3d.shape == (0, 7) and len(result.pred_instances_3d.scores_3d) == 0
    out_of_range = _synthetic_frame(20)
    out_of_range[:, 0] = -5.0  # behind the radar: the range filter leaves nothing
    assert len(inference_detector(demo_model, out_of_range)[0].pred_instances_3d) == 0


@pytest.mark.parametrize("make, message", [
    (lambda d: (d / "f.txt").write_text("1 2 3"), r"f\.txt: unknown point file extension '\.txt'; expected one "
                                                  r"of \.bin, \.npy, \.pcd"),
    (lambda d: np.zeros(15, np.float32).tofile(d / "f.bin"),
     r"f\.bin: 60 bytes is not a multiple of 28 bytes \(7 float32 columns per point\)"),
    (lambda d: np.save(d / "f.npy", np.zeros((4, 5), np.float32)),
     r"f\.npy: points must have shape \[N, 7\] \(x, y, z, RCS, v_r, v_r_compensated, time: the config's "
     r"LoadPointsFromFile load_dim\), got \[4, 5\]"),
    (lambda d: np.save(d / "f.npy", np.array([["a"] * 7])), r"f\.npy: points must be real numbers, got dtype <U1"),
    (lambda d: np.save(d / "f.npy", np.array([{}], dtype=object)), r"f\.npy: not a numeric \.npy array"),
    (lambda d: write_pcd(d / "f.pcd", np.zeros((3, 4), np.float32), ["x", "y", "z", "RCS"], binary=True),
     r"f\.pcd: PCD fields 'v_r', 'v_r_compensated', 'time' missing \(the file has: x, y, z, RCS\)"),
])
def test_bad_files_are_refused_with_their_name(demo_model, tmp_path, make, message):
    make(tmp_path)
    path = next(p for p in tmp_path.iterdir())
    with pytest.raises(ValueError, match=message):
        inference_detector(demo_model, path)


def test_bad_arrays_and_paths(demo_model, tmp_path):
    with pytest.raises(ValueError, match=r"points: points must have shape \[N, 7\] .* got \[10, 4\]"):
        inference_detector(demo_model, np.zeros((10, 4), np.float32))
    with pytest.raises(TypeError, match=r"a frame must be a file path, a numpy array or a torch tensor, got list"):
        inference_detector(demo_model, [[1.0] * 7])
    with pytest.raises(FileNotFoundError, match=r"point file not found: .*missing\.bin"):
        inference_detector(demo_model, tmp_path / "missing.bin")
    with pytest.raises(ValueError, match=r"pcd_fields names 3 fields \(x, y, z\), but the config's points have 7"):
        write_pcd(tmp_path / "f.pcd", np.zeros((2, 7), np.float32), VOD_FIELDS, binary=False)
        inference_detector(demo_model, tmp_path / "f.pcd", pcd_fields=["x", "y", "z"])
    with pytest.raises(ValueError, match=r"model has no cfg: build it with rgd3d_plugin\.apis\.init_detector"):
        inference_detector(torch.nn.Linear(2, 2), np.zeros((1, 7), np.float32))


def _project(points, calib):
    """Camera pixel (u, v) and depth of radar points: P2 @ R0_rect @ Tr_velo_to_cam, written out in float64."""
    mat = calib["P2"] @ calib["R0_rect"] @ calib["Tr_velo_to_cam"]
    out = []
    for x, y, z in points[:, :3].astype(np.float64):
        u, v, w, _ = mat @ np.array([x, y, z, 1.0])
        out.append((u / w, v / w, w))
    return np.array(out)


def test_the_camera_crop_keeps_the_points_in_view(demo_model, vod_example, log_messages):
    from rgd3d_plugin.datasets.kitti_io import read_calib

    calib_dir = vod_example / "radar" / "training" / "calib"
    frame = _frames(vod_example)[0]
    points = np.fromfile(frame, dtype=np.float32).reshape(-1, 7)
    calib = read_calib(str(calib_dir / f"{frame.stem}.txt"))
    uvw = _project(points, calib)
    pc_range = demo_model.cfg.point_cloud_range
    in_view = (uvw[:, 2] > 0.001) & (uvw[:, 2] < 100) & (uvw[:, 0] >= 0) & (uvw[:, 0] <= 1936) & \
        (uvw[:, 1] >= 0) & (uvw[:, 1] <= 1216)
    in_range = np.all((points[:, :3] > pc_range[:3]) & (points[:, :3] < pc_range[3:]), axis=1)
    for calib_arg in (calib_dir, calib_dir / f"{frame.stem}.txt", calib):
        packed = FramePipeline(demo_model.cfg, calib=calib_arg)(str(frame))
        assert len(packed["inputs"]["points"]) == int((in_view & in_range).sum()) < int(in_range.sum())
    assert any(f"dropped {int((~in_view).sum())} of {len(points)} points outside the camera's field of view" in m
               for m in log_messages)
    uncropped = FramePipeline(demo_model.cfg)
    assert len(uncropped(str(frame))["inputs"]["points"]) == int(in_range.sum())
    uncropped(str(frame))
    notes = [m for m in log_messages if m.startswith("no calibration given")]
    assert len(notes) == 1  # once per pipeline, not per frame


def test_a_missing_calibration_is_named(demo_model, vod_example, tmp_path):
    with pytest.raises(FileNotFoundError, match=r"no calibration for frame 00549: .*empty/00549\.txt does not exist"):
        (tmp_path / "empty").mkdir()
        inference_detector(demo_model, _frames(vod_example)[0], calib=tmp_path / "empty")


def test_bf16_falls_back_to_fp32_with_a_note_where_the_cpu_lacks_it(monkeypatch, demo_model, log_messages):
    monkeypatch.setattr(precision, "bf16_supported", lambda device: False)
    model = init_detector(str(DEMO_CONFIG), precision="bf16")
    assert model_precision(model) == "fp32"
    assert all(p.dtype == torch.float32 for p in model.parameters())
    assert any(m.startswith("precision bf16: cpu has no native bf16 support") for m in log_messages)


def test_init_detector_errors(tmp_path):
    with pytest.raises(ValueError, match=r"precision must be one of \('fp32', 'bf16'\), got 'fp16'"):
        init_detector(str(DEMO_CONFIG), precision="fp16")
    with pytest.raises(FileNotFoundError, match=r"config .*nope\.py does not exist"):
        init_detector(str(tmp_path / "nope.py"))
    with pytest.raises(FileNotFoundError, match=r"checkpoint .*nope\.pth does not exist"):
        init_detector(str(DEMO_CONFIG), str(tmp_path / "nope.pth"))
    with pytest.raises(TypeError, match=r"config must be a file path or a Config, got int"):
        init_detector(3)


def test_init_detector_loads_the_checkpoint_and_takes_a_config_object(demo_model, tmp_path):
    from mmengine.config import Config

    checkpoint = tmp_path / "weights.pth"
    torch.save(dict(state_dict=demo_model.state_dict(), meta=dict()), checkpoint)
    cfg = Config.fromfile(str(DEMO_CONFIG))
    model = init_detector(cfg, str(checkpoint), cfg_options=dict(model=dict(test_cfg=dict(pts=dict(post_max_size=5)))))
    assert model.cfg.model.test_cfg.pts.post_max_size == 5 and cfg.model.test_cfg.pts.post_max_size != 5
    assert model.dataset_meta == dict(classes=["Car", "Pedestrian", "Cyclist"])
    for key, value in demo_model.state_dict().items():
        assert torch.equal(model.state_dict()[key], value), key
    result, _ = inference_detector(model, _synthetic_frame())
    counts = torch.bincount(result.pred_instances_3d.labels_3d, minlength=3)
    assert (counts <= 5).all() and counts.sum() > 0  # at most post_max_size per task (one class each)

"""tools/create_data.py on the real sample frames: info contents, the FOV crop, layouts and errors."""
import os

import mmengine
import numpy as np
import pytest
from mmengine.config import Config

from rgd3d_plugin.datasets.info_builder import create_infos, tj4d_layout, vod_layout
from rgd3d_plugin.datasets.kitti_io import read_calib, read_label, read_points
from rgd3d_plugin.testing.scripts import load_script
from tests import REPO_ROOT

create_data = load_script(REPO_ROOT / "tools" / "create_data.py")


def _fov_oracle(points, calib, height, width):
    """Loop over points: camera = R0 @ Tr @ p, pixel = P2 @ camera; keep depth in (0.001, 100) inside the image."""
    keep = []
    for p in points[:, :3].astype(np.float64):
        cam = calib["R0_rect"] @ calib["Tr_velo_to_cam"] @ np.append(p, 1.0)
        pix = calib["P2"] @ cam
        u, v, w = pix[0] / pix[2], pix[1] / pix[2], pix[2]
        keep.append(0.001 < w < 100 and 0 <= u <= width and 0 <= v <= height)
    return np.array(keep)


def test_create_data_cli_vod(tmp_path, vod_example, capsys):
    out = tmp_path / "vod"
    assert create_data.main(["vod", "--root-path", str(vod_example), "--radar-scans", "1",
                             "--out-dir", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert f"val: {out / 'vod_radar_infos_val.pkl'}" in printed
    info = mmengine.load(out / "vod_radar_infos_val.pkl")
    assert info["metainfo"]["dataset"] == "vod" and info["metainfo"]["num_pts_feats"] == 7
    assert [d["sample_idx"] for d in info["data_list"]] == ["00549", "01047", "01201"]
    train_dir = vod_example / "radar" / "training"
    for record in info["data_list"]:
        frame = record["sample_idx"]
        assert record["lidar_points"]["lidar_path"] == f"radar/training/velodyne_reduced/{frame}.bin"
        assert record["image"]["image_shape"] == (1216, 1936) and record["image"]["image_shape_from_file"]
        calib = read_calib(str(train_dir / "calib" / f"{frame}.txt"))
        for key in ("P2", "R0_rect", "Tr_velo_to_cam"):
            np.testing.assert_array_equal(record["calib"][key], calib[key])
        raw = read_label(str(train_dir / "label_2" / f"{frame}.txt"))
        assert set(record["annos"]) == set(raw)
        for key in raw:  # every label line kept, all classes
            np.testing.assert_array_equal(record["annos"][key], raw[key])
        points = read_points(str(train_dir / "velodyne" / f"{frame}.bin"), 7)
        reduced = read_points(str(out / record["lidar_points"]["lidar_path"]), 7)
        np.testing.assert_array_equal(reduced, points[_fov_oracle(points, calib, 1216, 1936)])
        assert 0 < len(reduced) < len(points)


def test_create_data_tj4d_all_frames(tmp_path, tj4d_sample):
    out = tmp_path / "tj4d"
    assert create_data.main(["tj4d", "--root-path", str(tj4d_sample), "--out-dir", str(out), "--no-progress"]) == 0
    info = mmengine.load(out / "tj4d_infos_test.pkl")
    ids = [f"{i:06d}" for i in range(70070, 70111)]
    assert [d["sample_idx"] for d in info["data_list"]] == ids
    for record in info["data_list"]:
        # the sample has no images: the documented default size, flagged as such
        assert record["image"]["image_shape"] == (960, 1280) and not record["image"]["image_shape_from_file"]
        assert os.path.isfile(out / record["lidar_points"]["lidar_path"])
    record = info["data_list"][0]
    points = read_points(str(tj4d_sample / "training" / "velodyne" / "070070.bin"), 8)
    reduced = read_points(str(out / record["lidar_points"]["lidar_path"]), 8)
    np.testing.assert_array_equal(reduced, points[_fov_oracle(points, record["calib"], 960, 1280)])
    assert record["lidar_points"]["num_points_uncropped"] == len(points) == 3159


def test_create_data_image_shape_option_and_argument_errors(tmp_path, tj4d_sample, monkeypatch):
    out = tmp_path / "o"
    create_data.main(["tj4d", "--root-path", str(tj4d_sample), "--out-dir", str(out), "--no-progress",
                      "--image-shape", "100", "200"])
    assert mmengine.load(out / "tj4d_infos_full.pkl")["data_list"][0]["image"]["image_shape"] == (100, 200)
    with pytest.raises(SystemExit, match="applies to VoD only"):
        create_data.main(["tj4d", "--root-path", str(tj4d_sample), "--radar-scans", "5"])
    with pytest.raises(SystemExit, match="no such folder"):
        create_data.main(["vod", "--root-path", str(tmp_path / "nowhere")])
    monkeypatch.setattr(create_data.os, "access", lambda path, mode: False)  # a read-only root
    with pytest.raises(SystemExit, match="is not writable: pass --out-dir"):
        create_data.main(["tj4d", "--root-path", str(tj4d_sample)])


def _link(src, dst):
    os.makedirs(os.path.dirname(dst), exist_ok=True)
    os.symlink(src, dst)


def test_vod_layouts_authors_naming_and_fallbacks(tmp_path, vod_example):
    radar = vod_example / "radar"
    # the authors' `radar_5frames` naming, with the whole folder present
    _link(radar, tmp_path / "a" / "radar_5frames")
    layout = vod_layout(str(tmp_path / "a"), 5)
    assert layout.radar_folder == "radar_5frames" and layout.info_prefix == "vod_radar_5_scans"
    vod_config = Config.fromfile(str(REPO_ROOT / "configs" / "_base_" / "datasets" / "vod.py"))
    assert vod_config.info_prefix == layout.info_prefix
    # the release layout: radar_5_scans with its own velodyne; calib, labels, images and splits from radar/
    _link(radar, tmp_path / "b" / "radar")
    _link(radar / "training" / "velodyne", tmp_path / "b" / "radar_5_scans" / "training" / "velodyne")
    layout = vod_layout(str(tmp_path / "b"), 5)
    assert layout.velodyne_dir.endswith(os.path.join("radar_5_scans", "training", "velodyne"))
    assert layout.calib_dir.endswith(os.path.join("radar", "training", "calib"))
    assert layout.imagesets_dir.endswith(os.path.join("radar", "ImageSets"))
    written = create_infos(layout, str(tmp_path / "out"), progress=False)
    record = mmengine.load(written["val"])["data_list"][0]
    assert record["lidar_points"]["lidar_path"] == "radar_5_scans/training/velodyne_reduced/00549.bin"
    assert record["image"]["image_shape_from_file"]


def test_layout_errors_name_what_is_missing(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"no VoD 5-scan radar folder; looked for: .*radar_5_scans, "
                                                r".*radar_5frames"):
        vod_layout(str(tmp_path), 5)
    with pytest.raises(ValueError, match=r"radar_scans must be one of \[1, 3, 5\], got 2"):
        vod_layout(str(tmp_path), 2)
    os.makedirs(tmp_path / "training" / "velodyne")
    with pytest.raises(FileNotFoundError, match=r"no TJ4DRadSet calib folder; looked for: .*training/calib"):
        tj4d_layout(str(tmp_path))


def test_vod_test_split_is_read_from_testing(tmp_path, vod_example):
    # VoD ships its unlabelled test frames under `testing/`; a split listing them must prepare without labels.
    radar = vod_example / "radar"
    root = tmp_path / "vod"
    for kind in ("velodyne", "calib", "label_2", "image_2"):
        _link(radar / "training" / kind, root / "radar" / "training" / kind)
    testing = root / "radar" / "testing"
    for kind in ("velodyne", "calib"):
        os.makedirs(testing / kind)
    source = radar / "training"
    (testing / "velodyne" / "09999.bin").write_bytes((source / "velodyne" / "00549.bin").read_bytes())
    (testing / "calib" / "09999.txt").write_text((source / "calib" / "00549.txt").read_text())
    os.makedirs(root / "radar" / "ImageSets")
    (root / "radar" / "ImageSets" / "val.txt").write_text("00549\n")
    (root / "radar" / "ImageSets" / "test.txt").write_text("09999\n")
    written = create_infos(vod_layout(str(root), 1), str(tmp_path / "out"), progress=False)
    test_record = mmengine.load(written["test"])["data_list"][0]
    assert test_record["lidar_points"]["lidar_path"] == "radar/testing/velodyne_reduced/09999.bin"
    assert "annos" not in test_record and not test_record["image"]["image_shape_from_file"]
    reduced = read_points(str(tmp_path / "out" / test_record["lidar_points"]["lidar_path"]), 7)
    val_record = mmengine.load(written["val"])["data_list"][0]
    same_frame = read_points(str(tmp_path / "out" / val_record["lidar_points"]["lidar_path"]), 7)
    # the test copy has no image, so its crop uses the default VoD shape, which equals the real image size
    np.testing.assert_array_equal(reduced, same_frame)
    assert "annos" in val_record

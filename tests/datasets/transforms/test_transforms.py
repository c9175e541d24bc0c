"""Transforms: loading and normalisation, duplicates, augmentations keeping points in their boxes, filters."""
import math
from unittest import mock

import numpy as np
import pytest
import torch

from rgd3d_plugin.datasets.kitti_io import read_calib, read_label, write_points
from rgd3d_plugin.datasets.transforms import (
    GlobalRotScaleTrans,
    LoadAnnotations3D,
    LoadPointsFromFile,
    ObjectNameFilter,
    ObjectRangeFilter,
    Pack3DDetInputs,
    PointShuffle,
    PointsRangeFilter,
    RandomFlip3D,
    RemoveDuplicatePoints,
)
from rgd3d_plugin.structures import camera_to_radar_boxes, points_in_boxes
from rgd3d_plugin.structures.data_sample import Det3DDataSample
from tests import REPO_ROOT

CONFIGS = REPO_ROOT / "configs" / "_base_" / "datasets"
# The authors' constants (docs/reference-implementation.md §3), typed in by hand
VOD_MEAN, VOD_STD = [0, 0, 0, -12.339, -2.818, 0.037, 0], [1, 1, 1, 13.240, 1.926, 1.929, 1]
TJ4D_MEAN, TJ4D_STD = [0, 0, 0, -6.569, 86.196, 10.526, -1.093, -0.347], [1, 1, 1, 1.496, 70.192, 3.643, 20.438, 3.902]


def test_config_constants_are_the_spec_values():
    from mmengine.config import Config
    for name, mean, std in (("vod", VOD_MEAN, VOD_STD), ("tj4d", TJ4D_MEAN, TJ4D_STD)):
        cfg = Config.fromfile(str(CONFIGS / f"{name}.py"))
        for pipeline in (cfg.train_pipeline, cfg.test_pipeline):
            assert pipeline[0]["norm_mean"] == mean and pipeline[0]["norm_std"] == std


def test_load_points_normalises_every_column(tmp_path):
    rng = np.random.default_rng(0)
    points = rng.normal(size=(50, 7)).astype(np.float32) * 10
    write_points(str(tmp_path / "p.bin"), points)
    out = LoadPointsFromFile(load_dim=7, use_dim=[0, 1, 2, 3, 6], norm_mean=VOD_MEAN, norm_std=VOD_STD)(
        dict(lidar_path=str(tmp_path / "p.bin"), num_pts_feats=7))
    for n in range(50):
        for j, col in enumerate([0, 1, 2, 3, 6]):
            expected = (float(points[n, col]) - VOD_MEAN[col]) / VOD_STD[col]
            assert out["points"][n, j] == pytest.approx(expected, rel=1e-6, abs=1e-6)
    assert out["points"].dtype == np.float32 and out["num_pts_feats"] == 5


def test_load_points_drops_non_finite_with_a_logged_count(tmp_path):
    points = np.ones((6, 8), dtype=np.float32)
    points[1, 4] = np.nan
    points[4, 0] = np.inf
    points[5, 7] = -np.inf
    write_points(str(tmp_path / "bad.bin"), points)
    with mock.patch("rgd3d_plugin.datasets.transforms.loading.print_log") as log:
        out = LoadPointsFromFile(load_dim=8, use_dim=8)(dict(lidar_path=str(tmp_path / "bad.bin")))
    assert out["points"].shape == (3, 8) and np.isfinite(out["points"]).all()
    assert "bad.bin: dropped 3 of 6 points with NaN or Inf values" in log.call_args.args[0]


def test_load_points_errors(tmp_path):
    write_points(str(tmp_path / "p.bin"), np.zeros((3, 7)))
    with pytest.raises(ValueError, match=r"p\.bin: the info file says 7 columns per point, but load_dim is 8"):
        LoadPointsFromFile(load_dim=8, use_dim=8)(dict(lidar_path=str(tmp_path / "p.bin"), num_pts_feats=7))
    with pytest.raises(ValueError, match=r"norm_mean and norm_std need 7 values \(load_dim\), got 8 and 8"):
        LoadPointsFromFile(load_dim=7, use_dim=7, norm_mean=TJ4D_MEAN, norm_std=TJ4D_STD)
    with pytest.raises(ValueError, match="use_dim 9 must select columns of the 8 loaded ones"):
        LoadPointsFromFile(load_dim=8, use_dim=9)
    with pytest.raises(ValueError, match="norm_std must be > 0"):
        LoadPointsFromFile(load_dim=1, use_dim=1, norm_mean=[0], norm_std=[0])


def test_remove_duplicates_matches_brute_force():
    rng = np.random.default_rng(1)
    base = rng.uniform(-50, 50, (40, 3))
    copies = base[rng.integers(0, 40, 30)] + rng.uniform(-3e-5, 3e-5, (30, 3))  # within the 1e-4 grid cell
    xyz = np.concatenate([base, copies])
    points = np.concatenate([xyz, rng.normal(size=(70, 5))], axis=1).astype(np.float32)
    out = RemoveDuplicatePoints(atol=1e-4)(dict(points=points))["points"]
    groups = {}
    for p in points.astype(np.float64):
        groups.setdefault(tuple(int(round(c / 1e-4)) for c in p[:3]), []).append(p)
    expected = np.array([np.mean(groups[k], axis=0) for k in sorted(groups)])  # lexicographic order
    assert len(out) == len(expected) < len(points)
    np.testing.assert_allclose(out, expected, rtol=1e-6, atol=1e-5)


def _tj4d_frame(tj4d_sample):
    root = tj4d_sample / "training"
    points = np.fromfile(root / "velodyne" / "070070.bin", np.float32).reshape(-1, 8)
    annos, calib = read_label(str(root / "label_2" / "070070.txt")), read_calib(str(root / "calib" / "070070.txt"))
    boxes = camera_to_radar_boxes(annos["location"], annos["dimensions"], annos["rotation_y"], calib)
    return points, boxes.astype(np.float32)


def _synthetic_frame():
    """Boxes with points well inside each (10% margin) and points well outside all of them."""
    rng = np.random.default_rng(2)
    boxes = np.array([[10, -3, -1, 4, 2, 1.5, 0.4], [25, 6, -0.5, 0.8, 0.6, 1.7, -2.0],
                      [40, 0, 0, 2, 0.7, 1.6, 3.0]], dtype=np.float64)
    inner = []
    for x, y, z, dx, dy, dz, yaw in boxes:
        local = rng.uniform(-0.4, 0.4, (20, 3)) * [dx, dy, dz] + [0, 0, dz / 2]
        c, s = math.cos(yaw), math.sin(yaw)
        inner.append(np.stack([x + c * local[:, 0] - s * local[:, 1], y + s * local[:, 0] + c * local[:, 1],
                               z + local[:, 2]], 1))
    outer = rng.uniform([0, -20, -3], [50, 20, 2], (300, 3))
    outer = outer[~points_in_boxes(outer, boxes * [1, 1, 1, 1.3, 1.3, 1.3, 1]  # keep a margin around boxes
                                   - [0, 0, 0.2, 0, 0, 0, 0]).any(1)]
    xyz = np.concatenate(inner + [outer])
    return np.concatenate([xyz, np.ones((len(xyz), 4))], 1).astype(np.float32), boxes.astype(np.float32)


@pytest.mark.parametrize("frame", ["tj4d", "synthetic"])
def test_augmentations_keep_points_inside_their_boxes(frame, request):
    if frame == "tj4d":
        points, boxes = _tj4d_frame(request.getfixturevalue("tj4d_sample"))
    else:
        points, boxes = _synthetic_frame()
    before = points_in_boxes(points.astype(np.float64), boxes.astype(np.float64))
    assert before.sum() >= 20
    np.random.seed(3)
    augs = [GlobalRotScaleTrans(rot_range=[-0.3925, 0.3925], scale_ratio_range=[0.95, 1.05],
                                translation_std=[0.5, 0.5, 0.1]),
            RandomFlip3D(flip_ratio_bev_horizontal=1.0), RandomFlip3D(flip_ratio_bev_vertical=1.0)]
    for trial in range(5):
        results = dict(points=points.copy(), gt_bboxes_3d=boxes.copy())
        for aug in augs:
            results = aug(results)
        after = points_in_boxes(results["points"].astype(np.float64), results["gt_bboxes_3d"].astype(np.float64))
        changed = np.argwhere(after != before)
        if frame == "synthetic":
            assert len(changed) == 0
        else:  # real points can lie on a face: a float32 rounding may move one across it, no more
            assert len(changed) <= 1, changed
        np.testing.assert_array_equal(results["points"][:, 3:], points[:, 3:])  # features unchanged (ref §3)


def test_rotation_scale_translation_formulas():
    points = np.array([[10.0, 0.0, 1.0, 7.0], [0.0, 5.0, -1.0, 8.0]], dtype=np.float32)
    boxes = np.array([[10.0, 0.0, 1.0, 4.0, 2.0, 1.0, 0.5]], dtype=np.float32)
    aug = GlobalRotScaleTrans(rot_range=[math.pi / 2, math.pi / 2], scale_ratio_range=[2, 2],
                              translation_std=[0, 0, 0])
    out = aug(dict(points=points, gt_bboxes_3d=boxes))
    # counter-clockwise by 90 degrees: (x, y) -> (-y, x), then doubled
    np.testing.assert_allclose(out["points"], [[0, 20, 2, 7], [-10, 0, -2, 8]], atol=1e-5)
    np.testing.assert_allclose(out["gt_bboxes_3d"], [[0, 20, 2, 8, 4, 2, 0.5 + math.pi / 2]], atol=1e-5)
    assert out["pcd_rotation_angle"] == pytest.approx(math.pi / 2) and out["pcd_scale_factor"] == 2
    flipped = RandomFlip3D(flip_ratio_bev_horizontal=1.0)(dict(points=points, gt_bboxes_3d=boxes))
    np.testing.assert_allclose(flipped["points"][:, 1], -points[:, 1])
    np.testing.assert_allclose(flipped["gt_bboxes_3d"][0, 6], -0.5)
    assert flipped["pcd_horizontal_flip"] and not flipped["pcd_vertical_flip"]
    kept = RandomFlip3D(flip_ratio_bev_horizontal=0.0)(dict(points=points, gt_bboxes_3d=boxes))
    np.testing.assert_array_equal(kept["points"], points)
    empty = aug(dict(points=points, gt_bboxes_3d=np.zeros((0, 7), np.float32)))  # no boxes: still fine
    assert empty["gt_bboxes_3d"].shape == (0, 7)


def test_points_range_filter_is_strict():
    pcr = [0, -25.6, -3, 51.2, 25.6, 2]
    inside = [[1e-3, 0, 0], [51.199, 25.599, 1.999], [10, -25.599, -2.999]]
    on_bounds = [[0, 0, 0], [51.2, 0, 0], [10, -25.6, 0], [10, 25.6, 0], [10, 0, -3], [10, 0, 2], [60, 0, 0]]
    points = np.array(inside + on_bounds, dtype=np.float32)
    out = PointsRangeFilter(pcr)(dict(points=points))["points"]
    np.testing.assert_array_equal(out, points[:3])


def test_object_range_filter_is_strict_on_bev_centre_and_wraps_yaw():
    pcr = [0, -25.6, -3, 51.2, 25.6, 2]
    boxes = np.array([[10, 0, -50, 1, 1, 1, 4.0],  # z far outside: kept (BEV test only); yaw wrapped
                      [0, 0, 0, 1, 1, 1, 0], [51.2, 0, 0, 1, 1, 1, 0], [10, 25.6, 0, 1, 1, 1, 0],
                      [51.19, -25.59, 0, 1, 1, 1, -4.0]], dtype=np.float32)
    out = ObjectRangeFilter(pcr)(dict(gt_bboxes_3d=boxes, gt_labels_3d=np.arange(5)))
    np.testing.assert_array_equal(out["gt_labels_3d"], [0, 4])
    np.testing.assert_allclose(out["gt_bboxes_3d"][:, 6], [4.0 - 2 * math.pi, -4.0 + 2 * math.pi], rtol=1e-6)


def test_object_name_filter_and_range_argument_errors():
    out = ObjectNameFilter(["Car", "Pedestrian"])(dict(gt_bboxes_3d=np.arange(35.0).reshape(5, 7),
                                                       gt_labels_3d=np.array([0, -1, 1, 2, 0])))
    np.testing.assert_array_equal(out["gt_labels_3d"], [0, 1, 0])
    np.testing.assert_array_equal(out["gt_bboxes_3d"][:, 0], [0, 14, 28])
    with pytest.raises(ValueError, match=r"point_cloud_range must be \[xmin, ymin, zmin, xmax, ymax, zmax\]"):
        PointsRangeFilter([0, 0, 0, 1, 1])
    with pytest.raises(ValueError, match="min < max"):
        ObjectRangeFilter([0, 0, 0, -1, 1, 1])
    with pytest.raises(ValueError, match=r"flip_ratio_bev_horizontal must lie in \[0, 1\], got 1.5"):
        RandomFlip3D(flip_ratio_bev_horizontal=1.5)
    with pytest.raises(ValueError, match=r"scale_ratio_range must be \(min, max\)"):
        GlobalRotScaleTrans(scale_ratio_range=[1.1, 0.9])


def test_point_shuffle_permutes():
    points = np.arange(300, dtype=np.float32).reshape(100, 3)
    np.random.seed(0)
    out = PointShuffle()(dict(points=points.copy()))["points"]
    assert not np.array_equal(out, points)
    np.testing.assert_array_equal(np.sort(out[:, 0]), points[:, 0])
    np.testing.assert_array_equal(out[:, 1] - out[:, 0], np.ones(100))  # rows moved whole


def test_load_annotations_and_pack():
    ann = dict(gt_bboxes_3d=np.ones((2, 7), np.float64), gt_labels_3d=np.array([1, 0]))
    results = LoadAnnotations3D()(dict(ann_info=ann, points=np.zeros((4, 7), np.float32), sample_idx="00549",
                                       calib=dict(P2=np.eye(4)), image_shape=(1216, 1936), num_pts_feats=7,
                                       lidar_path="x.bin", eval_ann_info=dict(name=np.array(["Car"]))))
    packed = Pack3DDetInputs()(results)
    assert set(packed) == {"inputs", "data_samples"} and packed["inputs"]["points"].dtype == torch.float32
    sample = packed["data_samples"]
    assert isinstance(sample, Det3DDataSample)
    assert sample.gt_instances_3d.bboxes_3d.dtype == torch.float32
    assert sample.gt_instances_3d.labels_3d.tolist() == [1, 0]
    assert sample.metainfo["sample_idx"] == "00549" and sample.metainfo["image_shape"] == (1216, 1936)
    assert "eval_ann_info" in sample.metainfo
    test_packed = Pack3DDetInputs(keys=["points"])(dict(points=np.zeros((0, 8), np.float32)))  # empty frame
    assert test_packed["inputs"]["points"].shape == (0, 8)
    assert test_packed["data_samples"].gt_instances_3d.bboxes_3d.shape == (0, 7)
    no_ann = LoadAnnotations3D()(dict(points=np.zeros((1, 7))))  # VoD test split: no labels
    assert no_ann["gt_bboxes_3d"].shape == (0, 7) and no_ann["gt_labels_3d"].dtype == np.int64
    with pytest.raises(ValueError, match="keys must include 'points'"):
        Pack3DDetInputs(keys=["gt_bboxes_3d"])


@pytest.mark.parametrize("num_points", [0, 1, 100_000])
def test_tj4d_train_pipeline_on_empty_single_and_large_frames(tmp_path, num_points):
    from mmengine.config import Config
    from mmengine.dataset import Compose

    from rgd3d_plugin.registry import TRANSFORMS
    cfg = Config.fromfile(str(CONFIGS / "tj4d.py"))
    pipeline = Compose([TRANSFORMS.build(t) for t in cfg.train_pipeline])
    rng = np.random.default_rng(4)
    points = np.concatenate([rng.uniform([1, -30, -3], [60, 30, 1], (num_points, 3)),
                             rng.normal(size=(num_points, 5))], axis=1).astype(np.float32)
    write_points(str(tmp_path / "f.bin"), points)
    np.random.seed(0)
    out = pipeline(dict(lidar_path=str(tmp_path / "f.bin"), num_pts_feats=8,
                        ann_info=dict(gt_bboxes_3d=np.array([[20, 0, -1, 4, 2, 1.5, 0]], np.float32),
                                      gt_labels_3d=np.array([0]))))
    packed = out["inputs"]["points"]
    assert packed.shape[1] == 8 and len(packed) <= num_points
    if num_points == 100_000:
        assert len(packed) > 90_000  # the range filter keeps most of them, duplicates are rare
    assert len(out["data_samples"].gt_instances_3d) == 1


def _fov_loop(points, calib, height, width):
    """The camera frustum test, one point at a time: pixel = P2 @ R0 @ Tr @ p, depth in (0.001, 100), inside."""
    keep = []
    for p in points[:, :3].astype(np.float64):
        pix = calib["P2"] @ calib["R0_rect"] @ calib["Tr_velo_to_cam"] @ np.append(p, 1.0)
        u, v, w = pix[0] / pix[2], pix[1] / pix[2], pix[2]
        keep.append(0.001 < w < 100 and 0 <= u <= width and 0 <= v <= height)
    return np.array(keep)


def test_camera_fov_filter_on_a_real_frame_keeps_the_frustum_and_non_finite_rows(vod_example):
    from rgd3d_plugin.datasets.kitti_io import read_image_shape, read_points
    from rgd3d_plugin.datasets.transforms import CameraFOVFilter

    train = vod_example / "radar" / "training"
    calib = read_calib(str(train / "calib" / "00549.txt"))
    image_shape = read_image_shape(str(train / "image_2" / "00549.jpg"))
    points = read_points(str(train / "velodyne" / "00549.bin"), 7)
    nan_row = np.full((1, 7), np.nan, np.float32)
    frame = np.concatenate([points, nan_row])
    want = points[_fov_loop(points, calib, *image_shape)]
    assert 0 < len(want) < len(points)
    for transform, results in ((CameraFOVFilter(), dict(image_shape=image_shape)),
                               (CameraFOVFilter(image_shape=image_shape), dict())):
        out = transform(dict(results, points=frame, calib=calib, lidar_path="00549.bin"))["points"]
        np.testing.assert_array_equal(out[:-1], want)
        assert np.isnan(out[-1]).all()  # left to the loader, which drops and counts it
    with pytest.raises(ValueError, match=r"00549\.bin: CameraFOVFilter needs results\['calib'\]"):
        CameraFOVFilter()(dict(points=points, image_shape=image_shape, lidar_path="00549.bin"))
    with pytest.raises(ValueError, match=r"image_shape must be \(H, W\) with H, W > 0, got \(0, 5\)"):
        CameraFOVFilter(image_shape=(0, 5))


def test_load_points_from_dict_is_load_points_from_file_on_an_array(tmp_path):
    from mmengine.registry import init_default_scope

    from rgd3d_plugin.registry import TRANSFORMS

    init_default_scope("rgd3d_plugin")
    rng = np.random.default_rng(1)
    points = (rng.normal(size=(40, 7)) * 10).astype(np.float32)
    points[3, 4] = np.inf
    write_points(str(tmp_path / "p.bin"), points)
    args = dict(load_dim=7, use_dim=[0, 1, 2, 4], norm_mean=VOD_MEAN, norm_std=VOD_STD)
    from_file = TRANSFORMS.build(dict(args, type="LoadPointsFromFile"))(dict(lidar_path=str(tmp_path / "p.bin")))
    from_dict = TRANSFORMS.build(dict(args, type="LoadPointsFromDict"))(dict(points=points, lidar_path="p"))
    assert from_dict["points"].shape == (39, 4) and from_dict["num_pts_feats"] == 4
    np.testing.assert_array_equal(from_dict["points"], from_file["points"])


def test_each_dataset_writes_its_facts_once_and_the_configs_agree(vod_example):
    """The dataset classes' point columns and camera image shape against the configs and the real images."""
    from mmengine.config import Config

    from rgd3d_plugin.datasets import TJ4DDataset, VoDDataset
    from rgd3d_plugin.datasets.kitti_io import read_image_shape
    from rgd3d_plugin.registry import DATASETS

    assert DATASETS.get("VoDDataset") is VoDDataset and DATASETS.get("TJ4DDataset") is TJ4DDataset
    for name, dataset in (("vod", VoDDataset), ("tj4d", TJ4DDataset)):
        cfg = Config.fromfile(str(CONFIGS / f"{name}.py"))
        assert cfg.load_points.load_dim == len(dataset.POINT_FEATURES)
        assert dataset.POINT_FEATURES[:3] == ("x", "y", "z")
        assert tuple(cfg.class_names) == dataset.METAINFO["classes"]
    for image in sorted((vod_example / "radar" / "training" / "image_2").glob("*.jpg")):
        assert read_image_shape(str(image)) == VoDDataset.IMAGE_SHAPE == (1216, 1936)

"""VoDDataset / TJ4DDataset built from the base configs on the real sample frames."""
import collections
import math
import os
import shutil

import numpy as np
import pytest
import torch
from mmengine.config import Config

from rgd3d_plugin.datasets.info_builder import create_infos, tj4d_layout, vod_layout
from rgd3d_plugin.registry import DATASETS
from rgd3d_plugin.structures import Det3DDataSample, points_in_boxes
from tests import REPO_ROOT
from tests.datasets.helpers import ground_truth_as_predictions

CONFIGS = REPO_ROOT / "configs" / "_base_" / "datasets"


# One fixture per dataset, so that a missing sample folder skips only the tests of its own dataset.
@pytest.fixture(scope="module")
def prepared_vod(tmp_path_factory, vod_example):
    """The info files of the real VoD frames (1 scan)."""
    out = tmp_path_factory.mktemp("prepared_vod")
    create_infos(vod_layout(str(vod_example), 1), str(out), progress=False)
    return out


@pytest.fixture(scope="module")
def prepared_tj4d(tmp_path_factory, tj4d_sample):
    """The info files of the real TJ4D frames."""
    out = tmp_path_factory.mktemp("prepared_tj4d")
    create_infos(tj4d_layout(str(tj4d_sample)), str(out), progress=False)
    return out


def _prepared(request, which):
    """The prepared folder of `which` ('vod' or 'tj4d'), asking only for that dataset's fixture."""
    return request.getfixturevalue(f"prepared_{which}")


def _training_dir(request, which):
    """The real frames' training/ folder of `which`."""
    return (request.getfixturevalue("vod_example") / "radar" if which == "vod"
            else request.getfixturevalue("tj4d_sample")) / "training"


def _build(which, prepared, loader="train_dataloader", **overrides):
    cfg = Config.fromfile(str(CONFIGS / f"{which}.py"))
    dataset = cfg[loader].dataset
    dataset.update(data_root=str(prepared),
                   ann_file="vod_radar_infos_full.pkl" if which == "vod" else "tj4d_infos_full.pkl")
    dataset.update(overrides)
    return DATASETS.build(dataset)


def _label_counts(label_file):
    """Object counts per class straight from the label text (first field of each line)."""
    return collections.Counter(line.split()[0] for line in open(label_file) if line.strip())


@pytest.mark.parametrize("which", ["vod", "tj4d"])
def test_per_frame_counts_per_class_match_the_label_files(which, request):
    dataset = _build(which, _prepared(request, which))
    label_dir = _training_dir(request, which) / "label_2"
    classes = dataset.metainfo["classes"]
    assert len(dataset) == (3 if which == "vod" else 41)
    for i in range(len(dataset)):
        info = dataset.get_data_info(i)
        raw = _label_counts(label_dir / f"{info['sample_idx']}.txt")
        labels = info["ann_info"]["gt_labels_3d"]
        for k, name in enumerate(classes):
            assert (labels == k).sum() == raw[name], (info["sample_idx"], name)
        others = sum(n for name, n in raw.items() if name not in classes and name != "DontCare")
        assert (labels == -1).sum() == others  # unknown class names kept as -1, no error


def test_vod_counts_by_hand(prepared_vod):
    # counted by reading the three label files: (Car, Pedestrian, Cyclist)
    expected = {"00549": (0, 3, 3), "01047": (1, 6, 4), "01201": (0, 7, 1)}
    dataset = _build("vod", prepared_vod)
    for i in range(3):
        info = dataset.get_data_info(i)
        assert tuple((info["ann_info"]["gt_labels_3d"] == k).sum() for k in range(3)) == expected[info["sample_idx"]]


def test_one_vod_box_by_hand(prepared_vod):
    # VoD 00549, 5th line: Pedestrian, h w l = 1.6078 0.5632 0.7861, camera (-4.7462, 3.2379, 20.8294), ry -3.1461.
    # Radar = Tr^-1 (p - t) with Tr from calib/00549.txt, worked out as R^T (p - t): (19.5802, 4.5252, -0.2038);
    # yaw = -ry - pi/2 = 1.5753.
    info = _build("vod", prepared_vod).get_data_info(0)
    assert info["sample_idx"] == "00549" and info["ann_info"]["gt_names"][4] == "Pedestrian"
    np.testing.assert_allclose(info["ann_info"]["gt_bboxes_3d"][4],
                               [19.5802, 4.5252, -0.2038, 0.7861, 0.5632, 1.6078, 1.5753], atol=2e-4)


def test_one_tj4d_box_by_hand(prepared_tj4d):
    # TJ4D 070070, 1st line: Car, h w l = 1.4873 1.8656 4.7477, camera (-4.3089, 0.3502, 44.2375),
    # ry -1.4645: radar (41.2871, 4.8637, -1.4602), yaw = 1.4645 - pi/2 = -0.1063.
    info = _build("tj4d", prepared_tj4d).get_data_info(0)
    assert info["sample_idx"] == "070070"
    np.testing.assert_allclose(info["ann_info"]["gt_bboxes_3d"][0],
                               [41.2871, 4.8637, -1.4602, 4.7477, 1.8656, 1.4873, -0.1063], atol=2e-4)


@pytest.mark.parametrize("which, nf, share", [("vod", 7, 0.22), ("tj4d", 8, 0.02)])
def test_boxes_hold_the_measured_share_of_points(which, nf, share, request):
    # ../shared/data/README.md measured 0.22 (VoD) and 0.02 (TJ4D) of the in-range, uncropped points
    # inside a labelled box: our conversion and points_in_boxes reproduce them.
    dataset = _build(which, _prepared(request, which))
    velodyne = _training_dir(request, which) / "velodyne"
    pcr = next(t.pcr for t in dataset.pipeline.transforms if type(t).__name__ == "PointsRangeFilter")
    inside = total = 0
    for i in range(len(dataset)):
        info = dataset.get_data_info(i)
        points = np.fromfile(velodyne / f"{info['sample_idx']}.bin", np.float32).reshape(-1, nf)
        points = points[np.all((points[:, :3] > pcr[:3]) & (points[:, :3] < pcr[3:]), axis=1)]
        inside += points_in_boxes(points.astype(np.float64), info["ann_info"]["gt_bboxes_3d"].astype(np.float64)
                                  ).any(axis=1).sum()
        total += len(points)
    assert inside / total == pytest.approx(share, abs=0.005)


@pytest.mark.parametrize("which", ["vod", "tj4d"])
def test_train_samples_follow_the_contract(which, request):
    torch.manual_seed(0)
    np.random.seed(0)
    dataset = _build(which, _prepared(request, which))
    num_feats = 7 if which == "vod" else 8
    pcr = [0, -25.6, -3, 51.2, 25.6, 2] if which == "vod" else [0, -39.68, -4, 69.12, 39.68, 2]
    for i in range(len(dataset)):
        sample = dataset[i]
        points, data_sample = sample["inputs"]["points"], sample["data_samples"]
        assert isinstance(data_sample, Det3DDataSample)
        assert points.dtype == torch.float32 and points.shape[1] == num_feats and len(points) > 0
        assert bool(((points[:, :3] > torch.tensor(pcr[:3])) & (points[:, :3] < torch.tensor(pcr[3:]))).all())
        gt = data_sample.gt_instances_3d
        assert gt.bboxes_3d.dtype == torch.float32 and gt.bboxes_3d.shape[1] == 7
        assert gt.labels_3d.dtype == torch.int64 and len(gt.labels_3d) > 0
        assert bool(((gt.labels_3d >= 0) & (gt.labels_3d < len(dataset.metainfo["classes"]))).all())
        assert bool(((gt.bboxes_3d[:, 6] >= -math.pi) & (gt.bboxes_3d[:, 6] < math.pi)).all())
        meta = data_sample.metainfo
        assert isinstance(meta["sample_idx"], str) and meta["num_pts_feats"] == num_feats
        assert set(meta["calib"]) == {"P2", "R0_rect", "Tr_velo_to_cam"}
        assert all(m.shape == (4, 4) and m.dtype == np.float64 for m in meta["calib"].values())
        assert os.path.isfile(meta["lidar_path"]) and "eval_ann_info" not in meta


@pytest.mark.parametrize("which", ["vod", "tj4d"])
def test_val_samples_carry_eval_ann_info(which, request):
    dataset = _build(which, _prepared(request, which), loader="val_dataloader")
    label_dir = _training_dir(request, which) / "label_2"
    first, again = dataset[0], dataset[0]
    torch.testing.assert_close(first["inputs"]["points"], again["inputs"]["points"])  # no randomness
    meta = first["data_samples"].metainfo
    assert len(first["data_samples"].gt_instances_3d) == 0
    raw = _label_counts(label_dir / f"{meta['sample_idx']}.txt")
    assert collections.Counter(meta["eval_ann_info"]["name"].tolist()) == raw  # every line, all classes
    assert meta["image_shape"] == ((1216, 1936) if which == "vod" else (960, 1280))


def test_tj4d_duplicates_merged_in_both_pipelines(prepared_tj4d):
    for loader in ("train_dataloader", "val_dataloader"):
        points = _build("tj4d", prepared_tj4d, loader=loader)[0]["inputs"]["points"].numpy()
        keys = np.round(points[:, :3].astype(np.float64) / 1e-4)
        assert len(np.unique(keys, axis=0)) == len(keys)


def test_empty_ground_truth_resampled_in_training(prepared_vod):
    # Only 01047 has a Car: with classes=['Car'] every training draw ends on 01047.
    dataset = _build("vod", prepared_vod, metainfo=dict(classes=["Car"]),
                     pipeline=[dict(type="LoadPointsFromFile", load_dim=7, use_dim=7),
                               dict(type="LoadAnnotations3D"), dict(type="ObjectNameFilter", classes=["Car"]),
                               dict(type="Pack3DDetInputs")])
    for i in range(3):
        assert dataset[i]["data_samples"].metainfo["sample_idx"] == "01047"
    dataset.test_mode = True  # evaluation keeps every frame, with or without ground truth
    assert dataset[0]["data_samples"].metainfo["sample_idx"] == "00549"


def test_info_file_errors(prepared_vod, tmp_path):
    moved = tmp_path / "elsewhere"
    moved.mkdir()
    shutil.copy(prepared_vod / "vod_radar_infos_full.pkl", moved)
    with pytest.raises(FileNotFoundError, match=r"vod_radar_infos_full\.pkl: 3 of 3 point files are missing under "
                                                r"data_root '.*elsewhere' \(first: .*00549\.bin\); the info file "
                                                r"was made from '.*vod_example'"):
        _build("vod", prepared_vod, data_root=str(moved))
    with pytest.raises(ValueError, match=r"made for dataset 'vod', but TJ4DDataset reads 'tj4d'"):
        _build("tj4d", prepared_vod, ann_file="vod_radar_infos_full.pkl")
    with pytest.raises(FileNotFoundError, match=r"info file not found: .*nope\.pkl \(create it with"):
        _build("vod", prepared_vod, ann_file="nope.pkl")


@pytest.mark.parametrize("which", ["vod", "tj4d"])
def test_config_loaders_build_and_collate(which, request):
    from mmengine.registry import DefaultScope
    from mmengine.runner import Runner
    cfg = Config.fromfile(str(CONFIGS / f"{which}.py"))
    assert cfg.train_dataloader.batch_size == 8 and cfg.val_evaluator.type == ("VoDMetric" if which == "vod"
                                                                               else "TJ4DMetric")
    ann_file = "vod_radar_infos_full.pkl" if which == "vod" else "tj4d_infos_full.pkl"
    from rgd3d_plugin.registry import METRICS
    assert type(METRICS.build(cfg.val_evaluator)).__name__ == cfg.val_evaluator.type
    with DefaultScope.overwrite_default_scope("rgd3d_plugin"):
        for key in ("train_dataloader", "val_dataloader"):
            cfg[key].dataset.update(data_root=str(_prepared(request, which)), ann_file=ann_file)
            batch = next(iter(Runner.build_dataloader(cfg[key], seed=0)))
            expected = min(cfg[key].batch_size, 3 if which == "vod" else 41)
            assert len(batch["inputs"]["points"]) == len(batch["data_samples"]) == expected


def test_metric_on_converted_ground_truth_equals_raw_ground_truth(prepared_vod):
    # Radar-frame GT -> radar_boxes_to_kitti_annos -> VoDMetric must score exactly as the raw label
    # lines used as detections: the dataset -> metric contract and the inverse conversion hold.
    from rgd3d_plugin.evaluation.kitti_eval import kitti_eval
    from rgd3d_plugin.registry import METRICS
    dataset = _build("vod", prepared_vod, loader="val_dataloader")
    metric = METRICS.build(dict(type="VoDMetric"))
    metric.dataset_meta = dataset.metainfo
    metric.process({}, ground_truth_as_predictions(dataset))
    scores = metric.evaluate(len(dataset))
    gts = [dataset.get_data_info(i)["eval_ann_info"] for i in range(len(dataset))]
    dts = []
    for gt in gts:
        known = np.isin(gt["name"], dataset.metainfo["classes"])
        dts.append(dict({k: v[known] for k, v in gt.items()}, score=np.ones(int(known.sum()))))
    reference = kitti_eval(gts, dts, protocol="vod")
    for area, values in reference.items():
        for key, value in values.items():
            assert scores[f"vod/{area}/{key}"] == pytest.approx(value), (area, key)


def test_tj4d_metric_on_converted_ground_truth_is_perfect(prepared_tj4d):
    from rgd3d_plugin.registry import METRICS
    dataset = _build("tj4d", prepared_tj4d, loader="val_dataloader")
    metric = METRICS.build(dict(type="TJ4DMetric"))
    metric.dataset_meta = dataset.metainfo
    metric.process({}, ground_truth_as_predictions(dataset))
    scores = metric.evaluate(len(dataset))
    car = {k: v for k, v in scores.items() if "/Car_" in k}
    assert len(car) >= 12
    for key, value in car.items():  # the authors' AP: 41 recall samples summed / 40, so perfect = 102.5
        assert value == pytest.approx(102.5), key

"""Synthetic datasets go through the same preparation (tools/create_data.py) and loading as the real ones."""
import collections

import numpy as np
import pytest
from mmengine.config import Config

from rgd3d_plugin.datasets.info_builder import create_infos, tj4d_layout, vod_layout
from rgd3d_plugin.datasets.synthetic import frame_rng, generate_dataset, generate_frame, get_profile
from rgd3d_plugin.datasets.synthetic.calibration import load_calibration
from rgd3d_plugin.registry import DATASETS
from rgd3d_plugin.testing.scripts import load_script
from tests import REPO_ROOT
from tests.datasets.helpers import ground_truth_as_predictions

CONFIGS = REPO_ROOT / "configs" / "_base_" / "datasets"
FRAMES, SEED = 5, 4


def _tool(name):
    return load_script(REPO_ROOT / "tools" / f"{name}.py")


@pytest.fixture(scope="module")
def prepared(tmp_path_factory):
    root = tmp_path_factory.mktemp("synth")
    generate_dataset("vod", root / "vod", FRAMES, seed=SEED, radar_scans=5, val_fraction=0.4)
    generate_dataset("tj4d", root / "tj4d", FRAMES, seed=SEED, val_fraction=0.4)
    create_data = _tool("create_data")
    assert create_data.main(["vod", "--root-path", str(root / "vod"), "--out-dir", str(root / "vod_prep"),
                             "--no-progress"]) == 0
    create_infos(vod_layout(str(root / "vod"), 1), str(root / "vod1_prep"), progress=False)
    assert create_data.main(["tj4d", "--root-path", str(root / "tj4d"), "--out-dir", str(root / "tj4d_prep"),
                             "--no-progress"]) == 0
    return root


def _build(which, data_root, ann_file, loader):
    cfg = Config.fromfile(str(CONFIGS / f"{which}.py"))
    dataset = cfg[loader].dataset
    dataset.update(data_root=str(data_root), ann_file=ann_file)
    return DATASETS.build(dataset)


CASES = [("vod", "vod_prep", "vod_radar_5_scans_infos_{}.pkl", ("train", "val"), "radar_5_scans", 5, 5),
         ("vod", "vod1_prep", "vod_radar_infos_{}.pkl", ("train", "val"), "radar", 5, 1),
         ("tj4d", "tj4d_prep", "tj4d_infos_{}.pkl", ("train", "test"), "", 6, 1)]


@pytest.mark.parametrize("which, prep, ann, splits, folder, digits, scans", CASES)
def test_prepared_frames_load_with_the_scene_boxes(prepared, which, prep, ann, splits, folder, digits, scans):
    profile = get_profile(which)
    _, calib = load_calibration(profile)
    seen = []
    for split, loader, size in ((splits[0], "train_dataloader", 3), (splits[1], "val_dataloader", 2)):
        dataset = _build(which, prepared / prep, ann.format(split), loader)
        assert len(dataset) == size
        classes = dataset.metainfo["classes"]
        for i in range(size):
            info = dataset.get_data_info(i)
            index = int(info["sample_idx"])
            seen.append(index)
            scene = generate_frame(profile, calib, frame_rng(SEED, index), scans).scene
            label_file = prepared / which / folder / "training" / "label_2" / f"{index:0{digits}d}.txt"
            raw = collections.Counter(line.split()[0] for line in label_file.read_text().splitlines())
            labels = info["ann_info"]["gt_labels_3d"]
            for k, name in enumerate(classes):
                assert (labels == k).sum() == raw[name]
            expected = np.concatenate([scene.boxes, scene.extra_boxes])
            np.testing.assert_allclose(info["ann_info"]["gt_bboxes_3d"], expected, rtol=1e-6, atol=1e-5)
            assert info["image_shape"] == profile.image_shape
            # the packed sample: points from the FOV-cropped file, normalised, within the point cloud range
            sample = dataset[i]
            points = sample["inputs"]["points"]
            assert points.shape[1] == profile.num_features and len(points) > 20
    assert sorted(seen) == list(range(FRAMES))


def test_fov_crop_keeps_the_labelled_objects_points(prepared):
    # every labelled object lies inside the image: the FOV crop keeps most of its points
    profile = get_profile("vod")
    _, calib = load_calibration(profile)
    kept = total = 0
    for index in range(FRAMES):
        frame = generate_frame(profile, calib, frame_rng(SEED, index), 5)
        reduced = np.fromfile(prepared / "vod_prep" / "radar_5_scans" / "training" / "velodyne_reduced"
                              / f"{index:05d}.bin", dtype=np.float32).reshape(-1, 7)
        on_objects = frame.points[frame.point_object >= 0]
        rows = {r.tobytes() for r in reduced}
        kept += sum(r.tobytes() in rows for r in on_objects)
        total += len(on_objects)
    assert total > 0 and kept / total > 0.85


@pytest.fixture(scope="module")
def prepared_val(tmp_path_factory):
    # >= 41 cars in the held-out split: with fewer, the KITTI AP of perfect detections is below 100
    # (one score threshold per matched detection, 41 recall samples)
    root = tmp_path_factory.mktemp("synth_val")
    generate_dataset("vod", root / "vod", 20, seed=SEED, radar_scans=5, val_fraction=0.8)
    generate_dataset("tj4d", root / "tj4d", 20, seed=SEED, val_fraction=0.8)
    create_infos(vod_layout(str(root / "vod"), 5), str(root / "vod_prep"), progress=False)
    create_infos(tj4d_layout(str(root / "tj4d")), str(root / "tj4d_prep"), progress=False)
    return root


@pytest.mark.parametrize("which, ann, metric, perfect", [
    ("vod", "vod_radar_5_scans_infos_val.pkl", "VoDMetric", 100.0),
    ("tj4d", "tj4d_infos_test.pkl", "TJ4DMetric", 102.5)])  # the authors' TJ4D AP: 41 samples / 40
def test_ground_truth_scores_perfectly_on_the_synthetic_val(prepared_val, which, ann, metric, perfect):
    # the labels survive preparation, loading, the inverse conversion and the dataset's protocol
    from rgd3d_plugin.registry import METRICS
    dataset = _build(which, prepared_val / f"{which}_prep", ann, "val_dataloader")
    evaluator = METRICS.build(dict(type=metric))
    evaluator.dataset_meta = dataset.metainfo
    evaluator.process({}, ground_truth_as_predictions(dataset))
    scores = evaluator.evaluate(len(dataset))
    # the VoD corridor (roi) holds too few cars for the 41-threshold rule: entire area only
    car = {k: v for k, v in scores.items() if ("/Car_3d" in k or "/Car_3D" in k) and "/roi/" not in k}
    assert len(car) >= 1
    for key, value in car.items():
        assert value == pytest.approx(perfect), key

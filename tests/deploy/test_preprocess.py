"""The package's in-graph test pipeline equals the datasets' numpy transforms, value for value, on real frames
(VoD, and TJ4DRadSet with its duplicate merging) with NaN rows, duplicates and points out of range added; the
shared point operations (structures/points.py) on hand-made cases, on numpy and on torch."""
import numpy as np
import pytest
import torch
from mmengine.config import Config

from rgd3d_plugin.apis.pipeline import FramePipeline, config_test_pipeline
from rgd3d_plugin.deploy.preprocess import PointPreprocess
from rgd3d_plugin.registry import TRANSFORMS
from rgd3d_plugin.structures.points import in_range_mask, merge_duplicate_points
from tests import REPO_ROOT

CONFIGS = ["configs/demo/rgd3d_demo.py", "configs/demo/pillar_demo.py", "configs/rgd3d/rgd3d_vod.py",
           "configs/rgd3d/rgd3d_tj4d.py", "configs/centerpoint_pillar/centerpoint_pillar_vod.py",
           "configs/centerpoint_pillar/centerpoint_pillar_tj4d.py"]


def _config(name):
    from mmengine.registry import init_default_scope

    init_default_scope("rgd3d_plugin")
    return Config.fromfile(str(REPO_ROOT / name))


def _built(pipeline):
    from mmengine.registry import init_default_scope

    init_default_scope("rgd3d_plugin")
    return [TRANSFORMS.build(t) for t in pipeline]


def _dirty(points, seed):
    """Adds rows with NaN / Inf, exact and near duplicates (within 1e-5 m) and points far out of range."""
    rng = np.random.default_rng(seed)
    extra = [np.full((2, points.shape[1]), np.nan, np.float32)]
    inf = points[:1].copy()
    inf[0, 3] = np.inf
    extra.append(inf)
    picks = rng.choice(len(points), 8, replace=False)
    near = points[picks].copy()
    near[:, :3] += rng.uniform(-1e-5, 1e-5, (8, 3)).astype(np.float32)
    near[:, 3:] += rng.normal(size=(8, points.shape[1] - 3)).astype(np.float32)
    extra += [points[picks[:3]], near]
    far = points[:4].copy()
    far[:, 0] = [-1.0, 200.0, 30.0, 30.0]
    far[2:, 2] = [-50.0, 50.0]
    extra.append(far)
    rows = np.concatenate([points] + extra)
    return rows[rng.permutation(len(rows))]


def _frames(shared_data, dataset):
    if dataset == "vod":
        files = sorted((shared_data / "vod_example" / "radar" / "training" / "velodyne").glob("*.bin"))
        dim = 7
    else:
        files = sorted((shared_data / "tj4d_sample" / "training" / "velodyne").glob("*.bin"))[:5]
        dim = 8
    if not files:
        pytest.skip(f"no {dataset} sample frames under {shared_data}")
    return [np.fromfile(f, dtype=np.float32).reshape(-1, dim) for f in files]


@pytest.mark.parametrize("name", CONFIGS)
def test_in_graph_pipeline_equals_the_dataset_transforms(name, shared_data):
    cfg = _config(name)
    pipeline = FramePipeline(cfg, note_no_calib=False)
    preprocess = PointPreprocess.from_transforms(pipeline.transforms)
    merges = any(t["type"] == "RemoveDuplicatePoints" for t in config_test_pipeline(cfg))
    assert merges == ("tj4d" in name)
    for i, points in enumerate(_frames(shared_data, "tj4d" if "tj4d" in name else "vod")):
        for frame in (points, _dirty(points, i)):
            want = pipeline(frame)["inputs"]["points"]
            got = preprocess(torch.from_numpy(frame))
            assert got.dtype == torch.float32 and 0 < len(got) < len(frame)
            assert torch.equal(got, want), (name, i)


@pytest.mark.parametrize("kind", [torch.tensor, np.array])
def test_duplicates_are_averaged_in_lexicographic_order(kind):
    """A hand-made case: three points on the same 1e-4 m cell, one alone, one with a negative key that sorts
    first; columns averaged, rows sorted; the same on torch and numpy."""
    rows = [[2.0, 0.0, 0.0, 10.0],
            [1.0, 5.0, 0.0, 1.0],
            [1.00002, 5.0, 0.0, 2.0],
            [-3.0, 7.0, 0.0, 4.0],
            [0.99998, 5.00001, 0.0, 6.0]]
    points = kind(rows, dtype=torch.float32) if kind is torch.tensor else kind(rows, dtype=np.float32)
    got = merge_duplicate_points(points, 1e-4)
    assert type(got) is type(points) and got.dtype == points.dtype
    want = np.array([[-3.0, 7.0, 0.0, 4.0],
                     [(1.0 + 1.00002 + 0.99998) / 3, (5.0 + 5.0 + 5.00001) / 3, 0.0, 3.0],
                     [2.0, 0.0, 0.0, 10.0]])
    np.testing.assert_allclose(np.asarray(got, dtype=np.float64), want, rtol=0, atol=1e-6)
    assert tuple(merge_duplicate_points(points[:0], 1e-4).shape) == (0, 4)


@pytest.mark.parametrize("kind", [torch.tensor, np.array])
def test_range_bounds_are_strict_and_compared_as_written(kind):
    """x = float32(0.1) lies above 0.1 (float32 rounds it up): kept by a lower bound of 0.1 (a float32 comparison
    would drop it), dropped by an upper one; points on a bound are dropped."""
    rows = [[0.1, 0.0, 0.0], [0.0, 0.0, 0.0], [0.5, 1.0, 0.0], [0.5, 0.0, 0.0]]
    points = kind(rows, dtype=torch.float32) if kind is torch.tensor else kind(rows, dtype=np.float32)
    above = in_range_mask(points, [0.1, -1, -1, 1, 1, 1])
    below = in_range_mask(points, [-1, -1, -1, 0.1, 1, 1])
    assert [bool(v) for v in above] == [True, False, False, True]
    assert [bool(v) for v in below] == [False, True, False, False]


def test_steps_are_described_in_order():
    cfg = _config("configs/rgd3d/rgd3d_tj4d.py")
    assert PointPreprocess.from_transforms(_built(config_test_pipeline(cfg))).describe() == \
        "drop non-finite rows, normalise, keep use_dim, merge duplicates, range filter"
    custom = [dict(type="LoadPointsFromFile", load_dim=5, use_dim=[0, 1, 2, 4]),
              dict(type="PointsRangeFilter", point_cloud_range=[0, -1, -1, 1, 1, 1]), dict(type="Pack3DDetInputs")]
    preprocess = PointPreprocess.from_transforms(_built(custom))
    assert preprocess.describe() == "drop non-finite rows, keep use_dim, range filter"
    points = torch.tensor([[0.5, 0.0, 0.0, 7.0, 8.0], [1.5, 0.0, 0.0, 7.0, 8.0]])
    assert preprocess(points).tolist() == [[0.5, 0.0, 0.0, 8.0]]


@pytest.mark.parametrize("pipeline, message", [
    ([dict(type="LoadPointsFromFile", load_dim=7, use_dim=7), dict(type="PointShuffle")],
     r"the test pipeline's 'PointShuffle' has no in-graph version; an exported package supports "
     r"LoadPointsFromFile, RemoveDuplicatePoints, PointsRangeFilter, Pack3DDetInputs"),
    ([dict(type="PointsRangeFilter", point_cloud_range=[0, 0, 0, 1, 1, 1])],
     r"the test pipeline must start with LoadPointsFromFile, got 'PointsRangeFilter'"),
    ([], r"the test pipeline must start with LoadPointsFromFile, got None"),
    ([dict(type="LoadPointsFromFile", load_dim=4, use_dim=[0, 1, 5])],
     r"use_dim \[0, 1, 5\] must select columns of the 4 loaded ones"),
    ([dict(type="LoadPointsFromFile", load_dim=4, use_dim=4, norm_mean=[0, 0, 0], norm_std=[1, 1, 1])],
     r"norm_mean and norm_std need 4 values \(load_dim\)"),
])
def test_pipelines_without_an_in_graph_version_are_refused(pipeline, message):
    with pytest.raises(ValueError, match=message):
        PointPreprocess.from_transforms(_built(pipeline))

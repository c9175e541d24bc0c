"""PGE + GaussianSplatScatter inside mmdet3d's own detectors, on real radar frames: loss, backward, an
optimizer step and predict, in MVXTwoStageDetector (CenterPoint) and VoxelNet (PointPillars)."""
import math

import pytest
import torch

from tests.interop.interop_configs import (
    CENTERPOINT,
    POINTPILLARS,
    VOD_CLASSES,
    VOD_TO_NUSCENES,
    build_in_mmdet3d_scope,
    centerpoint_on_vod,
    load_config,
    pointpillars_on_tj4d,
    with_gaussian_pair,
)
from tests.interop.interop_frames import (
    TJ4D_POINT_DIMS,
    TJ4D_RANGE,
    VOD_POINT_DIMS,
    VOD_RANGE,
    mmdet3d_batch,
    tj4d_frame_paths,
    vod_frame_paths,
)


@pytest.fixture(scope="module")
def centerpoint_pge(mmdet3d, tmp_path_factory):
    cfg = load_config(CENTERPOINT, tmp_path_factory.mktemp("centerpoint"))
    return with_gaussian_pair(centerpoint_on_vod(cfg), "pts_voxel_encoder", "pts_middle_encoder")


@pytest.fixture(scope="module")
def pointpillars_pge(mmdet3d, tmp_path_factory):
    cfg = load_config(POINTPILLARS, tmp_path_factory.mktemp("pointpillars"))
    return with_gaussian_pair(pointpillars_on_tj4d(cfg), "voxel_encoder", "middle_encoder")


def vod_batch(vod_example):
    return mmdet3d_batch(vod_frame_paths(vod_example), VOD_POINT_DIMS, VOD_RANGE, VOD_CLASSES, VOD_TO_NUSCENES,
                         box_dim=9)


def tj4d_batch(tj4d_sample, count=2):
    return mmdet3d_batch(tj4d_frame_paths(tj4d_sample)[:count], TJ4D_POINT_DIMS, TJ4D_RANGE, ["Car"], [0])


def train_step_changes_encoder(model, batch, loss_keys):
    """One mmengine train_step (data preprocessor, loss, parse, backward, SGD step). Returns the log vars."""
    from mmengine.optim import OptimWrapper

    model.train()
    encoder = model.pts_voxel_encoder if hasattr(model, "pts_voxel_encoder") else model.voxel_encoder
    before = {k: v.detach().clone() for k, v in encoder.state_dict().items()}
    wrapper = OptimWrapper(torch.optim.SGD(model.parameters(), lr=0.01))
    log_vars = {k: float(torch.as_tensor(v).detach()) for k, v in model.train_step(batch, wrapper).items()}
    for key in loss_keys:
        assert key in log_vars and math.isfinite(log_vars[key]), (key, log_vars)
    assert log_vars["loss"] > 0
    after = encoder.state_dict()
    changed = [k for k in before if before[k].is_floating_point() and not torch.equal(before[k], after[k])]
    # The gradient reaches every part of PGE through the splat (LFA, GFA, the attribute Linear).
    assert any("lfa" in k for k in changed) and any("gfa" in k for k in changed) \
        and any("attributes" in k for k in changed), changed
    return log_vars


def test_centerpoint_with_gaussian_pair_trains_and_predicts(centerpoint_pge, vod_example):
    from mmdet3d.models.detectors import MVXTwoStageDetector
    from mmdet3d.structures import LiDARInstance3DBoxes

    torch.manual_seed(0)
    model = build_in_mmdet3d_scope(centerpoint_pge)
    assert isinstance(model, MVXTwoStageDetector)
    assert type(model.pts_voxel_encoder).__module__.startswith("rgd3d_plugin.")
    assert type(model.pts_middle_encoder).__module__.startswith("rgd3d_plugin.")
    keys = [f"task{t}.loss_{name}" for t in range(6) for name in ("heatmap", "bbox")]
    train_step_changes_encoder(model, vod_batch(vod_example), keys)

    model.eval()
    with torch.no_grad():
        results = model.test_step(vod_batch(vod_example))
    assert len(results) == 3
    for sample in results:
        pred = sample.pred_instances_3d
        assert isinstance(pred.bboxes_3d, LiDARInstance3DBoxes) and pred.bboxes_3d.tensor.shape[1] == 9
        assert pred.scores_3d.shape == pred.labels_3d.shape == (len(pred.bboxes_3d),)
        assert torch.isfinite(pred.bboxes_3d.tensor).all() and (pred.scores_3d > 0.1).all()


def test_pointpillars_with_gaussian_pair_trains_and_predicts(pointpillars_pge, tj4d_sample):
    from mmdet3d.models.detectors import VoxelNet
    from mmdet3d.structures import LiDARInstance3DBoxes

    torch.manual_seed(0)
    model = build_in_mmdet3d_scope(pointpillars_pge)
    assert isinstance(model, VoxelNet)
    assert type(model.voxel_encoder).__module__.startswith("rgd3d_plugin.")
    batch = tj4d_batch(tj4d_sample)
    assert all(len(s.gt_instances_3d.labels_3d) > 0 for s in batch["data_samples"])  # real cars to learn
    train_step_changes_encoder(model, batch, ["loss_cls", "loss_bbox", "loss_dir"])

    model.eval()
    with torch.no_grad():
        results = model.test_step(tj4d_batch(tj4d_sample))
    assert len(results) == 2
    for sample in results:
        pred = sample.pred_instances_3d
        assert isinstance(pred.bboxes_3d, LiDARInstance3DBoxes) and pred.bboxes_3d.tensor.shape[1] == 7
        assert pred.scores_3d.shape == pred.labels_3d.shape == (len(pred.bboxes_3d),)
        assert torch.isfinite(pred.bboxes_3d.tensor).all()

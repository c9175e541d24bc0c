"""Learning: RadarGaussianDet3D and the CenterPoint-Pillar baseline overfit one real TJ4DRadSet frame on CPU
(total loss down >= 10x, every ground-truth car found at BEV IoU >= 0.5). Small grid and channel overrides
keep each run to seconds; everything else is the paper's configuration."""

import numpy as np
import pytest
import torch

from rgd3d_plugin.structures.rotated_overlap import bev_iou
from tests import REPO_ROOT
from tests.models.det_helpers import load_real_frame, small_config_model

CONFIGS = REPO_ROOT / "configs"
CLASSES = ["Car"]  # the frame holds only cars: one task keeps the head small
PC_RANGE = [0, -10.24, -4, 56.32, 10.24, 2]  # covers the frame's three cars
VOXEL = [0.64, 0.64, 6]
GRID = [88, 32, 1]  # multiples of 8 (three stride-2 stages)
ITERATIONS = 40
LR = 1e-2


def small_model(cfg_name):
    """The paper's TJ4D model (or baseline) with the Car task only, on a 0.64 m, 88 x 32 grid with 16-channel
    layers; BGL with the paper's a = 3 for Car, in metric units."""
    return small_config_model(CONFIGS / "_base_" / "models" / cfg_name, PC_RANGE, VOXEL, GRID,
                              tasks=[dict(num_class=1, class_names=["Car"])], min_radius=[4], bgl_a=3.0)


def refresh_batch_norm(model, data):
    """Running BN statistics := the statistics of this one frame (a single-frame overfit never converges
    the momentum-0.01 running averages)."""
    for m in model.modules():
        if isinstance(m, torch.nn.modules.batchnorm._BatchNorm):
            m.reset_running_stats()
            m.momentum = None
    with torch.no_grad():
        model(**data, mode="loss")


@pytest.mark.slow
@pytest.mark.parametrize("cfg_name", ["rgd3d_tj4d.py", "centerpoint_pillar_tj4d.py"])
def test_overfit_one_frame(tj4d_sample, cfg_name):
    points, sample = load_real_frame(tj4d_sample / "training", "070105", 8, CLASSES, PC_RANGE)
    gt = sample.gt_instances_3d.bboxes_3d
    assert len(gt) == 3
    model = small_model(cfg_name)
    optim = torch.optim.AdamW(model.parameters(), lr=LR, weight_decay=0.01)
    batch = dict(inputs=dict(points=[points]), data_samples=[sample])
    model.train()
    data = model.data_preprocessor(batch, True)
    totals = []
    for _ in range(ITERATIONS):
        losses = model(**data, mode="loss")
        total = sum(losses.values())
        optim.zero_grad()
        total.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 35)
        optim.step()
        totals.append(total.item())
    assert totals[-1] < totals[0] / 10, (totals[0], totals[-1])
    refresh_batch_norm(model, data)
    model.eval()
    with torch.no_grad():
        pred = model(**model.data_preprocessor(batch, False), mode="predict")[0].pred_instances_3d
    cars = pred.bboxes_3d[pred.labels_3d == 0].double().numpy()
    assert len(cars) > 0

    def bev(b):  # radar (x, y, dx, dy, yaw) -> the overlap module's (x, z, l, w, ry) plane convention
        return np.column_stack([b[:, 0], b[:, 1], b[:, 3], b[:, 4], -b[:, 6]])
    ious = bev_iou(bev(gt.double().numpy()), bev(cars))
    assert (ious.max(axis=1) >= 0.5).all(), ious.max(axis=1)

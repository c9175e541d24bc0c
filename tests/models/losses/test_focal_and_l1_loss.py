"""Gaussian focal loss and L1 against straightforward loop references."""
import math

import numpy as np
import pytest
import torch

from rgd3d_plugin.models.losses import GaussianFocalLoss, L1Loss


def focal_reference(pred, target, alpha=2.0, gamma=4.0):
    total = 0.0
    for p, t in zip(pred.ravel().tolist(), target.ravel().tolist()):
        if t == 1.0:
            total += -math.log(p + 1e-12) * (1 - p) ** alpha
        total += -math.log(1 - p + 1e-12) * p ** alpha * (1 - t) ** gamma
    return total


def test_focal_loss_matches_loop():
    g = torch.Generator().manual_seed(0)
    pred = torch.rand(2, 3, 8, 8, generator=g, dtype=torch.float64).clamp(1e-4, 1 - 1e-4)
    target = torch.rand(2, 3, 8, 8, generator=g, dtype=torch.float64) ** 4
    target[0, 1, 2, 3] = target[1, 2, 5, 5] = target[1, 0, 0, 0] = 1.0
    ref = focal_reference(pred.numpy(), target.numpy())
    loss = GaussianFocalLoss(reduction="mean", loss_weight=1.0)
    assert loss(pred, target, avg_factor=3.0).item() == pytest.approx(ref / 3.0, rel=1e-6)
    assert GaussianFocalLoss(reduction="sum", loss_weight=0.5)(pred, target).item() == pytest.approx(0.5 * ref)
    assert loss(pred, target).item() == pytest.approx(ref / pred.numel(), rel=1e-9)


def test_focal_loss_perfect_prediction_is_near_zero():
    target = torch.zeros(1, 1, 5, 5, dtype=torch.float64)
    target[0, 0, 2, 2] = 1.0
    pred = target.clamp(1e-6, 1 - 1e-6)
    assert GaussianFocalLoss()(pred, target, avg_factor=1.0).item() < 1e-9


def test_l1_matches_loop_and_masks_nan_targets():
    rng = np.random.default_rng(0)
    pred = rng.normal(size=(2, 5, 8))
    target = rng.normal(size=(2, 5, 8))
    weight = (rng.uniform(size=(2, 5, 1)) > 0.4) * np.linspace(0.5, 1.5, 8)
    target[weight == 0] = np.nan  # NaN targets where the weight masks them out
    ref = sum(abs(p - t) * w for p, t, w in zip(pred.ravel(), target.ravel(), weight.ravel()) if w > 0)
    loss = L1Loss(reduction="mean", loss_weight=0.25)
    got = loss(torch.from_numpy(pred), torch.from_numpy(target), torch.from_numpy(weight), avg_factor=4.0)
    assert np.isnan(target).any() and ref > 0
    assert got.item() == pytest.approx(0.25 * ref / 4.0, rel=1e-6)


def test_loss_shape_errors():
    with pytest.raises(ValueError, match="pred and target must have the same shape"):
        GaussianFocalLoss()(torch.zeros(2, 3), torch.zeros(3, 2))
    with pytest.raises(ValueError, match="pred and target must have the same shape"):
        L1Loss()(torch.zeros(2, 3), torch.zeros(2))
    with pytest.raises(ValueError, match="reduction must be one of"):
        L1Loss(reduction="max")

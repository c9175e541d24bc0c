"""Box Gaussian Loss against an independent float64 closed form with explicit 3x3 matrices."""
import math

import numpy as np
import pytest
import torch

from rgd3d_plugin.models.losses import BoxGaussianLoss, box_gaussian_kl


def _gaussian(box, a):
    x, y, z, dx, dy, dz, yaw = box
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    scale = np.diag([dx, dy, dz]) / (2 * a)
    return np.array([x, y, z]), rot @ scale @ scale.T @ rot.T


def kl_reference(pred, target, a):
    """KL(N_pred || N_target) from the definition, float64, one box at a time."""
    out = []
    for i, (p, t) in enumerate(zip(pred, target)):
        ai = a[i] if np.ndim(a) else a
        mu_p, cov_p = _gaussian(p, ai)
        mu_t, cov_t = _gaussian(t, ai)
        inv_t = np.linalg.inv(cov_t)
        d = mu_p - mu_t
        out.append(0.5 * (d @ inv_t @ d + np.trace(inv_t @ cov_p)
                          + math.log(np.linalg.det(cov_t) / np.linalg.det(cov_p)) - 3))
    return np.array(out)


def random_boxes(n, rng):
    centre = rng.uniform(-20, 20, (n, 3))
    size = rng.uniform(0.3, 5.0, (n, 3))
    yaw = rng.uniform(-math.pi, math.pi, (n, 1))
    return np.concatenate([centre, size, yaw], axis=1)


def test_matches_closed_form_float64():
    rng = np.random.default_rng(0)
    target = random_boxes(64, rng)
    pred = target + rng.normal(0, 0.5, target.shape)
    pred[:, 3:6] = np.abs(pred[:, 3:6]) + 0.1
    for a in (1.0, 3.0):
        got = box_gaussian_kl(torch.from_numpy(pred), torch.from_numpy(target), a=a).numpy()
        np.testing.assert_allclose(got, kl_reference(pred, target, a), rtol=1e-6, atol=0)
    a_per_box = rng.uniform(0.5, 3.0, 64)
    got = box_gaussian_kl(torch.from_numpy(pred), torch.from_numpy(target), a=torch.from_numpy(a_per_box))
    np.testing.assert_allclose(got.numpy(), kl_reference(pred, target, a_per_box), rtol=1e-6, atol=0)


def test_float32_close_to_reference():
    rng = np.random.default_rng(1)
    target = random_boxes(32, rng)
    pred = target + rng.normal(0, 0.2, target.shape)
    pred[:, 3:6] = np.abs(pred[:, 3:6]) + 0.1
    got = box_gaussian_kl(torch.from_numpy(pred).float(), torch.from_numpy(target).float()).numpy()
    np.testing.assert_allclose(got, kl_reference(pred, target, 1.0), rtol=1e-3, atol=1e-4)


def test_zero_for_identical_boxes():
    boxes = torch.from_numpy(random_boxes(16, np.random.default_rng(2)))
    kl = box_gaussian_kl(boxes, boxes.clone(), a=3.0)
    assert torch.all(kl.abs() <= 1e-12), kl


def test_a_changes_only_the_centre_term():
    rng = np.random.default_rng(3)
    target = torch.from_numpy(random_boxes(16, rng))
    pred = target.clone()
    pred[:, 3:] += torch.from_numpy(rng.normal(0, 0.3, (16, 4)))
    pred[:, 3:6] = pred[:, 3:6].abs() + 0.1
    # Same centre: no dependence on a.
    torch.testing.assert_close(box_gaussian_kl(pred, target, a=1.0), box_gaussian_kl(pred, target, a=3.0),
                               rtol=1e-12, atol=1e-12)
    # Shifted centre: the difference is (a^2 - 1) times the a = 1 Mahalanobis half-term.
    shifted = pred.clone()
    shifted[:, :3] += torch.from_numpy(rng.normal(0, 0.5, (16, 3)))
    centre_term = box_gaussian_kl(shifted, target, a=1.0) - box_gaussian_kl(pred, target, a=1.0)
    torch.testing.assert_close(box_gaussian_kl(shifted, target, a=3.0) - box_gaussian_kl(pred, target, a=3.0),
                               9.0 * centre_term, rtol=1e-9, atol=1e-9)


def test_symmetric_in_yaw_by_pi():
    rng = np.random.default_rng(4)
    target = torch.from_numpy(random_boxes(16, rng))
    pred = target + torch.from_numpy(rng.normal(0, 0.3, (16, 7)))
    pred[:, 3:6] = pred[:, 3:6].abs() + 0.1
    base = box_gaussian_kl(pred, target)
    for flip_pred, flip_target in ((True, False), (False, True), (True, True)):
        p, t = pred.clone(), target.clone()
        p[:, 6] += math.pi * flip_pred
        t[:, 6] -= math.pi * flip_target
        torch.testing.assert_close(box_gaussian_kl(p, t), base, rtol=1e-9, atol=1e-9)


def test_finite_for_degenerate_predictions():
    target = torch.tensor([[1.0, 2.0, 0.5, 4.0, 1.8, 1.5, 0.3]]).repeat(6, 1)
    pred = target.clone().requires_grad_(False)
    pred[0, 3:6] = 0.0
    pred[1, 3:6] = -2.0
    pred[2, 0] = float("nan")
    pred[3, 4] = float("inf")
    pred[4, 6] = float("-inf")
    pred[5, :] = float("nan")
    pred.requires_grad_(True)
    kl = box_gaussian_kl(pred, target)
    assert torch.isfinite(kl).all(), kl
    kl.sum().backward()
    assert torch.isfinite(pred.grad).all(), pred.grad


def test_gradcheck():
    rng = np.random.default_rng(5)
    target = torch.from_numpy(random_boxes(4, rng))
    pred = (target + torch.from_numpy(rng.normal(0, 0.3, (4, 7))))
    pred[:, 3:6] = pred[:, 3:6].abs() + 0.2
    pred.requires_grad_(True)
    assert torch.autograd.gradcheck(lambda p: box_gaussian_kl(p, target, a=2.0), (pred,))


def test_module_per_class_a_and_reductions():
    rng = np.random.default_rng(6)
    target = random_boxes(6, rng)
    pred = target + rng.normal(0, 0.3, target.shape)
    pred[:, 3:6] = np.abs(pred[:, 3:6]) + 0.1
    labels = torch.tensor([0, 1, 2, 0, 1, 2])
    loss = BoxGaussianLoss(a=[3.0, 1.0, 1.0], loss_weight=2.0)
    ref = kl_reference(pred, target, np.array([3.0, 1.0, 1.0])[labels.numpy()])
    got = loss(torch.from_numpy(pred), torch.from_numpy(target), labels=labels)
    assert got.item() == pytest.approx(2.0 * ref.mean(), rel=1e-9)
    none = BoxGaussianLoss(a=3.0, reduction="none")(torch.from_numpy(pred), torch.from_numpy(target))
    np.testing.assert_allclose(none.numpy(), kl_reference(pred, target, 3.0), rtol=1e-9)
    # No positives: zero, still differentiable.
    empty = torch.zeros(0, 7, requires_grad=True)
    zero = loss(empty, torch.zeros(0, 7), labels=torch.zeros(0, dtype=torch.long))
    assert zero.item() == 0.0 and zero.requires_grad


def test_bad_input_errors():
    good = torch.ones(3, 7)
    with pytest.raises(ValueError, match="pred must have shape"):
        box_gaussian_kl(torch.ones(3, 6), good)
    with pytest.raises(ValueError, match="target must have shape"):
        box_gaussian_kl(good, torch.ones(3))
    with pytest.raises(TypeError, match="pred must be a floating-point"):
        box_gaussian_kl(torch.ones(3, 7, dtype=torch.long), good)
    with pytest.raises(ValueError, match="same shape"):
        box_gaussian_kl(good, torch.ones(2, 7))
    with pytest.raises(ValueError, match="a must be a scalar or have shape"):
        box_gaussian_kl(good, good, a=torch.ones(2))
    with pytest.raises(ValueError, match="a must be a positive"):
        BoxGaussianLoss(a=[3.0, -1.0])
    with pytest.raises(ValueError, match="labels are required"):
        BoxGaussianLoss(a=[3.0, 1.0])(good, good)
    with pytest.raises(ValueError, match="reduction must be one of"):
        BoxGaussianLoss(reduction="avg")

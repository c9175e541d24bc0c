r"""Box Gaussian Loss (BGL): KL divergence between the 3D Gaussians of a predicted and a target box.

A box (x, y, z, dx, dy, dz, yaw) with z at the box centre becomes N(mu, Sigma) with mu = (x, y, z),
Sigma = R S S^T R^T, S = diag(dx, dy, dz) / (2a), R the rotation by yaw about z. Then

    KL(N_pred || N_tgt) = 1/2 [ (mu_p - mu_t)^T Sigma_t^{-1} (mu_p - mu_t) + tr(Sigma_t^{-1} Sigma_p)
                               + ln(|Sigma_t| / |Sigma_p|) - 3 ].

`a` scales both covariances alike, so it cancels everywhere except in the Mahalanobis (centre) term,
which it multiplies by a^2 (paper, "Box Gaussian Loss"; the authors' VoD factor 9 for Car is a = 3).
Everything is evaluated in the target box's frame with the relative yaw, so no matrix is inverted.
"""
from typing import Optional, Sequence, Union

import torch
from mmengine.model import BaseModule

from rgd3d_plugin.models.layers import clamp_finite
from rgd3d_plugin.registry import MODELS

from .reduction import check_reduction, weight_reduce_loss

# Predictions are replaced / clamped into this box before the KL, so that a diverging or NaN output gives a
# large but finite loss (metres; far beyond any radar range or object size).
MAX_ABS_COORD = 1.0e4
MAX_SIZE = 1.0e3
DEFAULT_MIN_SIZE = 1.0e-3

ScaleA = Union[float, torch.Tensor]


def box_gaussian_kl_parts(delta: torch.Tensor, pred_sizes: torch.Tensor, pred_sin: torch.Tensor,
                          pred_cos: torch.Tensor, target_sizes: torch.Tensor, target_sin: torch.Tensor,
                          target_cos: torch.Tensor, a: ScaleA = 1.0,
                          min_size: float = DEFAULT_MIN_SIZE) -> torch.Tensor:
    """KL(N_pred || N_target) from the box parts; the head calls this with its (sin, cos) outputs.

    Args:
        delta: [N, 3] predicted minus target centre.
        pred_sizes: [N, 3] predicted (dx, dy, dz); clamped to [min_size, MAX_SIZE].
        pred_sin, pred_cos: [N] predicted yaw as sine and cosine (unit norm expected).
        target_sizes: [N, 3] target sizes, > 0 (not clamped: a degenerate target is the caller's error).
        target_sin, target_cos: [N] target yaw.
        a: scalar or [N] scale of the centre term (Sigma = R diag(size / 2a)^2 R^T).
        min_size: lower bound of the predicted sizes in metres.

    Returns:
        [N] KL divergences.
    """
    delta = clamp_finite(delta, MAX_ABS_COORD)
    pred_sizes = torch.nan_to_num(pred_sizes, nan=min_size, posinf=MAX_SIZE).clamp(min_size, MAX_SIZE)
    pred_sin = clamp_finite(pred_sin, 1.0)
    pred_cos = clamp_finite(pred_cos, 1.0)
    half_p = pred_sizes / 2  # standard deviations times a
    half_t = target_sizes / 2
    var_p = half_p.square()
    inv_var_t = half_t.square().reciprocal()
    # Centre offset rotated into the target box's frame.
    u = target_cos * delta[:, 0] + target_sin * delta[:, 1]
    v = -target_sin * delta[:, 0] + target_cos * delta[:, 1]
    a2 = torch.as_tensor(a, dtype=delta.dtype, device=delta.device).square()
    mahalanobis = a2 * (u.square() * inv_var_t[:, 0] + v.square() * inv_var_t[:, 1]
                        + delta[:, 2].square() * inv_var_t[:, 2])
    # Relative yaw (pred relative to target): R_t^T R_p = R(c, s).
    c = pred_cos * target_cos + pred_sin * target_sin
    s = pred_sin * target_cos - pred_cos * target_sin
    c2, s2 = c.square(), s.square()
    trace = ((c2 * var_p[:, 0] + s2 * var_p[:, 1]) * inv_var_t[:, 0]
             + (s2 * var_p[:, 0] + c2 * var_p[:, 1]) * inv_var_t[:, 1]
             + var_p[:, 2] * inv_var_t[:, 2])
    log_det_ratio = 2 * (half_t.log() - half_p.log()).sum(dim=1)
    return 0.5 * (mahalanobis + trace + log_det_ratio - 3)


def _check_boxes(boxes: torch.Tensor, name: str) -> None:
    if not isinstance(boxes, torch.Tensor):
        raise TypeError(f"{name} must be a torch.Tensor, got {type(boxes).__name__}")
    if boxes.dim() != 2 or boxes.shape[1] != 7:
        raise ValueError(f"{name} must have shape [N, 7] (x, y, z, dx, dy, dz, yaw), got {tuple(boxes.shape)}")
    if not boxes.is_floating_point():
        raise TypeError(f"{name} must be a floating-point tensor, got {boxes.dtype}")


def box_gaussian_kl(pred: torch.Tensor, target: torch.Tensor, a: ScaleA = 1.0,
                    min_size: float = DEFAULT_MIN_SIZE) -> torch.Tensor:
    """Box Gaussian KL divergence per box pair.

    Args:
        pred: [N, 7] predicted boxes (x, y, z_centre, dx, dy, dz, yaw), metres and radians.
        target: [N, 7] target boxes, same layout, sizes > 0.
        a: scalar or [N] scaling hyper-parameter (> 0).
        min_size: lower bound applied to the predicted sizes.

    Returns:
        [N] KL(N_pred || N_target).
    """
    _check_boxes(pred, "pred")
    _check_boxes(target, "target")
    if pred.shape != target.shape:
        raise ValueError(f"pred and target must have the same shape, got {tuple(pred.shape)} and "
                         f"{tuple(target.shape)}")
    if isinstance(a, torch.Tensor) and a.dim() > 0 and a.shape != pred.shape[:1]:
        raise ValueError(f"a must be a scalar or have shape [N] = [{pred.shape[0]}], got {tuple(a.shape)}")
    yaw = clamp_finite(pred[:, 6], MAX_ABS_COORD)
    return box_gaussian_kl_parts(pred[:, :3] - target[:, :3], pred[:, 3:6], yaw.sin(), yaw.cos(),
                                 target[:, 3:6], target[:, 6].sin(), target[:, 6].cos(), a, min_size)


@MODELS.register_module()
class BoxGaussianLoss(BaseModule):
    """The Box Gaussian Loss as a module.

    Args:
        a: scale hyper-parameter, a float or a per-class list indexed by the global label (the paper: 3 for
            Car and Truck, 1 for Pedestrian and Cyclist).
        loss_weight: multiplier of the result (the paper's lambda, 1.0).
        reduction: 'none', 'mean' (over boxes, or over `avg_factor`) or 'sum'.
        min_size: lower bound of the predicted sizes in metres.
    """

    def __init__(self, a: Union[float, Sequence[float]] = 1.0, loss_weight: float = 1.0,
                 reduction: str = "mean", min_size: float = DEFAULT_MIN_SIZE) -> None:
        super().__init__()
        values = [a] if isinstance(a, (int, float)) else list(a)
        if not values or any(not isinstance(v, (int, float)) or v <= 0 for v in values):
            raise ValueError(f"a must be a positive number or a non-empty list of them, got {a!r}")
        self.per_class = not isinstance(a, (int, float))
        self.register_buffer("a", torch.tensor(values, dtype=torch.float32), persistent=False)
        self.loss_weight = loss_weight
        self.reduction = check_reduction(reduction)
        self.min_size = min_size

    def scale_for(self, labels: Optional[torch.Tensor]) -> torch.Tensor:
        """The `a` of each box: [N] for per-class `a` (needs `labels` [N] int64), else 0-dim."""
        if not self.per_class:
            return self.a[0]
        if labels is None:
            raise ValueError("labels are required when BoxGaussianLoss has a per-class `a`")
        return self.a[labels]

    def forward_parts(self, delta: torch.Tensor, pred_sizes: torch.Tensor, pred_sin: torch.Tensor,
                      pred_cos: torch.Tensor, target_sizes: torch.Tensor, target_sin: torch.Tensor,
                      target_cos: torch.Tensor, labels: Optional[torch.Tensor] = None,
                      weight: Optional[torch.Tensor] = None, avg_factor: Optional[float] = None) -> torch.Tensor:
        """The loss from box parts (see :func:`box_gaussian_kl_parts`); `labels` [N] select a per-class `a`."""
        kl = box_gaussian_kl_parts(delta, pred_sizes, pred_sin, pred_cos, target_sizes, target_sin, target_cos,
                                   self.scale_for(labels), self.min_size)
        return self.loss_weight * weight_reduce_loss(kl, weight, self.reduction, avg_factor)

    def forward(self, pred: torch.Tensor, target: torch.Tensor, labels: Optional[torch.Tensor] = None,
                weight: Optional[torch.Tensor] = None, avg_factor: Optional[float] = None) -> torch.Tensor:
        """Args: pred, target: [N, 7] boxes with z at the centre; labels: [N] global class ids (for a per-class
        `a`); weight: [N]; avg_factor: the 'mean' divisor. Returns the loss (0 with a graph when N == 0)."""
        _check_boxes(pred, "pred")
        kl = box_gaussian_kl(pred, target, self.scale_for(labels), self.min_size)
        return self.loss_weight * weight_reduce_loss(kl, weight, self.reduction, avg_factor)

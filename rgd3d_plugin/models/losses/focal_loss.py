"""Gaussian focal loss of CornerNet / CenterNet on heatmaps with Gaussian-splatted targets."""
from typing import Optional

import torch
from mmengine.model import BaseModule

from rgd3d_plugin.registry import MODELS

from .reduction import check_reduction, weight_reduce_loss

_LOG_EPS = 1e-12  # keeps log() finite where a probability is exactly 0 or 1


def gaussian_focal_loss(pred: torch.Tensor, target: torch.Tensor, alpha: float = 2.0, gamma: float = 4.0,
                        pos_weight: float = 1.0, neg_weight: float = 1.0) -> torch.Tensor:
    """Element-wise Gaussian focal loss.

    loss = -w_pos [t == 1] (1 - p)^alpha log(p) - w_neg (1 - t)^gamma p^alpha log(1 - p)

    Args:
        pred: probabilities in [0, 1], any shape.
        target: Gaussian heatmap in [0, 1], same shape (peaks exactly 1).
        alpha: focusing exponent on the prediction.
        gamma: exponent of the negative-sample down-weighting near peaks.
        pos_weight, neg_weight: multipliers w_pos, w_neg of the two terms.

    Returns:
        Tensor with the shape of `pred`.
    """
    pos = target.eq(1).to(pred.dtype)
    near_peak = (1 - target).pow(gamma)
    pos_loss = -(pred + _LOG_EPS).log() * (1 - pred).pow(alpha) * pos
    neg_loss = -(1 - pred + _LOG_EPS).log() * pred.pow(alpha) * near_peak
    return pos_weight * pos_loss + neg_weight * neg_loss


@MODELS.register_module()
class GaussianFocalLoss(BaseModule):
    """Module form of :func:`gaussian_focal_loss` (mmdet vocabulary).

    Args:
        alpha: focusing exponent (2 in CenterPoint).
        gamma: negative down-weighting exponent (4 in CenterPoint).
        reduction: 'none', 'mean' or 'sum'.
        loss_weight: multiplier of the result.
        pos_weight, neg_weight: multipliers of the peak and the non-peak terms (mmdet's).
    """

    def __init__(self, alpha: float = 2.0, gamma: float = 4.0, reduction: str = "mean", loss_weight: float = 1.0,
                 pos_weight: float = 1.0, neg_weight: float = 1.0) -> None:
        super().__init__()
        self.alpha = alpha
        self.gamma = gamma
        self.pos_weight = pos_weight
        self.neg_weight = neg_weight
        self.reduction = check_reduction(reduction)
        self.loss_weight = loss_weight

    def forward(self, pred: torch.Tensor, target: torch.Tensor, weight: Optional[torch.Tensor] = None,
                avg_factor: Optional[float] = None) -> torch.Tensor:
        """Args: pred, target: same shape, probabilities and Gaussian targets; weight: broadcastable;
        avg_factor: the 'mean' divisor (CenterPoint: the number of peaks). Returns the weighted loss."""
        if pred.shape != target.shape:
            raise ValueError(f"pred and target must have the same shape, got {tuple(pred.shape)} "
                             f"and {tuple(target.shape)}")
        loss = gaussian_focal_loss(pred, target, self.alpha, self.gamma, self.pos_weight, self.neg_weight)
        return self.loss_weight * weight_reduce_loss(loss, weight, self.reduction, avg_factor)

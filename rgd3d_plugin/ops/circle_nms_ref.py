"""The pure-PyTorch reference of the compiled `circle_nms`: the greedy pass of `greedy_suppression.py` by
squared BEV centre distance (the 'torch' backend, and what 'auto' runs where the op is not built)."""
import torch

from .greedy_suppression import greedy_suppression


def circle_nms_ref(centers: torch.Tensor, valid: torch.Tensor, dist_thresh: float, post_max_size: int) -> torch.Tensor:
    """`circle_nms` by `greedy_suppression`: candidate j falls when a kept i < j has |c_i - c_j|^2 <= dist_thresh
    (compared in the centres' dtype)."""

    def suppresses(first: torch.Tensor) -> torch.Tensor:
        centre = centers.gather(1, first.unsqueeze(-1).expand(-1, 1, 2))  # [B, 1, 2]
        return (centers - centre).square().sum(-1) <= dist_thresh

    return greedy_suppression(suppresses, valid, post_max_size)

"""Greedy non-maximum suppression of score-sorted candidates, batched and on the tensors' device.

Both variants run the same greedy pass: each round keeps, in every row at once, the best candidate still
standing and removes the candidates it suppresses, so min(K, post_max_size) rounds give the greedy answer
truncated to post_max_size, with no host sync. A round compares one candidate per row with the others, so
the work is O(post_max_size K), never a K x K matrix of rotated overlaps.
"""
from typing import Callable

import torch

from rgd3d_plugin.structures.rotated_overlap import radar_bev_iou


def greedy_suppression(suppresses: Callable[[torch.Tensor], torch.Tensor], valid: torch.Tensor,
                       post_max_size: int) -> torch.Tensor:
    """The greedy NMS pass.

    Args:
        suppresses: maps the index [B, 1] of each row's kept candidate to the [B, K] bool mask of the
            candidates it suppresses.
        valid: [B, K] bool candidates taking part (the others neither suppress nor are kept); each row is
            sorted by descending score.
        post_max_size: at most this many kept per row (the best ones).

    Returns:
        [B, K] bool mask of the kept candidates.
    """
    b, k = valid.shape
    keep = torch.zeros_like(valid)
    if k == 0:
        return keep
    order = torch.arange(k, device=valid.device).expand(b, k)
    remaining = valid.clone()
    for _ in range(min(k, post_max_size)):
        picked = remaining.any(dim=1, keepdim=True)  # [B, 1]
        first = torch.where(remaining, order, k).min(dim=1, keepdim=True).values.clamp(max=k - 1)
        chosen = order == first
        keep |= chosen & picked
        remaining &= ~((suppresses(first) | chosen) & picked)
    return keep


def _check(boxes: torch.Tensor, valid: torch.Tensor, width: int, name: str) -> None:
    if boxes.dim() != 3 or boxes.shape[-1] != width:
        raise ValueError(f"{name} must have shape [B, K, {width}], got {tuple(boxes.shape)}")
    if valid.shape != boxes.shape[:2]:
        raise ValueError(f"valid must have shape {tuple(boxes.shape[:2])}, got {tuple(valid.shape)}")


def circle_nms(centers: torch.Tensor, valid: torch.Tensor, dist_thresh: float, post_max_size: int) -> torch.Tensor:
    """Greedy suppression by squared BEV centre distance (mmdet3d's `circle_nms`).

    Candidate j is suppressed when some kept candidate i < j has |c_i - c_j|^2 <= dist_thresh: the threshold
    is a squared distance (ref §19).

    Args:
        centers: [B, K, 2] BEV centres, each row sorted by descending score.
        valid: [B, K] bool candidates that passed the score and range filters.
        dist_thresh: squared-distance threshold in m^2.
        post_max_size: at most this many kept per row (the best ones).

    Returns:
        [B, K] bool mask of the kept candidates.
    """
    _check(centers, valid, 2, "centers")

    def suppresses(first: torch.Tensor) -> torch.Tensor:
        centre = centers.gather(1, first.unsqueeze(-1).expand(-1, 1, 2))  # [B, 1, 2]
        return (centers - centre).square().sum(-1) <= dist_thresh

    return greedy_suppression(suppresses, valid, post_max_size)


def rotated_nms(boxes: torch.Tensor, valid: torch.Tensor, iou_thresh: float, post_max_size: int) -> torch.Tensor:
    """Greedy suppression by rotated BEV IoU (mmdet3d's `nms_bev` with mmcv's `nms_rotated`).

    Candidate j is suppressed when some kept candidate i < j has IoU(i, j) >= iou_thresh (mmcv's CPU kernel;
    its CUDA kernel uses >, which differs only at an exact tie).

    Args:
        boxes: [B, K, 5] radar BEV boxes (x, y, dx, dy, yaw), each row sorted by descending score.
        valid: [B, K] bool candidates taking part.
        iou_thresh: IoU threshold.
        post_max_size: at most this many kept per row.

    Returns:
        [B, K] bool mask of the kept candidates.
    """
    _check(boxes, valid, 5, "boxes")

    def suppresses(first: torch.Tensor) -> torch.Tensor:
        box = boxes.gather(1, first.unsqueeze(-1).expand(-1, 1, 5))  # [B, 1, 5]
        return radar_bev_iou(box, boxes).squeeze(1) >= iou_thresh

    return greedy_suppression(suppresses, valid, post_max_size)

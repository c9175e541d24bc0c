"""Greedy non-maximum suppression of score-sorted candidates, batched and on the tensors' device.

Both variants build a [B, K, K] "too close" relation and run the same greedy pass: each round keeps, in
every row at once, the best candidate still standing and removes what it suppresses, so min(K, post_max_size)
rounds give the greedy answer truncated to post_max_size, with no host sync.
"""
import torch

from rgd3d_plugin.structures.rotated_overlap import radar_bev_iou


def greedy_suppression(near: torch.Tensor, valid: torch.Tensor, post_max_size: int) -> torch.Tensor:
    """The greedy NMS pass.

    Args:
        near: [B, K, K] bool, near[b, i, j]: a kept candidate i suppresses candidate j.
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
    near = near | torch.eye(k, dtype=torch.bool, device=valid.device)
    order = torch.arange(k, device=valid.device).expand(b, k)
    remaining = valid.clone()
    for _ in range(min(k, post_max_size)):
        picked = remaining.any(dim=1, keepdim=True)  # [B, 1]
        first = torch.where(remaining, order, k).min(dim=1, keepdim=True).values.clamp(max=k - 1)
        keep |= (order == first) & picked
        neighbours = near.gather(1, first.unsqueeze(-1).expand(b, 1, k)).squeeze(1)
        remaining &= ~(neighbours & picked)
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
    near = (centers.unsqueeze(2) - centers.unsqueeze(1)).square().sum(-1) <= dist_thresh  # [B, K, K]
    return greedy_suppression(near, valid, post_max_size)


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
    return greedy_suppression(radar_bev_iou(boxes, boxes) >= iou_thresh, valid, post_max_size)

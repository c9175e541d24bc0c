"""Greedy non-maximum suppression of score-sorted candidates, batched and on the tensors' device.

`circle_nms` (by squared centre distance, what the paper's configs use) is the compiled op of
`rgd3d_plugin.ops`; `rotated_nms` (by rotated BEV IoU) runs the ops' vectorised greedy pass, one candidate
per row and round, so its work is O(post_max_size K), never a K x K matrix of rotated overlaps.
"""
import torch

from rgd3d_plugin.ops.circle_nms import circle_nms
from rgd3d_plugin.ops.greedy_suppression import greedy_suppression
from rgd3d_plugin.structures.rotated_overlap import radar_bev_iou

__all__ = ["circle_nms", "rotated_nms"]


def _check(boxes: torch.Tensor, valid: torch.Tensor, width: int, name: str) -> None:
    if boxes.dim() != 3 or boxes.shape[-1] != width:
        raise ValueError(f"{name} must have shape [B, K, {width}], got {tuple(boxes.shape)}")
    if valid.shape != boxes.shape[:2]:
        raise ValueError(f"valid must have shape {tuple(boxes.shape[:2])}, got {tuple(valid.shape)}")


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

"""BEV and 3D overlaps of every ground-truth / detection pair that share a frame.

Only pairs whose bounding circles meet are clipped exactly; the rest have zero overlap. The result
is sparse: the pairs with a positive BEV intersection.
"""
from typing import NamedTuple

import numpy as np

from rgd3d_plugin.structures.rotated_overlap import camera_ious_aligned

from .annos import Objects


class PairOverlaps(NamedTuple):
    """Sparse overlaps: pair p links ground truth `gt[p]` and detection `dt[p]` (global indices).

    Fields: gt [P] int64, dt [P] int64, bev [P] float64 IoU, iou_3d [P] float64 IoU.
    """
    gt: np.ndarray
    dt: np.ndarray
    bev: np.ndarray
    iou_3d: np.ndarray


def _check_sizes(objects: Objects, mask: np.ndarray, what: str) -> None:
    bad = mask & (objects.boxes[:, 3:6] < 0).any(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(f"{what}[{objects.frame[i]}]: object '{objects.name[i]}' has negative dimensions "
                         f"{objects.boxes[i, 3:6].tolist()}")


def frame_pair_overlaps(gt: Objects, gt_mask: np.ndarray, dt: Objects,
                        dt_rotation_offset: float = 0.0) -> PairOverlaps:
    """Overlaps of the selected ground truths with every detection of their frame.

    Args:
        gt: ground-truth objects; gt_mask: [M] bool, the ones that can be matched at all.
        dt: detections.
        dt_rotation_offset: added to every detection's rotation_y before the overlaps (the VoD
            devkit 1.0.3 adds 0.01 rad; see protocols.py).

    Returns:
        PairOverlaps of the pairs with a positive BEV intersection, ordered by ground truth, then
        detection.
    """
    _check_sizes(gt, gt_mask, "gt_annos")
    _check_sizes(dt, np.ones(len(dt.frame), dtype=bool), "dt_annos")
    gi = np.flatnonzero(gt_mask)
    per_gt = np.diff(dt.offsets)[gt.frame[gi]]
    first = np.repeat(np.cumsum(per_gt) - per_gt, per_gt)
    g = np.repeat(gi, per_gt)
    d = np.repeat(dt.offsets[gt.frame[gi]], per_gt) + np.arange(per_gt.sum()) - first

    gt_boxes = gt.boxes[g]
    dt_boxes = dt.boxes[d].copy()
    dt_boxes[:, 6] += dt_rotation_offset
    # bounding circles: a cheap exact rejection of pairs that cannot intersect
    reach = 0.5 * (np.hypot(gt_boxes[:, 3], gt_boxes[:, 5]) + np.hypot(dt_boxes[:, 3], dt_boxes[:, 5]))
    near = np.hypot(gt_boxes[:, 0] - dt_boxes[:, 0], gt_boxes[:, 2] - dt_boxes[:, 2]) <= reach * (1 + 1e-9)
    g, d, gt_boxes, dt_boxes = g[near], d[near], gt_boxes[near], dt_boxes[near]

    bev, iou_3d = camera_ious_aligned(gt_boxes, dt_boxes)
    keep = bev > 0
    return PairOverlaps(gt=g[keep], dt=d[keep], bev=bev[keep], iou_3d=iou_3d[keep])

"""Bird's-eye-view pictures of points, ground truth and predictions with the ego position (paper Fig. 4).

Axes follow the radar frame seen from above: x (forward) points up, y (left) points left, metres.
"""
from typing import Optional, Sequence

import numpy as np
import torch

from rgd3d_plugin.structures.boxes import box_corners_3d
from rgd3d_plugin.visualization.canvas import (
    EGO_COLOR,
    GT_COLOR,
    POINT_CMAP,
    PRED_COLOR,
    as_numpy,
    new_figure,
    save_figure,
)


def bev_box_outlines(boxes: np.ndarray) -> np.ndarray:
    """Closed BEV outlines plus a heading tick, as (y, x) polylines for plotting.

    Args:
        boxes: [K, 7] radar-frame boxes (x, y, z_bottom, dx, dy, dz, yaw).

    Returns:
        [K, 7, 2]: the 4 corners, the first again, the front-edge midpoint and the centre, as (y, x).
    """
    corners = box_corners_3d(boxes)[:, :4, :2]  # counter-clockwise from the rear right corner
    front = 0.5 * (corners[:, 1] + corners[:, 2])
    path = np.concatenate([corners, corners[:, :1], front[:, None], boxes[:, None, :2]], axis=1)
    return path[..., ::-1]


def draw_bev(ax, points=None, gt_boxes=None, pred_boxes=None, pred_scores=None,
             point_cloud_range: Optional[Sequence[float]] = None, score_thr: float = 0.0,
             title: Optional[str] = None) -> None:
    """Draws one frame on a matplotlib axes.

    Args:
        ax: the axes.
        points: [N, C >= 3] radar-frame points, coloured by height; or None.
        gt_boxes: [M, 7] ground truth (green); or None.
        pred_boxes: [K, 7] predictions (red); or None.
        pred_scores: [K] scores; predictions below `score_thr` are not drawn.
        point_cloud_range: [xmin, ymin, zmin, xmax, ymax, zmax]: the view; else fitted to the content.
        score_thr: the lowest score drawn.
        title: axes title.
    """
    from matplotlib.collections import LineCollection

    points = as_numpy(points, "points", 3)
    gt = as_numpy(gt_boxes, "gt_boxes", 7, exact=True)
    pred = as_numpy(pred_boxes, "pred_boxes", 7, exact=True)
    if pred_scores is not None:
        scores = as_numpy(torch.as_tensor(pred_scores).reshape(-1, 1), "pred_scores", 1, exact=True)[:, 0]
        if len(scores) != len(pred):
            raise ValueError(f"pred_scores has {len(scores)} entries for {len(pred)} pred_boxes")
        pred = pred[scores >= score_thr]
    if len(points):
        z = points[:, 2]
        # Start the colour scale below the lowest point so no point is drawn near-white.
        ax.scatter(points[:, 1], points[:, 0], c=z, cmap=POINT_CMAP, s=3, linewidths=0,
                   vmin=z.min() - 0.6 * (np.ptp(z) + 1e-3), vmax=z.max() + 1e-3)
    for boxes, color, label in ((gt, GT_COLOR, "ground truth"), (pred, PRED_COLOR, "prediction")):
        if len(boxes):
            ax.add_collection(LineCollection(bev_box_outlines(boxes), colors=color, linewidths=1.5, label=label))
    ax.plot([0.0], [0.0], marker="^", markersize=10, color=EGO_COLOR, linestyle="none", label="ego (radar)")
    if point_cloud_range is not None:
        xmin, ymin, _, xmax, ymax, _ = point_cloud_range
        ax.set_xlim(ymax, ymin)
        ax.set_ylim(min(xmin, 0.0) - 1.0, xmax)
    else:
        ax.autoscale()
        ax.invert_xaxis()
    ax.set_aspect("equal")
    ax.set_xlabel("y (m, left)")
    ax.set_ylabel("x (m, forward)")
    ax.legend(loc="upper right", fontsize=7)
    if title:
        ax.set_title(title)


def save_bev(path: str, points=None, gt_boxes=None, pred_boxes=None, pred_scores=None,
             point_cloud_range: Optional[Sequence[float]] = None, score_thr: float = 0.0,
             title: Optional[str] = None, dpi: int = 100) -> str:
    """`draw_bev` into a PNG file; returns the path. Arguments as for `draw_bev`."""
    fig, (ax,) = new_figure()
    draw_bev(ax, points, gt_boxes, pred_boxes, pred_scores, point_cloud_range, score_thr, title)
    fig.tight_layout()
    return save_figure(fig, path, dpi)

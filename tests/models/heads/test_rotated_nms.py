"""Rotated BEV IoU of radar boxes and the rotated NMS against independent float64 references."""
import math

import numpy as np
import pytest
import torch

from rgd3d_plugin.models.heads import rotated_nms
from rgd3d_plugin.structures import radar_bev_iou


def corners(box):
    """Radar BEV box (x, y, dx, dy, yaw) -> its 4 corners, counter-clockwise; dx along (cos yaw, sin yaw)."""
    x, y, dx, dy, yaw = box
    c, s = math.cos(yaw), math.sin(yaw)
    return [(x + c * u - s * v, y + s * u + c * v) for u, v in ((dx / 2, dy / 2), (-dx / 2, dy / 2),
                                                                 (-dx / 2, -dy / 2), (dx / 2, -dy / 2))]


def inside(p, poly):
    """p in the closed convex CCW polygon."""
    return all((b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= -1e-12
               for a, b in zip(poly, poly[1:] + poly[:1]))


def segment_hits(p, q):
    """Intersection points of the edges of two polygons."""
    hits = []
    for a, b in zip(p, p[1:] + p[:1]):
        for c, d in zip(q, q[1:] + q[:1]):
            den = (b[0] - a[0]) * (d[1] - c[1]) - (b[1] - a[1]) * (d[0] - c[0])
            if abs(den) < 1e-15:
                continue
            t = ((c[0] - a[0]) * (d[1] - c[1]) - (c[1] - a[1]) * (d[0] - c[0])) / den
            u = ((c[0] - a[0]) * (b[1] - a[1]) - (c[1] - a[1]) * (b[0] - a[0])) / den
            if 0 <= t <= 1 and 0 <= u <= 1:
                hits.append((a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])))
    return hits


def iou_reference(a, b):
    """The intersection is the convex hull of the corners inside the other box and the edge crossings."""
    pa, pb = corners(a), corners(b)
    pts = [p for p in pa if inside(p, pb)] + [p for p in pb if inside(p, pa)] + segment_hits(pa, pb)
    if len(pts) < 3:
        return 0.0
    cx, cy = sum(p[0] for p in pts) / len(pts), sum(p[1] for p in pts) / len(pts)
    pts.sort(key=lambda p: math.atan2(p[1] - cy, p[0] - cx))
    inter = 0.5 * abs(sum(p[0] * q[1] - q[0] * p[1] for p, q in zip(pts, pts[1:] + pts[:1])))
    return inter / (a[2] * a[3] + b[2] * b[3] - inter)


def random_boxes(rng, b, k, spread=4.0):
    return np.concatenate([rng.uniform(0, spread, (b, k, 2)), rng.uniform(0.3, 3.0, (b, k, 2)),
                           rng.uniform(-math.pi, math.pi, (b, k, 1))], axis=-1)


def test_radar_bev_iou_matches_the_hull_reference():
    rng = np.random.default_rng(0)
    boxes = random_boxes(rng, 2, 25)
    got = radar_bev_iou(torch.from_numpy(boxes), torch.from_numpy(boxes[:, :17]))
    assert got.shape == (2, 25, 17)
    want = np.array([[[iou_reference(boxes[f, i], boxes[f, j]) for j in range(17)] for i in range(25)]
                     for f in range(2)])
    np.testing.assert_allclose(got.numpy(), want, atol=1e-10)
    assert (want > 0.05).mean() > 0.1  # the data overlap often enough to mean something


def test_radar_bev_iou_hand_cases_and_yaw_sense():
    boxes = torch.tensor([[[0.0, 0.0, 2.0, 2.0, 0.0], [1.0, 0.0, 2.0, 2.0, 0.0], [0.0, 0.0, 2.0, 2.0, math.pi / 4],
                           [1.5, 1.5, 6.0, 0.2, math.pi / 4], [1.5, 1.5, 6.0, 0.2, -math.pi / 4],
                           [2.0, 2.0, 0.2, 0.2, 0.0]]], dtype=torch.float64)
    iou = radar_bev_iou(boxes, boxes)[0]
    assert iou[0, 1].item() == pytest.approx(2 / 6, rel=1e-12)  # shifted by half: 2 of 4 m^2 shared
    inter = 8 * (math.sqrt(2) - 1)  # a square and its 45-degree turn share a regular octagon
    assert iou[0, 2].item() == pytest.approx(inter / (8 - inter), rel=1e-12)
    # yaw turns from +x towards +y: at +45 degrees the bar runs through (2, 2), at -45 degrees it misses it.
    # In the bar's frame the small square is a diamond of half-diagonal 0.1 sqrt(2), cut at |v| = 0.1.
    tip = 0.1 * math.sqrt(2) - 0.1
    inter = 0.04 - 2 * tip ** 2
    assert iou[3, 5].item() == pytest.approx(inter / (1.2 + 0.04 - inter), rel=1e-9)
    assert iou[4, 5].item() == 0.0
    torch.testing.assert_close(iou.diagonal(), torch.ones(6, dtype=torch.float64))
    assert radar_bev_iou(boxes[:, :0], boxes).shape == (1, 0, 6)


def nms_reference(boxes, scores, thresh, post_max_size):
    """mmdet3d's nms_bev with mmcv's CPU nms_rotated: by descending score, suppress IoU >= thresh."""
    order = sorted(range(len(scores)), key=lambda i: -scores[i])
    keep, dead = [], set()
    for pos, i in enumerate(order):
        if i in dead:
            continue
        keep.append(i)
        dead.update(j for j in order[pos + 1:] if iou_reference(boxes[i], boxes[j]) >= thresh)
    return keep[:post_max_size]


@pytest.mark.parametrize("thresh, post", [(0.1, 100), (0.3, 6), (0.01, 100)])
def test_rotated_nms_matches_the_greedy_loop(thresh, post):
    rng = np.random.default_rng(1)
    boxes = random_boxes(rng, 3, 40, spread=6.0)
    scores = np.sort(rng.uniform(size=(3, 40)), axis=1)[:, ::-1]
    valid = rng.uniform(size=(3, 40)) > 0.2
    keep = rotated_nms(torch.from_numpy(boxes), torch.from_numpy(valid), thresh, post)
    for f in range(3):
        idx = np.nonzero(valid[f])[0]
        ref = nms_reference(boxes[f, idx].tolist(), scores[f, idx].tolist(), thresh, post)
        np.testing.assert_array_equal(np.nonzero(keep[f].numpy())[0], np.sort(idx[ref]))


def test_rotated_nms_input_errors():
    with pytest.raises(ValueError, match=r"boxes must have shape \[B, K, 5\]"):
        rotated_nms(torch.zeros(1, 3, 7), torch.ones(1, 3, dtype=torch.bool), 0.1, 5)
    with pytest.raises(ValueError, match=r"valid must have shape \(1, 3\)"):
        rotated_nms(torch.zeros(1, 3, 5), torch.ones(3, dtype=torch.bool), 0.1, 5)

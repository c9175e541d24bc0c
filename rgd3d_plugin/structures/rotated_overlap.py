"""Exact overlaps of rotated boxes, vectorised over box pairs: numpy in the KITTI camera frame (the
evaluator), and torch for radar-frame BEV boxes (rotated NMS, on the tensors' device).

Bird's-eye-view boxes are `(x, z, l, w, ry)`: the centre in the camera's ground plane (x right,
z forward), the length along the heading and the width across it, and the rotation about the
camera's y axis, so the heading points along (cos ry, -sin ry) in (x, z). 3D boxes are
`(x, y, z, l, h, w, ry)` with (x, y, z) the bottom centre (camera y points down, so the box spans
[y - h, y] vertically), as in KITTI labels.

The intersection of two rectangles is found by clipping one with the four half-planes of the other
(Sutherland-Hodgman) for all pairs at once, and its area by the shoelace formula. Both are exact up
to floating-point rounding; no numba, no compiled kernel. Radar BEV boxes (x, y, dx, dy, yaw) are the
same rectangles as camera-style (x, y, dx, dy, -yaw): the heading (cos yaw, sin yaw) = (cos ry, -sin ry).
"""
from typing import Tuple

import numpy as np
import torch

# Box pairs clipped at once by `radar_bev_iou` (bounds its working memory to some tens of MB).
_PAIRS_PER_CHUNK = 1 << 17


def _check(boxes, name: str, width: int) -> np.ndarray:
    b = np.asarray(boxes, dtype=np.float64)
    if b.ndim != 2 or b.shape[1] != width:
        raise ValueError(f"{name} must have shape [N, {width}], got {tuple(b.shape)}")
    if not np.isfinite(b).all():
        raise ValueError(f"{name} contains NaN or Inf")
    size_cols = [2, 3] if width == 5 else [3, 4, 5]
    if (b[:, size_cols] < 0).any():
        raise ValueError(f"{name} has negative sizes (columns {size_cols})")
    return b


def bev_corners(boxes: np.ndarray) -> np.ndarray:
    """Corners of BEV boxes, counter-clockwise in (x, z).

    Args:
        boxes: [N, 5] (x, z, l, w, ry).

    Returns:
        [N, 4, 2] corners (x, z).
    """
    return _corners(_check(boxes, "boxes", 5))


# The polygon clipping below runs on numpy arrays (the evaluator) and on torch tensors (rotated NMS, on
# their device, with no host sync); these few primitives are the only places the two differ.
def _xp(x):
    return torch if isinstance(x, torch.Tensor) else np


def _arange(n: int, like):
    return torch.arange(n, device=like.device) if isinstance(like, torch.Tensor) else np.arange(n)


def _take_along(x, index, axis: int):
    return torch.take_along_dim(x, index, axis) if isinstance(x, torch.Tensor) else np.take_along_axis(x, index, axis)


def _zeros_like_shape(like, shape):
    if isinstance(like, torch.Tensor):
        return torch.zeros(shape, dtype=like.dtype, device=like.device)
    return np.zeros(shape, dtype=like.dtype)


def _expand(index, shape):
    return index.expand(shape) if isinstance(index, torch.Tensor) else np.broadcast_to(index, shape)


def _put_along(out, index, values, axis: int) -> None:
    """out[..., index, ...] = values along `axis`, in place; `index` has `values`' shape, without repeats."""
    if isinstance(out, torch.Tensor):
        out.scatter_(axis, index, values)
    else:
        np.put_along_axis(out, index, values, axis)


def _corners(b):
    signs = [[1, 1], [-1, 1], [-1, -1], [1, -1]]
    if isinstance(b, torch.Tensor):
        signs = torch.tensor(signs, dtype=b.dtype, device=b.device)
    else:
        signs = np.array(signs, dtype=np.float64)
    xp = _xp(b)
    half = 0.5 * b[:, None, 2:4] * signs
    c, s = xp.cos(b[:, 4]), xp.sin(b[:, 4])
    # local (along, across) -> (x, z): along = (c, -s), across = (s, c); a proper rotation keeps CCW
    x = half[..., 0] * c[:, None] + half[..., 1] * s[:, None]
    z = -half[..., 0] * s[:, None] + half[..., 1] * c[:, None]
    return xp.stack([x + b[:, None, 0], z + b[:, None, 1]], -1)


def _clip_half_plane(poly, count, a, b):
    """One Sutherland-Hodgman step: keeps the part of each polygon left of the line a -> b.

    Args:
        poly: [K, V, 2] vertices, the first `count` of each row valid.
        count: [K] vertex counts.
        a, b: [K, 2] the directed clipping edge.

    Returns:
        (poly [K, V + 1, 2], count [K]).
    """
    xp = _xp(poly)
    k, v = poly.shape[:2]
    idx = _arange(v, poly)
    valid = idx[None, :] < count[:, None]
    nxt_idx = xp.where(idx[None, :] + 1 < count[:, None], idx[None, :] + 1, 0)
    edge = b - a
    dist = edge[:, None, 0] * (poly[..., 1] - a[:, None, 1]) - edge[:, None, 1] * (poly[..., 0] - a[:, None, 0])
    dist_nxt = _take_along(dist, nxt_idx, 1)
    nxt = _take_along(poly, nxt_idx[..., None], 1)
    inside, inside_nxt = dist >= 0, dist_nxt >= 0
    keep = valid & inside
    cross = valid & (inside != inside_nxt)
    # dist and dist_nxt have opposite signs where `cross`, so the denominator is never zero there
    t = xp.where(cross, dist / xp.where(cross, dist - dist_nxt, 1.0), 0.0)
    hit = poly + t[..., None] * (nxt - poly)
    emitted = (keep + 0) + cross  # bool -> int on both backends
    start = xp.cumsum(emitted, 1) - emitted
    # Vertex i writes its kept copy to slot start and its crossing to start + keep; what it does not emit
    # goes to a spare slot of its own (v + 1 + i, 2v + 1 + i), so no slot is written twice.
    spare = idx[None, :] + (v + 1)
    slot_keep = xp.where(keep, start, spare)
    slot_cross = xp.where(cross, start + keep, spare + v)
    out = _zeros_like_shape(poly, (k, 3 * v + 1, 2))
    _put_along(out, _expand(slot_keep[..., None], (k, v, 2)), poly, 1)
    _put_along(out, _expand(slot_cross[..., None], (k, v, 2)), hit, 1)
    return out[:, :v + 1], emitted.sum(1)


def _polygon_area(poly, count):
    xp = _xp(poly)
    v = poly.shape[1]
    idx = _arange(v, poly)
    nxt_idx = xp.where(idx[None, :] + 1 < count[:, None], idx[None, :] + 1, 0)
    nxt = _take_along(poly, nxt_idx[..., None], 1)
    cross = poly[..., 0] * nxt[..., 1] - poly[..., 1] * nxt[..., 0]
    return 0.5 * xp.abs(xp.where(idx[None, :] < count[:, None], cross, 0.0).sum(1))


def _intersection(a, b):
    """Intersection areas of the unchecked BEV box pairs (a[i], b[i]), [K, 5] each, numpy or torch."""
    # work relative to b's centre: keeps the shoelace sum well conditioned far from the origin
    shift = b[:, None, :2]
    poly = _corners(a) - shift
    clip = _corners(b) - shift
    if isinstance(a, torch.Tensor):
        count = torch.full((a.shape[0],), 4, dtype=torch.long, device=a.device)
    else:
        count = np.full(len(a), 4, dtype=np.int64)
    for i in range(4):  # each clip can add one vertex: at most 8
        poly, count = _clip_half_plane(poly, count, clip[:, i], clip[:, (i + 1) % 4])
    return _polygon_area(poly, count)


def bev_intersection_aligned(boxes_a, boxes_b) -> np.ndarray:
    """Intersection areas of the BEV box pairs (a[i], b[i]).

    Args:
        boxes_a: [K, 5] (x, z, l, w, ry).
        boxes_b: [K, 5].

    Returns:
        [K] float64 areas.
    """
    a = _check(boxes_a, "boxes_a", 5)
    b = _check(boxes_b, "boxes_b", 5)
    if len(a) != len(b):
        raise ValueError(f"boxes_a and boxes_b must have the same length, got {len(a)} and {len(b)}")
    return _intersection(a, b)


def _ratio(inter, union):
    xp = _xp(inter)
    return xp.where(union > 0, inter / xp.where(union > 0, union, 1.0), 0.0)


def bev_iou_aligned(boxes_a, boxes_b) -> np.ndarray:
    """BEV IoU of the pairs (a[i], b[i]); 0 where both boxes have zero area.

    Args:
        boxes_a: [K, 5] (x, z, l, w, ry).
        boxes_b: [K, 5].

    Returns:
        [K] float64.
    """
    a = _check(boxes_a, "boxes_a", 5)
    b = _check(boxes_b, "boxes_b", 5)
    inter = bev_intersection_aligned(a, b)
    return _ratio(inter, a[:, 2] * a[:, 3] + b[:, 2] * b[:, 3] - inter)


def camera_ious_aligned(boxes_a, boxes_b) -> Tuple[np.ndarray, np.ndarray]:
    """BEV and 3D IoU of the camera-frame pairs (a[i], b[i]) from one exact BEV intersection.

    The 3D intersection is the BEV intersection times the vertical overlap, as KITTI computes it.

    Args:
        boxes_a: [K, 7] (x, y, z, l, h, w, ry), (x, y, z) the bottom centre.
        boxes_b: [K, 7].

    Returns:
        (bev [K], iou_3d [K]) float64; 0 where a union is empty.
    """
    a = _check(boxes_a, "boxes_a", 7)
    b = _check(boxes_b, "boxes_b", 7)
    bev_cols = [0, 2, 3, 5, 6]
    inter = bev_intersection_aligned(a[:, bev_cols], b[:, bev_cols])
    bev = _ratio(inter, a[:, 3] * a[:, 5] + b[:, 3] * b[:, 5] - inter)
    height = np.minimum(a[:, 1], b[:, 1]) - np.maximum(a[:, 1] - a[:, 4], b[:, 1] - b[:, 4])
    inter = inter * np.maximum(height, 0.0)
    return bev, _ratio(inter, np.prod(a[:, 3:6], axis=1) + np.prod(b[:, 3:6], axis=1) - inter)


def camera_iou_3d_aligned(boxes_a, boxes_b) -> np.ndarray:
    """3D IoU of the camera-frame pairs (a[i], b[i]); see `camera_ious_aligned`.

    Args:
        boxes_a: [K, 7] (x, y, z, l, h, w, ry), bottom centre.
        boxes_b: [K, 7].

    Returns:
        [K] float64.
    """
    return camera_ious_aligned(boxes_a, boxes_b)[1]


def _all_pairs(fn, boxes_a, boxes_b, width: int) -> np.ndarray:
    a = _check(boxes_a, "boxes_a", width)
    b = _check(boxes_b, "boxes_b", width)
    ia, ib = np.meshgrid(np.arange(len(a)), np.arange(len(b)), indexing="ij")
    return fn(a[ia.ravel()], b[ib.ravel()]).reshape(len(a), len(b))


def bev_iou(boxes_a, boxes_b) -> np.ndarray:
    """BEV IoU of every pair.

    Args:
        boxes_a: [N, 5] (x, z, l, w, ry).
        boxes_b: [M, 5].

    Returns:
        [N, M] float64.
    """
    return _all_pairs(bev_iou_aligned, boxes_a, boxes_b, 5)


def camera_iou_3d(boxes_a, boxes_b) -> np.ndarray:
    """Camera-frame 3D IoU of every pair.

    Args:
        boxes_a: [N, 7] (x, y, z, l, h, w, ry), bottom centre.
        boxes_b: [M, 7].

    Returns:
        [N, M] float64.
    """
    return _all_pairs(camera_iou_3d_aligned, boxes_a, boxes_b, 7)


def radar_bev_iou(boxes_a: torch.Tensor, boxes_b: torch.Tensor) -> torch.Tensor:
    """Exact BEV IoU of every pair of radar-frame boxes, batched, on the tensors' device (no host sync).

    Args:
        boxes_a: [B, K, 5] (x, y, dx, dy, yaw) with dx along the heading, yaw from +x towards +y.
        boxes_b: [B, M, 5].

    Returns:
        [B, K, M] IoU; 0 where a union is empty.
    """
    if not isinstance(boxes_a, torch.Tensor) or not isinstance(boxes_b, torch.Tensor):
        raise TypeError("radar_bev_iou takes torch tensors")
    if boxes_a.dim() != 3 or boxes_b.dim() != 3 or boxes_a.shape[-1] != 5 or boxes_b.shape[-1] != 5 \
            or boxes_a.shape[0] != boxes_b.shape[0]:
        raise ValueError(f"boxes_a and boxes_b must have shapes [B, K, 5] and [B, M, 5], got "
                         f"{tuple(boxes_a.shape)} and {tuple(boxes_b.shape)}")
    b, k, m = boxes_a.shape[0], boxes_a.shape[1], boxes_b.shape[1]
    flip = boxes_a.new_tensor([1.0, 1.0, 1.0, 1.0, -1.0])  # radar yaw -> camera-style ry
    pairs_a = (boxes_a * flip)[:, :, None, :].expand(b, k, m, 5).reshape(-1, 5)
    pairs_b = (boxes_b * flip)[:, None, :, :].expand(b, k, m, 5).reshape(-1, 5)
    inter = torch.cat([_intersection(pairs_a[i:i + _PAIRS_PER_CHUNK], pairs_b[i:i + _PAIRS_PER_CHUNK])
                       for i in range(0, pairs_a.shape[0], _PAIRS_PER_CHUNK)] or [pairs_a.new_zeros(0)])
    union = pairs_a[:, 2] * pairs_a[:, 3] + pairs_b[:, 2] * pairs_b[:, 3] - inter
    return _ratio(inter, union).view(b, k, m)

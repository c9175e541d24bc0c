"""The one implementation of the box geometry: yaw wrapping, corners, points in boxes, camera <-> radar.

Radar boxes are [x, y, z_bottom, dx, dy, dz, yaw] in the radar frame (x forward, y left, z up): the
centre of the box's bottom face, its extent along its heading (dx), across it (dy) and upwards (dz),
and the heading angle from +x towards +y. KITTI camera boxes are a bottom-centre `location` in the
camera frame (x right, y down, z forward), `dimensions` (l, h, w) and `rotation_y` about the camera's y
axis. The conversion is mmdet3d's (docs/reference-implementation.md §4): the bottom
centre goes through inv(R0_rect @ Tr_velo_to_cam), (l, h, w) -> (dx=l, dy=w, dz=h) and
yaw = -ry - pi/2, wrapped; the calibration's small rotation is not applied to the yaw (ref §4).

`wrap_angle`, `box_corners_3d` and `points_in_boxes` take numpy arrays or torch tensors and return the
same kind; the camera/radar conversions work in float64 numpy (they run once per frame, off the hot path).
"""
import math
from typing import Dict, Sequence, Tuple, Union

import numpy as np
import torch

Array = Union[np.ndarray, torch.Tensor]


def wrap_angle(angle: Array, offset: float = 0.5, period: float = 2 * math.pi) -> Array:
    """Wraps angles into [-offset * period, (1 - offset) * period), by default [-pi, pi).

    angle - floor(angle / period + offset) * period (mmdet3d's `limit_period`).

    Args:
        angle: angles of any shape (numpy or torch).
        offset: where the interval starts, as a fraction of the period.
        period: the period.

    Returns:
        The wrapped angles, same shape and kind.
    """
    floor = torch.floor if isinstance(angle, torch.Tensor) else np.floor
    return angle - floor(angle / period + offset) * period


def _xp(x: Array):
    return torch if isinstance(x, torch.Tensor) else np


def _check_boxes(boxes: Array, name: str = "boxes") -> None:
    if not isinstance(boxes, (np.ndarray, torch.Tensor)):
        raise TypeError(f"{name} must be a numpy array or a torch tensor, got {type(boxes).__name__}")
    if boxes.ndim != 2 or boxes.shape[1] != 7:
        raise ValueError(f"{name} must have shape [K, 7] (x, y, z_bottom, dx, dy, dz, yaw), "
                         f"got {tuple(boxes.shape)}")


def box_corners_3d(boxes: Array) -> Array:
    """The 8 corners of radar-frame boxes.

    Corner order: the bottom face (z = z_bottom) counter-clockwise seen from above, starting at the
    rear right corner (local (-dx/2, -dy/2)), then the top face in the same order; corners [:, :4, :2]
    are therefore the BEV polygon in counter-clockwise order.

    Args:
        boxes: [K, 7] (x, y, z_bottom, dx, dy, dz, yaw), numpy or torch.

    Returns:
        [K, 8, 3] corners, same kind and dtype as `boxes`.
    """
    _check_boxes(boxes)
    xp = _xp(boxes)
    sx = np.array([-0.5, 0.5, 0.5, -0.5] * 2)
    sy = np.array([-0.5, -0.5, 0.5, 0.5] * 2)
    sz = np.array([0.0] * 4 + [1.0] * 4)
    if xp is torch:
        sx, sy, sz = (torch.as_tensor(s, dtype=boxes.dtype, device=boxes.device) for s in (sx, sy, sz))
    lx = boxes[:, 3:4] * sx  # [K, 8] local offsets
    ly = boxes[:, 4:5] * sy
    lz = boxes[:, 5:6] * sz
    c, s = xp.cos(boxes[:, 6:7]), xp.sin(boxes[:, 6:7])
    x = boxes[:, 0:1] + c * lx - s * ly
    y = boxes[:, 1:2] + s * lx + c * ly
    z = boxes[:, 2:3] + lz
    return xp.stack([x, y, z], -1)


def points_in_boxes(points: Array, boxes: Array) -> Array:
    """Which points lie inside which radar-frame boxes (faces included).

    A point p is inside when its offset from the bottom centre, rotated by -yaw, satisfies
    |local_x| <= dx/2, |local_y| <= dy/2 and 0 <= local_z <= dz.

    Args:
        points: [N, C] with C >= 3 (x, y, z first), numpy or torch.
        boxes: [K, 7], same kind as `points`.

    Returns:
        [N, K] bool mask (memory N*K: meant for per-frame point and box counts).
    """
    _check_boxes(boxes)
    if points.ndim != 2 or points.shape[1] < 3:
        raise ValueError(f"points must have shape [N, C>=3], got {tuple(points.shape)}")
    xp = _xp(boxes)
    d = points[:, None, :3] - boxes[None, :, :3]  # [N, K, 3]
    c, s = xp.cos(boxes[:, 6]), xp.sin(boxes[:, 6])
    lx = c * d[..., 0] + s * d[..., 1]
    ly = -s * d[..., 0] + c * d[..., 1]
    return ((xp.abs(lx) <= boxes[:, 3] / 2) & (xp.abs(ly) <= boxes[:, 4] / 2)
            & (d[..., 2] >= 0) & (d[..., 2] <= boxes[:, 5]))


def _calib_matrix(calib: Dict[str, np.ndarray], key: str) -> np.ndarray:
    if key not in calib:
        raise KeyError(f"calib has no '{key}' matrix (keys: {sorted(calib)})")
    mat = np.asarray(calib[key], dtype=np.float64)
    if mat.shape != (4, 4):
        raise ValueError(f"calib['{key}'] must be 4x4, got {mat.shape}")
    return mat


def _radar_to_rect(calib: Dict[str, np.ndarray]) -> np.ndarray:
    """R0_rect @ Tr_velo_to_cam: radar frame -> rectified camera frame, [4, 4]."""
    return _calib_matrix(calib, "R0_rect") @ _calib_matrix(calib, "Tr_velo_to_cam")


def _transform(points: np.ndarray, mat: np.ndarray) -> np.ndarray:
    return points @ mat[:3, :3].T + mat[:3, 3]


def _to_numpy(x, name: str, shape_tail: Tuple[int, ...]) -> np.ndarray:
    if isinstance(x, torch.Tensor):
        x = x.detach().cpu().numpy()
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 1 + len(shape_tail) or x.shape[1:] != shape_tail:
        expected = ", ".join(["M"] + [str(d) for d in shape_tail])
        raise ValueError(f"{name} must have shape [{expected}], got {x.shape}")
    return x


def camera_to_radar_boxes(location, dimensions_lhw, rotation_y,
                          calib: Dict[str, np.ndarray]) -> np.ndarray:
    """KITTI camera-frame boxes -> radar-frame boxes.

    Args:
        location: [M, 3] camera-frame bottom centres (x, y, z).
        dimensions_lhw: [M, 3] (l, h, w).
        rotation_y: [M] rotation about the camera y axis.
        calib: dict with 4x4 `R0_rect` and `Tr_velo_to_cam` (radar -> camera).

    Returns:
        [M, 7] float64 (x, y, z_bottom, dx=l, dy=w, dz=h, yaw=-ry-pi/2 wrapped to [-pi, pi)).
    """
    loc = _to_numpy(location, "location", (3,))
    dims = _to_numpy(dimensions_lhw, "dimensions_lhw", (3,))
    ry = _to_numpy(rotation_y, "rotation_y", ())
    if not len(loc) == len(dims) == len(ry):
        raise ValueError(f"location, dimensions_lhw and rotation_y have different lengths: "
                         f"{len(loc)}, {len(dims)}, {len(ry)}")
    xyz = _transform(loc, np.linalg.inv(_radar_to_rect(calib)))
    yaw = wrap_angle(-ry - math.pi / 2)
    return np.concatenate([xyz, dims[:, [0, 2, 1]], yaw[:, None]], axis=1)


def radar_to_camera_boxes(boxes, calib: Dict[str, np.ndarray]
                          ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Radar-frame boxes -> KITTI camera-frame boxes (the inverse of `camera_to_radar_boxes`).

    Args:
        boxes: [K, 7] radar-frame boxes (numpy or torch).
        calib: dict with 4x4 `R0_rect` and `Tr_velo_to_cam`.

    Returns:
        location [K, 3] (bottom centre), dimensions [K, 3] (l=dx, h=dz, w=dy), rotation_y [K]
        (-yaw - pi/2 wrapped to [-pi, pi)), all float64.
    """
    b = _to_numpy(boxes, "boxes", (7,))
    loc = _transform(b[:, :3], _radar_to_rect(calib))
    ry = wrap_angle(-b[:, 6] - math.pi / 2)
    return loc, b[:, [3, 5, 4]], ry


def project_to_image(points: np.ndarray, calib: Dict[str, np.ndarray]) -> np.ndarray:
    """Radar-frame points -> pixel coordinates and depth under P2 @ R0_rect @ Tr_velo_to_cam.

    Args:
        points: [..., 3] radar-frame points.
        calib: dict with 4x4 `P2`, `R0_rect`, `Tr_velo_to_cam`.

    Returns:
        [..., 3] (u, v, w): pixel coordinates (u, v) = (x/w, y/w) of the projected homogeneous
        point and its depth w (no check that w > 0, as mmdet3d's projection).
    """
    mat = _calib_matrix(calib, "P2") @ _radar_to_rect(calib)
    uvw = points @ mat[:3, :3].T + mat[:3, 3]
    return np.concatenate([uvw[..., :2] / uvw[..., 2:3], uvw[..., 2:3]], axis=-1)


def radar_boxes_to_kitti_annos(boxes, scores, labels, class_names: Sequence[str],
                               calib: Dict[str, np.ndarray], image_shape: Sequence[int],
                               limit_range: Sequence[float]) -> Dict[str, np.ndarray]:
    """Radar-frame predictions -> one frame's KITTI result dict (ref §24).

    The 2D box is the min/max of the 8 corners projected under P2 @ R0_rect @ Tr_velo_to_cam,
    clipped to [0, W] x [0, H]. A box is kept when its unclipped 2D box overlaps the image
    (x1 < W, y1 < H, x2 > 0, y2 > 0) and its bottom centre lies strictly inside `limit_range`.
    alpha = atan2(z, x) + ry - pi/2 of the camera-frame location, wrapped to [-pi, pi).

    Args:
        boxes: [K, 7] radar-frame boxes (yaw wrapped here).
        scores: [K].
        labels: [K] int class indices into `class_names`.
        class_names: the class names.
        calib: dict with 4x4 `P2`, `R0_rect`, `Tr_velo_to_cam`.
        image_shape: (H, W).
        limit_range: [xmin, ymin, zmin, xmax, ymax, zmax] in the radar frame.

    Returns:
        dict of numpy arrays over the kept boxes: name [K'], truncated [K'], occluded [K'] (zeros),
        alpha [K'], bbox [K', 4], dimensions [K', 3] (l, h, w), location [K', 3], rotation_y [K'],
        score [K'] (the same keys as the ground-truth annos).
    """
    b = _to_numpy(boxes, "boxes", (7,)).copy()
    score = _to_numpy(scores, "scores", ())
    label = np.asarray(labels.detach().cpu() if isinstance(labels, torch.Tensor) else labels,
                       dtype=np.int64)
    if not len(b) == len(score) == len(label):
        raise ValueError(f"boxes, scores and labels have different lengths: "
                         f"{len(b)}, {len(score)}, {len(label)}")
    if len(label) and (label.min() < 0 or label.max() >= len(class_names)):
        raise ValueError(f"labels must lie in [0, {len(class_names)}), got [{label.min()}, {label.max()}]")
    height, width = (float(v) for v in image_shape)
    limit = np.asarray(limit_range, dtype=np.float64)
    b[:, 6] = wrap_angle(b[:, 6])

    uv = project_to_image(box_corners_3d(b), calib)[..., :2]  # [K, 8, 2]
    bbox = np.concatenate([uv.min(axis=1), uv.max(axis=1)], axis=1).reshape(-1, 4)
    in_image = (bbox[:, 0] < width) & (bbox[:, 1] < height) & (bbox[:, 2] > 0) & (bbox[:, 3] > 0)
    in_range = np.all((b[:, :3] > limit[:3]) & (b[:, :3] < limit[3:]), axis=1)
    keep = in_image & in_range

    bbox = bbox[keep]
    bbox[:, :2] = np.maximum(bbox[:, :2], 0.0)
    bbox[:, 2:] = np.minimum(bbox[:, 2:], [width, height])
    loc, dims, ry = radar_to_camera_boxes(b[keep], calib)
    alpha = wrap_angle(np.arctan2(loc[:, 2], loc[:, 0]) + ry - math.pi / 2)
    n = int(keep.sum())
    return dict(
        name=np.array([class_names[i] for i in label[keep]], dtype=str),
        truncated=np.zeros(n), occluded=np.zeros(n, dtype=np.int64), alpha=alpha,
        bbox=bbox.reshape(-1, 4), dimensions=dims.reshape(-1, 3), location=loc.reshape(-1, 3),
        rotation_y=ry, score=score[keep])

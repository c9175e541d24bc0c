"""The one implementation of each point operation of the pipelines: the dataset transforms run it on numpy,
the exported package's preprocessing (`deploy/preprocess.py`) on torch, so both give the same values.

Points are [N, C] rows, xyz (radar frame) first. Every function takes a numpy array or a torch tensor and
returns the same kind; torch versions stay traceable by torch.export (no data-dependent Python branching).
Imports numpy and torch only (no mmengine), so that an exported package's runner may use this module.
"""
from typing import Dict, Optional, Sequence, Tuple, Union

import numpy as np
import torch

from .boxes import project_to_image

Array = Union[np.ndarray, torch.Tensor]

# mmdet3d's remove_outside_points keeps points in the image frustum between these depths (metres);
# the authors' FOV crop goes through it (ref §2).
FOV_NEAR_CLIP = 0.001
FOV_FAR_CLIP = 100.0


def finite_rows(points: Array) -> Array:
    """[N] bool: the rows of [N, C] `points` without a NaN or Inf in any column."""
    if isinstance(points, torch.Tensor):
        return torch.isfinite(points).all(dim=1)
    return np.isfinite(points).all(axis=1)


def normalise_columns(points: Array, use_dim: Sequence[int], norm_mean: Optional[Array] = None,
                      norm_std: Optional[Array] = None) -> Array:
    """(points - norm_mean) / norm_std per column (ref §3), then the `use_dim` columns.

    Args:
        points: [N, load_dim].
        use_dim: the column indices kept, after normalisation.
        norm_mean, norm_std: [load_dim] of the points' kind and dtype, or None for no normalisation.

    Returns:
        [N, len(use_dim)], the points' dtype.
    """
    if norm_mean is not None:
        points = (points - norm_mean) / norm_std
    return points[:, list(use_dim)]


def in_range_mask(points: Array, point_cloud_range: Sequence[float]) -> Array:
    """[N] bool: xmin < x < xmax, ymin < y < ymax and zmin < z < zmax (all strict, ref §5).

    The bounds are compared in float64, so float32 points are tested against the range as written.

    Args:
        points: [N, C>=3].
        point_cloud_range: [xmin, ymin, zmin, xmax, ymax, zmax].
    """
    bounds = [float(v) for v in point_cloud_range]
    if isinstance(points, torch.Tensor):
        lo = torch.tensor(bounds[:3], dtype=torch.float64, device=points.device)
        hi = torch.tensor(bounds[3:], dtype=torch.float64, device=points.device)
        xyz = points[:, :3].double()
        return ((xyz > lo) & (xyz < hi)).all(dim=1)
    lo, hi = np.asarray(bounds[:3]), np.asarray(bounds[3:])
    xyz = points[:, :3]
    return np.all((xyz > lo) & (xyz < hi), axis=1)


def _lexicographic_order(keys: Array) -> Array:
    """[N] indices sorting the rows of [N, 3] int64 `keys` lexicographically (stable: ties keep their order)."""
    if isinstance(keys, torch.Tensor):
        order = torch.arange(keys.shape[0], device=keys.device)
        for column in (2, 1, 0):  # stable sorts from the last key column to the first
            order = order[torch.argsort(keys[order, column], stable=True)]
        return order
    return np.lexsort((keys[:, 2], keys[:, 1], keys[:, 0]))


def merge_duplicate_points(points: Array, atol: float) -> Array:
    """Merges points whose xyz round to the same multiple of `atol` by averaging every column (in float64),
    returned in lexicographic order of the rounded (x, y, z), as the authors' torch.unique version (ref §6).

    Args:
        points: [N, C], xyz first.
        atol: the grid in metres (> 0).

    Returns:
        [M, C], the points' dtype, M <= N.
    """
    is_torch = isinstance(points, torch.Tensor)
    xp = torch if is_torch else np
    wide = points.double() if is_torch else points.astype(np.float64)
    keys = xp.round(wide[:, :3] / atol)
    keys = keys.long() if is_torch else keys.astype(np.int64)
    order = _lexicographic_order(keys)
    sorted_keys = keys[order]
    new_group = xp.ones(points.shape[0], dtype=xp.bool)
    if is_torch:
        new_group = new_group.to(points.device)
    new_group[1:] = (sorted_keys[1:] != sorted_keys[:-1]).any(1)
    if is_torch:
        group = torch.cumsum(new_group.long(), 0) - 1  # [N] group of each sorted point
        num_groups = new_group.sum().item()  # an int, or an unbacked SymInt under torch.export
        torch._check(num_groups <= points.shape[0])
        sums = wide.new_zeros((num_groups, points.shape[1]))
        sums.index_add_(0, group, wide[order])
        counts = wide.new_zeros(num_groups)
        counts.index_add_(0, group, torch.ones_like(group, dtype=torch.float64))
        return (sums / counts[:, None]).to(points.dtype)
    group = np.cumsum(new_group) - 1
    num_groups = int(new_group.sum())
    sums = np.zeros((num_groups, points.shape[1]), dtype=np.float64)
    np.add.at(sums, group, wide[order])
    counts = np.bincount(group, minlength=num_groups).astype(np.float64)
    return (sums / counts[:, None]).astype(points.dtype)


def camera_fov_mask(points: np.ndarray, calib: Dict[str, np.ndarray], image_shape: Tuple[int, int],
                    near: float = FOV_NEAR_CLIP, far: float = FOV_FAR_CLIP) -> np.ndarray:
    """Points inside the camera's view frustum (in front of the camera and projecting into the image).

    Args:
        points: [N, C>=3] radar-frame points (numpy; the projection runs in float64).
        calib: 4x4 `P2`, `R0_rect`, `Tr_velo_to_cam`.
        image_shape: (H, W).
        near, far: depth limits of the frustum (metres).

    Returns:
        [N] bool.
    """
    height, width = image_shape
    uvw = project_to_image(points[:, :3].astype(np.float64), calib)
    u, v, w = uvw[:, 0], uvw[:, 1], uvw[:, 2]
    return (w > near) & (w < far) & (u >= 0) & (u <= width) & (v >= 0) & (v <= height)

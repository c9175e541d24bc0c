"""The three ways points reach an encoder, reduced to one packed layout.

Points come as a list of per-frame tensors [N_i, C], as packed points [N, C] with a batch index, or as
mmdet3d's padded voxels [M, P, C] with num_points [M] and coors [M, 4] (batch, z, y, x). All become
`Frames`: packed points, their batch index, each point's position within its frame, the frame sizes and
the longest frame, so that per-frame work (attention) runs batched over padded frames.
"""
from typing import NamedTuple, Optional, Sequence, Tuple

import torch

from rgd3d_plugin.ops.tensor_checks import check_tensor

_PART = "PointGaussianEncoder"
POINT_DTYPES = (torch.float32, torch.float64, torch.float16, torch.bfloat16)
INDEX_DTYPES = (torch.int32, torch.int64)


class Frames(NamedTuple):
    """Packed points of B frames.

    Attributes:
        points: [N, C] point features, xyz first.
        batch_idx: [N] int64 frame of each point.
        batch_size: B.
        pos: [N] int64 position of each point within its frame (frame order preserved).
        counts: [B] int64 points per frame.
        max_len: the largest count (0 when N = 0).
        ragged: False when every frame has max_len points (no padding mask needed).
        in_order: the points are frame 0's, then frame 1's, ... (so equal frames are a plain reshape).
    """
    points: torch.Tensor
    batch_idx: torch.Tensor
    batch_size: int
    pos: torch.Tensor
    counts: torch.Tensor
    max_len: int
    ragged: bool
    in_order: bool = False


def _check_points(points, name: str, shape: tuple, like: Optional[Tuple[str, torch.Tensor]] = None) -> None:
    """Point features: `shape` ends with C = in_channels; any floating dtype (or `like`'s dtype and device)."""
    check_tensor(_PART, name, points, shape, None if like else POINT_DTYPES, like, note="(C = in_channels)")


def from_list(points: Sequence[torch.Tensor], in_channels: int) -> Frames:
    """Packs a list of per-frame tensors; the frame sizes are host ints, so nothing syncs."""
    if not isinstance(points, (list, tuple)):
        raise TypeError(f"{_PART}: points must be a list of per-frame tensors [N_i, C], got {type(points).__name__}")
    if len(points) == 0:
        raise ValueError(f"{_PART}: points: the list of frames is empty (batch size 0)")
    _check_points(points[0], "points[0]", ("N", ("C", in_channels)))
    for i, frame in enumerate(points[1:], 1):
        _check_points(frame, f"points[{i}]", ("N", ("C", in_channels)), like=("points[0]", points[0]))
    lengths = [frame.shape[0] for frame in points]  # ints, or SymInts under torch.export (no specialisation)
    device = points[0].device
    counts = torch.tensor(lengths, dtype=torch.long, device=device)
    total = sum(lengths)
    batch_idx = torch.repeat_interleave(torch.arange(len(points), device=device), counts, output_size=total)
    starts = counts.cumsum(0) - counts
    pos = torch.arange(total, device=device) - starts[batch_idx]
    max_len = max(lengths)
    return Frames(torch.cat(list(points), 0), batch_idx, len(points), pos, counts, max_len,
                  min(lengths) != max_len, in_order=True)


def from_packed(points: torch.Tensor, batch_idx: torch.Tensor, batch_size: Optional[int],
                in_channels: int) -> Frames:
    """Packs points [N, C] with their frame index (any order). Needs one host sync for the frame sizes."""
    _check_points(points, "points", ("N", ("C", in_channels)))
    check_tensor(_PART, "batch_idx", batch_idx, (("N", points.shape[0]),), INDEX_DTYPES, like=("points", points))
    batch_idx = batch_idx.long()
    n = points.shape[0]
    if n > 0:
        lo, hi = torch.stack(torch.aminmax(batch_idx)).tolist()  # one host sync
        if lo < 0 or (batch_size is not None and hi >= int(batch_size)):
            raise ValueError(f"{_PART}: batch_idx must lie in [0, batch_size = {batch_size}), got values in "
                             f"[{lo}, {hi}]")
        batch_size = hi + 1 if batch_size is None else int(batch_size)
    elif batch_size is None:
        batch_size = 1
    counts = torch.zeros(batch_size, dtype=torch.long, device=points.device)
    counts.index_add_(0, batch_idx, torch.ones_like(batch_idx))
    order = torch.argsort(batch_idx, stable=True)
    starts = counts.cumsum(0) - counts
    pos = torch.empty_like(batch_idx)
    pos[order] = torch.arange(n, device=points.device) - starts[batch_idx[order]]
    lo_count, hi_count = torch.stack(torch.aminmax(counts)).tolist()
    return Frames(points, batch_idx, batch_size, pos, counts, hi_count, lo_count != hi_count)


def from_voxels(features: torch.Tensor, num_points: torch.Tensor, coors: torch.Tensor,
                batch_size: Optional[int], in_channels: int) -> Frames:
    """Recovers the real points from mmdet3d's padded voxels [M, P, C] (the first num_points rows of each)."""
    _check_points(features, "features", ("M", "P", ("C", in_channels)))
    voxels, like = ("M", features.shape[0]), ("features", features)
    check_tensor(_PART, "num_points", num_points, (voxels,), INDEX_DTYPES, like=like)
    check_tensor(_PART, "coors", coors, (voxels, 4), INDEX_DTYPES, like=like, note="(batch, z, y, x)")
    valid = torch.arange(features.shape[1], device=features.device) < num_points[:, None]  # [M, P]
    points = features[valid]
    batch_idx = coors[:, 0:1].long().expand(-1, features.shape[1])[valid]
    return from_packed(points, batch_idx, batch_size, in_channels)


def in_canonical_order(frames: Frames) -> Tuple[Frames, torch.Tensor]:
    """The same frames with the points sorted by frame, then by their columns (x, y, z, then the features), and
    the permutation back to the input order.

    A total order on the points' own values, so that what is computed from the sorted points does not depend on
    the order the points came in (mmdet3d's voxel call reorders them), bit for bit. TJ4D frames come out of
    RemoveDuplicatePoints already sorted by (x, y, z).

    Returns:
        (frames sorted, restore [N] int64 with sorted_tensor[restore] in the input order)
    """
    points, n = frames.points, frames.points.shape[0]
    order = torch.arange(n, device=points.device)
    for column in reversed(range(points.shape[1])):  # stable sorts from the last key to the first
        order = order[torch.argsort(points[order, column], stable=True)]
    order = order[torch.argsort(frames.batch_idx[order], stable=True)]
    restore = torch.empty_like(order)
    restore[order] = torch.arange(n, device=order.device)
    batch_idx = frames.batch_idx[order]
    starts = frames.counts.cumsum(0) - frames.counts
    pos = torch.arange(n, device=order.device) - starts[batch_idx]
    return frames._replace(points=points[order], batch_idx=batch_idx, pos=pos, in_order=True), restore

"""The three ways points reach an encoder, reduced to one packed layout.

Points come as a list of per-frame tensors [N_i, C], as packed points [N, C] with a batch index, or as
mmdet3d's padded voxels [M, P, C] with num_points [M] and coors [M, 4] (batch, z, y, x). All become
`Frames`: packed points, their batch index, each point's position within its frame, the frame sizes and
the longest frame, so that per-frame work (attention) runs batched over padded frames.
"""
from typing import List, NamedTuple, Optional, Sequence, Tuple, Union

import torch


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


def _check_points(points: torch.Tensor, name: str, ndim: int, in_channels: int) -> None:
    if not isinstance(points, torch.Tensor):
        raise TypeError(f"{name} must be a Tensor, got {type(points).__name__}")
    if points.dim() != ndim or points.shape[-1] != in_channels:
        shape = "[N, C]" if ndim == 2 else "[M, P, C]"
        raise ValueError(f"{name} must have shape {shape} with C = in_channels = {in_channels}, "
                         f"got {list(points.shape)}")
    if points.dtype not in (torch.float32, torch.float64, torch.float16, torch.bfloat16):
        raise TypeError(f"{name} must be a floating-point tensor, got {points.dtype}")


def _check_index(index: torch.Tensor, name: str, length: int, device: torch.device) -> None:
    if not isinstance(index, torch.Tensor):
        raise TypeError(f"{name} must be a Tensor, got {type(index).__name__}")
    if index.shape[0] != length:
        raise ValueError(f"{name} must have {length} rows, got shape {list(index.shape)}")
    if index.dtype not in (torch.int32, torch.int64):
        raise TypeError(f"{name} must be an integer tensor, got {index.dtype}")
    if index.device != device:
        raise ValueError(f"{name} is on {index.device} but the points are on {device}")


def from_list(points: Sequence[torch.Tensor], in_channels: int) -> Frames:
    """Packs a list of per-frame tensors; the frame sizes are host ints, so nothing syncs."""
    if len(points) == 0:
        raise ValueError("points: the list of frames is empty (batch size 0)")
    for i, frame in enumerate(points):
        _check_points(frame, f"points[{i}]", 2, in_channels)
        if frame.device != points[0].device or frame.dtype != points[0].dtype:
            raise ValueError(f"points[{i}] is {frame.dtype} on {frame.device}, but points[0] is "
                             f"{points[0].dtype} on {points[0].device}")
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
    _check_points(points, "points", 2, in_channels)
    _check_index(batch_idx, "batch_idx", points.shape[0], points.device)
    batch_idx = batch_idx.long()
    n = points.shape[0]
    if n > 0:
        lo, hi = torch.stack(torch.aminmax(batch_idx)).tolist()  # one host sync
        if lo < 0 or (batch_size is not None and hi >= int(batch_size)):
            raise ValueError(f"batch_idx must lie in [0, batch_size = {batch_size}), got values in [{lo}, {hi}]")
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
    _check_points(features, "features", 3, in_channels)
    _check_index(num_points, "num_points", features.shape[0], features.device)
    _check_index(coors, "coors", features.shape[0], features.device)
    if coors.dim() != 2 or coors.shape[1] != 4:
        raise ValueError(f"coors must have shape [M, 4] (batch, z, y, x), got {list(coors.shape)}")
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


def batch_size_from_args(args: tuple, kwargs: dict) -> Optional[int]:
    """mmdet3d passes (img_feats, batch_input_metas) after the voxels; the metas list gives B with no sync."""
    metas: Union[List, None] = kwargs.get("batch_input_metas", kwargs.get("img_metas"))
    if metas is None and len(args) >= 2 and isinstance(args[1], (list, tuple)):
        metas = args[1]
    return len(metas) if metas is not None else None

"""Hard voxelization of the pillar baseline (mmcv's `Voxelization` semantics), vectorised PyTorch."""
from typing import Sequence, Tuple, Union

import torch
from torch import nn

from rgd3d_plugin.models.layers import require_default
from rgd3d_plugin.registry import MODELS


def hard_voxelize(points: torch.Tensor, voxel_size: torch.Tensor, range_min: torch.Tensor, grid: Sequence[int],
                  max_num_points: int, max_voxels: int) -> Tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Groups points into voxels exactly as mmcv's sequential hard voxelization does.

    A point's voxel is floor((p − range_min) / voxel_size); points outside [0, grid) on any axis are dropped.
    Voxels are numbered in the order their first point appears; a voxel that would be number max_voxels or
    later is dropped with its points; each voxel keeps its first max_num_points points, in input order.

    Args:
        points: [N, C], xyz first.
        voxel_size: [3] (vx, vy, vz) in the points' dtype.
        range_min: [3] (xmin, ymin, zmin) in the points' dtype.
        grid: (nx, ny, nz) voxel counts.
        max_num_points: P, points kept per voxel.
        max_voxels: voxels kept.

    Returns:
        voxels [M, P, C] (zero-padded), coors [M, 3] int32 (z, y, x), num_points [M] int32.
    """
    nx, ny, nz = grid
    cells = torch.floor((points[:, :3] - range_min) / voxel_size).long()  # [N, 3] (x, y, z)
    inside = ((cells >= 0) & (cells < torch.tensor(grid, device=points.device))).all(dim=1)
    kept = inside.nonzero().squeeze(1)  # input order
    cells = cells[kept]
    linear = (cells[:, 2] * ny + cells[:, 1]) * nx + cells[:, 0]
    unique, inverse = torch.unique(linear, return_inverse=True)
    first = torch.full_like(unique, kept.numel()).scatter_reduce_(
        0, inverse, torch.arange(kept.numel(), device=points.device), "amin")
    rank = torch.empty_like(first)
    rank[torch.argsort(first)] = torch.arange(first.numel(), device=points.device)  # first-appearance order
    voxel_of_point = rank[inverse]
    # Slot of each point within its voxel, in input order: a stable sort by voxel keeps input order.
    order = torch.argsort(voxel_of_point, stable=True)
    # A count per voxel (bincount's length would be data-dependent, which torch.export cannot relate).
    counts = torch.zeros_like(first).index_add_(0, voxel_of_point, torch.ones_like(voxel_of_point))
    starts = counts.cumsum(0) - counts
    slot = torch.empty_like(voxel_of_point)
    slot[order] = torch.arange(order.numel(), device=points.device) - starts[voxel_of_point[order]]
    num_voxels = min(first.numel(), max_voxels)
    take = (voxel_of_point < num_voxels) & (slot < max_num_points)
    voxels = points.new_zeros(num_voxels, max_num_points, points.shape[1])
    voxels[voxel_of_point[take], slot[take]] = points[kept[take]]
    by_rank = torch.argsort(rank)[:num_voxels]  # unique index of voxel r
    cell_of_voxel = unique[by_rank]
    coors = torch.stack([cell_of_voxel // (nx * ny), (cell_of_voxel // nx) % ny, cell_of_voxel % nx], dim=1)
    num_points = counts[:num_voxels].clamp_max(max_num_points)
    return voxels, coors.int(), num_points.int()


@MODELS.register_module()
class Voxelization(nn.Module):
    """mmcv's hard `Voxelization(voxel_size, point_cloud_range, max_num_points, max_voxels)`.

    Args:
        voxel_size: (vx, vy, vz) metres.
        point_cloud_range: [xmin, ymin, zmin, xmax, ymax, zmax]; the grid is round((max − min) / size).
        max_num_points: points kept per voxel (> 0; dynamic voxelization is not provided).
        max_voxels: an int, or (train, test) chosen by `self.training`.
        deterministic: only True: the grouping above is deterministic (mmcv's faster non-deterministic
            variant is not provided).
        grid_shape: mmdet3d's alternative to voxel_size; only empty (give voxel_size).
    """

    def __init__(self, voxel_size: Sequence[float], point_cloud_range: Sequence[float], max_num_points: int,
                 max_voxels: Union[int, Sequence[int]] = 20000, deterministic: bool = True,
                 grid_shape: Sequence[int] = ()):
        super().__init__()
        require_default("Voxelization", "deterministic", deterministic, True)
        require_default("Voxelization", "grid_shape", grid_shape, (), "give voxel_size instead")
        if len(voxel_size) != 3 or len(point_cloud_range) != 6:
            raise ValueError(f"voxel_size needs 3 values and point_cloud_range 6, got {list(voxel_size)}, "
                             f"{list(point_cloud_range)}")
        if min(voxel_size) <= 0:
            raise ValueError(f"voxel_size must be > 0, got {list(voxel_size)}")
        if not isinstance(max_num_points, int) or max_num_points <= 0:
            raise ValueError(f"max_num_points must be a positive int (dynamic voxelization is not supported), "
                             f"got {max_num_points!r}")
        pair = (max_voxels, max_voxels) if isinstance(max_voxels, int) else tuple(max_voxels)
        if len(pair) != 2 or any(not isinstance(v, int) or v <= 0 for v in pair):
            raise ValueError(f"max_voxels must be a positive int or a (train, test) pair, got {max_voxels!r}")
        self.voxel_size = [float(v) for v in voxel_size]
        self.point_cloud_range = [float(v) for v in point_cloud_range]
        self.max_num_points = max_num_points
        self.max_voxels = pair
        size = torch.tensor(self.voxel_size, dtype=torch.float32)
        extent = torch.tensor(self.point_cloud_range[3:]) - torch.tensor(self.point_cloud_range[:3])
        self.grid_size = [int(v) for v in torch.round(extent / size).long()]

    def forward(self, points: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Voxelizes one frame.

        Args:
            points: [N, C] float, xyz first.

        Returns:
            voxels [M, P, C], coors [M, 3] int32 (z, y, x), num_points [M] int32; voxels in the order of
            their first point.
        """
        if not isinstance(points, torch.Tensor) or points.dim() != 2 or points.shape[1] < 3:
            raise ValueError(f"points must be a Tensor [N, C >= 3], got "
                             f"{list(points.shape) if isinstance(points, torch.Tensor) else type(points).__name__}")
        if not points.is_floating_point():
            raise TypeError(f"points must be floating point, got {points.dtype}")
        max_voxels = self.max_voxels[0] if self.training else self.max_voxels[1]
        size = torch.tensor(self.voxel_size, dtype=points.dtype, device=points.device)
        range_min = torch.tensor(self.point_cloud_range[:3], dtype=points.dtype, device=points.device)
        return hard_voxelize(points, size, range_min, self.grid_size, self.max_num_points, max_voxels)

    def extra_repr(self) -> str:
        return (f"voxel_size={self.voxel_size}, point_cloud_range={self.point_cloud_range}, "
                f"max_num_points={self.max_num_points}, max_voxels={self.max_voxels}")

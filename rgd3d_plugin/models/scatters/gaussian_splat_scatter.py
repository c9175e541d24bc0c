"""GaussianSplatScatter: the encoder's Gaussians → a [B, C, H, W] BEV map, by `ops.bev_gaussian_splat`."""
from typing import Optional, Sequence, Union

import torch
from torch import nn

from rgd3d_plugin.models.layers import resolve_point_cloud_range
from rgd3d_plugin.ops import bev_gaussian_splat
from rgd3d_plugin.registry import MODELS
from rgd3d_plugin.structures import Gaussians

from ._batch_size import resolve_batch_size


@MODELS.register_module()
class GaussianSplatScatter(nn.Module):
    """Drop-in replacement of PointPillarsScatter for PointGaussianEncoder.

    Args:
        in_channels: C, feature channels of the Gaussians.
        output_shape: (H, W) = (y cells, x cells), as PointPillarsScatter.
        point_cloud_range: [xmin, ymin, zmin, xmax, ymax, zmax]; the BEV covers (xmin, ymin)–(xmax, ymax).
            `pc_range` is an alias.
        eps2d: pixel² dilation of the 2D covariance (authors 0.3).
        alpha_min, alpha_max, t_min: compositing thresholds (authors 1/255, 0.99, 1e-4).
        backend: splat backend ('auto', 'cpu', 'cuda', 'torch').
        check_values: let the splat check its inputs' values (one pass; a host sync on CUDA). Off by default:
            PointGaussianEncoder's outputs are valid by construction (sigmoid scales, unit quaternions).
    """

    def __init__(self, in_channels: int, output_shape: Sequence[int],
                 point_cloud_range: Optional[Sequence[float]] = None, eps2d: float = 0.3, alpha_min: float = 1 / 255,
                 alpha_max: float = 0.99, t_min: float = 1e-4, backend: str = "auto", check_values: bool = False,
                 pc_range: Optional[Sequence[float]] = None):
        super().__init__()
        pcr = resolve_point_cloud_range(point_cloud_range, pc_range)
        if len(output_shape) != 2:
            raise ValueError(f"output_shape must be (H, W), got {list(output_shape)}")
        self.in_channels = in_channels
        self.output_shape = (int(output_shape[0]), int(output_shape[1]))
        self.point_cloud_range = pcr
        self.bev_range = (pcr[0], pcr[1], pcr[3], pcr[4])
        self.splat_kwargs = dict(eps2d=eps2d, alpha_min=alpha_min, alpha_max=alpha_max, t_min=t_min,
                                 backend=backend, check_values=check_values)

    def forward(self, gaussians: Gaussians, coors: Optional[torch.Tensor] = None,
                batch_size: Union[int, torch.Tensor, None] = None) -> torch.Tensor:
        """Splats the Gaussians.

        Args:
            gaussians: the encoder's output (its batch_idx says which frame each Gaussian belongs to).
            coors: ignored (mmdet3d passes the voxel coordinates).
            batch_size: B as an int (no host sync), a 0-dim tensor (mmdet3d; one sync) or None
                (gaussians.batch_size).

        Returns:
            [B, C, H, W] BEV features, rows = y, columns = x.
        """
        if not isinstance(gaussians, Gaussians):
            raise TypeError(f"gaussians must be rgd3d_plugin.structures.Gaussians, got {type(gaussians).__name__}")
        if gaussians.features.dim() != 2 or gaussians.features.shape[1] != self.in_channels:
            raise ValueError(f"gaussians.features must be [N, in_channels = {self.in_channels}], "
                             f"got {list(gaussians.features.shape)}")
        batch = resolve_batch_size(batch_size, gaussians.batch_size)
        return bev_gaussian_splat(gaussians.means, gaussians.scales, gaussians.rotations, gaussians.opacities,
                                  gaussians.features, gaussians.batch_idx, batch, self.bev_range, self.output_shape,
                                  **self.splat_kwargs)

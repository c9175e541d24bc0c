"""PillarFeatureNet of the CenterPoint-Pillar baseline, with mmdet3d's constructor vocabulary and semantics."""
from typing import Optional, Sequence

import torch
import torch.nn.functional as F
from torch import nn

from rgd3d_plugin.models.layers import build_norm_layer
from rgd3d_plugin.registry import MODELS

_BN1D = dict(type="BN1d", eps=1e-3, momentum=0.01)
_MODES = ("max", "avg")


class PFNLayer(nn.Module):
    """Linear (no bias) → BN1d → ReLU → max (or mean) over the P slots of each pillar.

    As in mmdet3d, the statistics of the BN and the max include the zero-padded slots. A non-last layer
    halves its width and concatenates the pooled vector to every slot.

    Args:
        in_channels: input channels.
        out_channels: output channels (halved inside a non-last layer).
        norm_cfg: 1D normalisation config.
        last_layer: pool to [M, 1, out_channels] instead of concatenating.
        mode: 'max' or 'avg' (sum over slots / num_points).
    """

    def __init__(self, in_channels: int, out_channels: int, norm_cfg: Optional[dict] = _BN1D,
                 last_layer: bool = False, mode: str = "max"):
        super().__init__()
        if mode not in _MODES:
            raise ValueError(f"mode must be one of {_MODES}, got {mode!r}")
        self.last_layer = last_layer
        self.mode = mode
        units = out_channels if last_layer else out_channels // 2
        self.linear = nn.Linear(in_channels, units, bias=False)
        self.norm = build_norm_layer(norm_cfg, units, dim=1)

    def forward(self, inputs: torch.Tensor, num_points: torch.Tensor) -> torch.Tensor:
        """Args: inputs [M, P, C_in]; num_points [M]. Returns [M, 1, units] (last) or [M, P, 2 · units]."""
        x = self.linear(inputs)
        x = F.relu(self.norm(x.transpose(1, 2)).transpose(1, 2))
        if self.mode == "max":
            pooled = x.max(dim=1, keepdim=True).values
        else:
            pooled = x.sum(dim=1, keepdim=True) / num_points.to(x.dtype).view(-1, 1, 1)
        if self.last_layer:
            return pooled
        return torch.cat([x, pooled.expand_as(x)], dim=2)


@MODELS.register_module()
class PillarFeatureNet(nn.Module):
    """Decorates each pillar's points and encodes them with PFN layers (mmdet3d semantics).

    Decorations, in order: the raw features; with_cluster_center: xyz − mean xyz of the pillar;
    with_voxel_center: xyz − the pillar centre (coors (batch, z, y, x)); with_distance: ‖xyz‖. Padded slots
    are zeroed. With legacy=True (mmdet3d's default) the voxel-centre offset also overwrites the raw xyz
    columns (and hence the distance), as mmdet3d's in-place update does; the caller's tensor is left intact.

    Args:
        in_channels: raw features per point.
        feat_channels: widths of the PFN layers.
        with_distance, with_cluster_center, with_voxel_center: decorations.
        voxel_size: (vx, vy, vz) metres.
        point_cloud_range: [xmin, ymin, zmin, xmax, ymax, zmax].
        norm_cfg: 1D normalisation config.
        mode: 'max' or 'avg' pooling.
        legacy: mmdet3d's legacy decoration (see above).
    """

    def __init__(self, in_channels: int = 4, feat_channels: Sequence[int] = (64,), with_distance: bool = False,
                 with_cluster_center: bool = True, with_voxel_center: bool = True,
                 voxel_size: Sequence[float] = (0.2, 0.2, 4),
                 point_cloud_range: Sequence[float] = (0, -40, -3, 70.4, 40, 1),
                 norm_cfg: Optional[dict] = _BN1D, mode: str = "max", legacy: bool = True):
        super().__init__()
        if len(feat_channels) == 0:
            raise ValueError("feat_channels must name at least one PFN layer")
        if len(voxel_size) != 3 or len(point_cloud_range) != 6:
            raise ValueError(f"voxel_size needs 3 values and point_cloud_range 6, got {list(voxel_size)}, "
                             f"{list(point_cloud_range)}")
        self.in_channels = in_channels
        self.with_distance = with_distance
        self.with_cluster_center = with_cluster_center
        self.with_voxel_center = with_voxel_center
        self.legacy = legacy
        decorated = in_channels + 3 * with_cluster_center + 3 * with_voxel_center + with_distance
        widths = [decorated] + list(feat_channels)
        self.pfn_layers = nn.ModuleList(
            PFNLayer(widths[i], widths[i + 1], norm_cfg=norm_cfg, last_layer=i == len(widths) - 2, mode=mode)
            for i in range(len(widths) - 1))
        # Centre of pillar (0, 0, 0), and the pillar size, per axis (x, y, z).
        self.register_buffer("voxel_size", torch.tensor(voxel_size, dtype=torch.float32), persistent=False)
        self.register_buffer("center_offset", torch.tensor(voxel_size, dtype=torch.float32) / 2
                             + torch.tensor(point_cloud_range[:3], dtype=torch.float32), persistent=False)

    def forward(self, features: torch.Tensor, num_points: torch.Tensor, coors: torch.Tensor, *args,
                **kwargs) -> torch.Tensor:
        """Encodes the pillars.

        Args:
            features: [M, P, C] padded points of each pillar.
            num_points: [M] points per pillar (>= 1).
            coors: [M, 4] (batch, z, y, x) pillar indices.
            *args, **kwargs: ignored (mmdet3d passes img_feats, batch_input_metas).

        Returns:
            [M, feat_channels[-1]] pillar features.
        """
        if features.dim() != 3 or features.shape[2] != self.in_channels:
            raise ValueError(f"features must have shape [M, P, in_channels = {self.in_channels}], "
                             f"got {list(features.shape)}")
        if num_points.shape != features.shape[:1] or coors.shape != (features.shape[0], 4):
            raise ValueError(f"num_points must be [M] and coors [M, 4] (batch, z, y, x) with M = {features.shape[0]}, "
                             f"got {list(num_points.shape)} and {list(coors.shape)}")
        xyz = features[:, :, :3]
        parts = [features]
        if self.with_cluster_center:
            mean = xyz.sum(dim=1, keepdim=True) / num_points.to(features.dtype).view(-1, 1, 1)
            parts.append(xyz - mean)
        if self.with_voxel_center:
            # coors are (batch, z, y, x): flip to (x, y, z).
            centers = coors[:, [3, 2, 1]].to(features.dtype) * self.voxel_size.to(features.dtype) \
                + self.center_offset.to(features.dtype)
            f_center = xyz - centers[:, None, :]
            parts.append(f_center)
            if self.legacy:
                xyz = f_center
                parts[0] = torch.cat([f_center, features[:, :, 3:]], dim=2)
        if self.with_distance:
            parts.append(torch.linalg.vector_norm(xyz, dim=2, keepdim=True))
        x = torch.cat(parts, dim=2)
        slots = torch.arange(features.shape[1], device=features.device)
        x = x * (slots[None, :] < num_points[:, None]).to(x.dtype)[:, :, None]
        for layer in self.pfn_layers:
            x = layer(x, num_points)
        return x.squeeze(1)

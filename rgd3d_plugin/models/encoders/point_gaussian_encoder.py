"""PointGaussianEncoder: radar points → one 3D Gaussian per point (paper §"Point Gaussian Encoder")."""
from types import MappingProxyType
from typing import Mapping, Optional, Sequence, Union

import torch
from torch import nn

from rgd3d_plugin.models.layers import resolve_point_cloud_range
from rgd3d_plugin.registry import MODELS
from rgd3d_plugin.structures import Gaussians

from . import frames as frame_layout
from .gaussian_attributes import GaussianAttributes
from .global_aggregation import GlobalFeatureAggregation
from .local_aggregation import LocalFeatureAggregation

# The authors' values (ref §9, §11), the same for VoD and TJ4D.
AUTHORS_LFA_CFG = MappingProxyType(dict(radius=0.32, reduce="mean"))
AUTHORS_GAUSSIAN_CFG = MappingProxyType(dict(max_offset=0.0, max_scale=1.0, pred_opacities=False))


@MODELS.register_module()
class PointGaussianEncoder(nn.Module):
    """LFA + GFA + attribute prediction; the drop-in replacement of PillarFeatureNet.

    The paper's ablations are configs: Table 4 (b) `lfa_cfg=None, gfa_cfg=None`, (c) `gfa_cfg=None`,
    (d) `lfa_cfg=None`, (e) both; Table 3 (a) `gaussian_cfg=dict(max_offset=m, pred_opacities=True)` with
    m > 0, (b) `pred_opacities=True`, (c) the default.

    Args:
        in_channels: C, features per point, xyz first (VoD 7, TJ4D 8).
        out_channels: D, feature channels of each Gaussian (authors 64; any D works).
        point_cloud_range: [xmin, ymin, zmin, xmax, ymax, zmax], optional. The encoder does not crop: this
            and `output_shape` are the authors' vocabulary (their encoder splatted itself), and
            RadarGaussianDet3D checks that they agree with its scatter's. `pc_range` is the authors' alias.
        lfa_cfg: LocalFeatureAggregation kwargs (radius, reduce, backend) or None to disable LFA.
        gfa_cfg: True (the authors' block), a dict of GlobalFeatureAggregation kwargs, or None/False.
        gaussian_cfg: GaussianAttributes kwargs (max_offset, max_scale, pred_opacities).
        output_shape: the BEV (H, W) of the authors' encoder, optional (see point_cloud_range).
        pc_range: alias of point_cloud_range.
    """

    def __init__(self, in_channels: int, out_channels: int = 64, point_cloud_range: Optional[Sequence[float]] = None,
                 lfa_cfg: Optional[Mapping] = AUTHORS_LFA_CFG, gfa_cfg: Union[bool, Mapping, None] = True,
                 gaussian_cfg: Optional[Mapping] = AUTHORS_GAUSSIAN_CFG,
                 output_shape: Optional[Sequence[int]] = None, pc_range: Optional[Sequence[float]] = None):
        super().__init__()
        if not isinstance(in_channels, int) or in_channels < 3:
            raise ValueError(f"in_channels must be an int >= 3 (xyz first), got {in_channels!r}")
        self.in_channels = in_channels
        self.out_channels = out_channels
        self.point_cloud_range = resolve_point_cloud_range(point_cloud_range, pc_range, required=False)
        self.output_shape = None if output_shape is None else [int(v) for v in output_shape]
        self.lfa = None if lfa_cfg is None else LocalFeatureAggregation(in_channels, out_channels, **dict(lfa_cfg))
        if gfa_cfg is True:
            gfa_cfg = {}
        self.gfa = None if gfa_cfg in (None, False) else GlobalFeatureAggregation(in_channels, out_channels,
                                                                                  **dict(gfa_cfg))
        descriptor = 3 + in_channels + out_channels * ((self.lfa is not None) + (self.gfa is not None))
        self.attributes = GaussianAttributes(descriptor, out_channels, **dict(gaussian_cfg or {}))

    def init_weights(self) -> None:
        """Re-applies the authors' zero offset rows (after any generic initialisation of the detector)."""
        self.attributes.init_weights()

    def forward(self, features: Optional[torch.Tensor] = None, num_points: Optional[torch.Tensor] = None,
                coors: Optional[torch.Tensor] = None, img_feats: object = None,
                batch_input_metas: Optional[Sequence[dict]] = None, *,
                points: Optional[Sequence[torch.Tensor]] = None) -> Gaussians:
        """Encodes a batch of frames, given in one of the two call forms (both through the module call, so that
        forward hooks, e.g. the stage timer's, see either); both lay the frames out and run `encode`.

        Call forms:
            encoder(features [M, P, C], num_points [M], coors [M, 4], img_feats, batch_input_metas): mmdet3d's
                voxel-encoder call (MVXTwoStageDetector passes all five, VoxelNet and RadarGaussianDet3D with
                voxels the first three); coors in (batch, z, y, x), the first num_points rows of each voxel are the
                points, img_feats is ignored. B is len(batch_input_metas) when given, else max(batch) + 1.
            encoder(points=[points_0 [N_0, C], ...]): one tensor per frame (RadarGaussianDet3D without voxels);
                laying them out needs no host sync.

        Returns:
            Gaussians with N = all points of the batch (means [N, 3], scales [N, 3], rotations [N, 4],
            opacities [N], features [N, D], batch_idx [N], batch_size B).
        """
        if points is not None:
            if any(arg is not None for arg in (features, num_points, coors, batch_input_metas)):
                raise TypeError("PointGaussianEncoder: give either points=[...] (one tensor per frame) or the voxel "
                                "call (features, num_points, coors, ...), not both")
            return self.encode(frame_layout.from_list(points, self.in_channels))
        if features is None or num_points is None or coors is None:
            raise TypeError("PointGaussianEncoder: the voxel call needs features [M, P, C], num_points [M] and "
                            "coors [M, 4] (per-frame points go in as encoder(points=[...]))")
        batch_size = None if batch_input_metas is None else len(batch_input_metas)
        return self.encode(frame_layout.from_voxels(features, num_points, coors, batch_size, self.in_channels))

    def encode(self, frames: frame_layout.Frames) -> Gaussians:
        """Encodes frames laid out by `rgd3d_plugin.models.encoders.frames` (`from_list`, `from_voxels`, or
        `from_packed(points [N, C], batch_idx [N], B, C)` for packed points of frames in any order).

        Returns:
            Gaussians of the points of `frames`, in their order (see `forward`).
        """
        # In a fixed order within each frame, so that every Gaussian is the same, bit for bit, whatever order the
        # points come in (the voxel call reorders them); the Gaussians are returned in the input order.
        frames, restore = frame_layout.in_canonical_order(frames)
        xyz, feats = frames.points[:, :3], frames.points
        aggregated = []
        if self.lfa is not None:
            aggregated.append(self.lfa(xyz, feats, frames.batch_idx))
        if self.gfa is not None:
            aggregated.append(self.gfa(feats, frames))
        attributes = self.attributes(xyz, feats, aggregated)
        means, scales, rotations, opacities, features = (t[restore] for t in attributes)
        return Gaussians(means, scales, rotations, opacities, features, frames.batch_idx[restore], frames.batch_size)

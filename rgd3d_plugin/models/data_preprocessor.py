"""Moves a collated batch to the model's device and, for pillar encoders, voxelises the points."""
from typing import Optional, Sequence

import torch
from mmengine.model import BaseDataPreprocessor
from torch.nn import functional as F

from rgd3d_plugin.models.layers import require_default
from rgd3d_plugin.registry import MODELS

from .voxelization import Voxelization

# mmdet3d's options for images, segmentation masks and box types: accepted at mmdet3d's defaults, which leave
# a points-only batch untouched.
_IMAGE_DEFAULTS = dict(mean=None, std=None, pad_size_divisor=1, pad_value=0, pad_mask=False, mask_pad_value=0,
                       pad_seg=False, seg_pad_value=255, bgr_to_rgb=False, rgb_to_bgr=False, batch_augments=None)


@MODELS.register_module()
class Det3DDataPreprocessor(BaseDataPreprocessor):
    """Batch preparation for the radar detectors (docs/architecture.md, "Dataset -> model").

    Input: `dict(inputs=dict(points=[Tensor[N_i, C], ...]), data_samples=[Det3DDataSample, ...])`.
    Output: the same with the points on the device and, when `voxel=True`, `inputs['voxels'] =
    dict(voxels [M, P, C], num_points [M], coors [M, 4] as (batch, z, y, x))`.

    mmdet3d's other arguments (`batch_first`, `max_voxels`, the image options `mean`, `std`, `pad_*`,
    `bgr_to_rgb`, `rgb_to_bgr`, `boxtype2tensor`, `batch_augments`) are accepted at mmdet3d's defaults and
    refused otherwise.

    Args:
        voxel: hard-voxelise the points (for PillarFeatureNet).
        voxel_type: only 'hard'.
        voxel_layer: the arguments of `Voxelization` (voxel_size, point_cloud_range, max_num_points,
            max_voxels, deterministic); checked whenever given, used with `voxel=True`.
        batch_first: only True (mmdet3d reads it for 'minkunet' voxels).
        max_voxels: only None (mmdet3d reads it for 'minkunet' voxels; the hard voxel cap is
            voxel_layer.max_voxels).
        non_blocking: non-blocking host-to-device copies.
    """

    def __init__(self, voxel: bool = False, voxel_type: str = "hard", voxel_layer: Optional[dict] = None,
                 batch_first: bool = True, max_voxels: Optional[int] = None, mean: Optional[Sequence] = None,
                 std: Optional[Sequence] = None, pad_size_divisor: int = 1, pad_value: float = 0,
                 pad_mask: bool = False, mask_pad_value: int = 0, pad_seg: bool = False, seg_pad_value: int = 255,
                 bgr_to_rgb: bool = False, rgb_to_bgr: bool = False, boxtype2tensor: bool = True,
                 non_blocking: bool = False, batch_augments: Optional[list] = None) -> None:
        super().__init__(non_blocking=non_blocking)
        given = dict(mean=mean, std=std, pad_size_divisor=pad_size_divisor, pad_value=pad_value, pad_mask=pad_mask,
                     mask_pad_value=mask_pad_value, pad_seg=pad_seg, seg_pad_value=seg_pad_value,
                     bgr_to_rgb=bgr_to_rgb, rgb_to_bgr=rgb_to_bgr, batch_augments=batch_augments)
        for name, default in _IMAGE_DEFAULTS.items():
            require_default("Det3DDataPreprocessor", name, given[name], default, "this preprocessor handles no images")
        require_default("Det3DDataPreprocessor", "boxtype2tensor", boxtype2tensor, True,
                        "the data samples' boxes are left as the pipeline packs them")
        require_default("Det3DDataPreprocessor", "voxel_type", voxel_type, "hard")
        require_default("Det3DDataPreprocessor", "batch_first", batch_first, True)
        require_default("Det3DDataPreprocessor", "max_voxels", max_voxels, None,
                        "the hard voxelization cap is voxel_layer.max_voxels")
        if voxel and not voxel_layer:
            raise ValueError("voxel=True needs voxel_layer=dict(voxel_size, point_cloud_range, max_num_points, "
                             "max_voxels)")
        if voxel_layer is not None and "type" in voxel_layer:
            raise ValueError(f"voxel_layer holds Voxelization's arguments, not a type; remove "
                             f"type={voxel_layer['type']!r}")
        self.voxel = voxel
        self.voxel_layer = None if voxel_layer is None else Voxelization(**voxel_layer)

    def forward(self, data: dict, training: bool = False) -> dict:
        """Args: data: the collated batch; training: unused (the voxel layer follows the module's mode).
        Returns dict(inputs, data_samples)."""
        if not isinstance(data, dict) or "inputs" not in data:
            raise TypeError("data must be a dict with 'inputs' (and 'data_samples')")
        data = self.cast_data(data)
        inputs = dict(data["inputs"])
        points = inputs.get("points")
        if not isinstance(points, (list, tuple)):
            raise TypeError(f"inputs['points'] must be a list of [N_i, C] tensors, got {type(points).__name__}")
        for i, p in enumerate(points):
            if not isinstance(p, torch.Tensor) or p.dim() != 2 or not p.is_floating_point():
                raise ValueError(f"inputs['points'][{i}] must be a float Tensor [N, C], got "
                                 f"{getattr(p, 'dtype', type(p))} {tuple(getattr(p, 'shape', ()))}")
        inputs["points"] = list(points)
        if self.voxel:
            inputs["voxels"] = self.voxelize(inputs["points"])
        return dict(inputs=inputs, data_samples=data.get("data_samples"))

    @torch.no_grad()
    def voxelize(self, points: list) -> dict:
        """Hard voxelisation frame by frame; coors get the frame index prepended: (batch, z, y, x)."""
        voxels, coors, num_points = [], [], []
        for i, p in enumerate(points):
            v, c, n = self.voxel_layer(p)
            voxels.append(v)
            coors.append(F.pad(c, (1, 0), value=i))
            num_points.append(n)
        return dict(voxels=torch.cat(voxels), coors=torch.cat(coors), num_points=torch.cat(num_points))

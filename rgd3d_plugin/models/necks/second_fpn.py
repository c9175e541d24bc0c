"""SECOND-FPN neck: bring every backbone stage to one stride and concatenate (mmdet3d vocabulary)."""
from typing import List, Mapping, Optional, Sequence, Union

import torch
from mmengine.model import BaseModule
from torch import nn

from rgd3d_plugin.models.layers import (
    BEV_NORM_CFG,
    NO_BIAS_CONV_CFG,
    NO_BIAS_UPSAMPLE_CFG,
    build_conv_layer,
    build_norm_layer,
    build_upsample_layer,
)
from rgd3d_plugin.registry import MODELS


@MODELS.register_module()
class SECONDFPN(BaseModule):
    """Each level: ConvTranspose2d(kernel = stride = s) for s >= 1 (a strided conv for s < 1, or for s == 1
    with `use_conv_for_no_stride`), then BN-ReLU; the levels are concatenated on channels.

    Args:
        in_channels: channels of each backbone stage.
        out_channels: channels of each upsampled level.
        upsample_strides: upsampling factor of each level (ref §13: [1, 2, 4]).
        norm_cfg: a batch-norm config (default BN, eps 1e-3, momentum 0.01).
        upsample_cfg: `dict(type='deconv', bias=...)` of the transposed convs (default no bias).
        conv_cfg: `dict(type='Conv2d', bias=...)` of the strided convs (default no bias).
        use_conv_for_no_stride: use a 1x1 conv instead of a deconv where the stride is 1.
        init_cfg: mmengine init config; mmdet3d's default (Kaiming on the deconvs) when None.
    """

    def __init__(self, in_channels: Sequence[int] = (128, 128, 256), out_channels: Sequence[int] = (256, 256, 256),
                 upsample_strides: Sequence[float] = (1, 2, 4), norm_cfg: Optional[Mapping] = BEV_NORM_CFG,
                 upsample_cfg: Optional[Mapping] = NO_BIAS_UPSAMPLE_CFG,
                 conv_cfg: Optional[Mapping] = NO_BIAS_CONV_CFG, use_conv_for_no_stride: bool = False,
                 init_cfg: Union[dict, list, None] = None) -> None:
        if init_cfg is None:
            # mmdet3d's default; the Constant entry names a layer type this plugin never builds.
            init_cfg = [dict(type="Kaiming", layer="ConvTranspose2d"),
                        dict(type="Constant", layer="NaiveSyncBatchNorm2d", val=1.0)]
        super().__init__(init_cfg=init_cfg)
        if not len(in_channels) == len(out_channels) == len(upsample_strides):
            raise ValueError(f"in_channels, out_channels and upsample_strides must have the same length, got "
                             f"{len(in_channels)}, {len(out_channels)} and {len(upsample_strides)}")
        self.in_channels = list(in_channels)
        deblocks = []
        for c_in, c_out, stride in zip(in_channels, out_channels, upsample_strides):
            if stride > 1 or (stride == 1 and not use_conv_for_no_stride):
                s = int(stride)
                if s != stride:
                    raise ValueError(f"upsample_strides above 1 must be integers, got {stride}")
                up = build_upsample_layer(upsample_cfg, c_in, c_out, s, stride=s)
            elif stride > 0:
                s = int(round(1 / stride))
                up = build_conv_layer(conv_cfg, c_in, c_out, s, stride=s)
            else:
                raise ValueError(f"upsample_strides must be positive, got {stride}")
            deblocks.append(nn.Sequential(up, build_norm_layer(norm_cfg, c_out, dim=2), nn.ReLU(inplace=True)))
        self.deblocks = nn.ModuleList(deblocks)

    def forward(self, x: Sequence[torch.Tensor]) -> List[torch.Tensor]:
        """Args: x: one [B, in_channels[i], H_i, W_i] map per level. Returns [concatenated map
        [B, sum(out_channels), H, W]] (a one-element list, mmdet3d's convention)."""
        if len(x) != len(self.deblocks):
            raise ValueError(f"x must hold {len(self.deblocks)} feature maps, got {len(x)}")
        ups = [deblock(feat) for deblock, feat in zip(self.deblocks, x)]
        if len({u.shape[-2:] for u in ups}) != 1:
            raise ValueError(f"upsampled maps differ in size: {[tuple(u.shape) for u in ups]}; check "
                             f"upsample_strides against the backbone strides")
        return [torch.cat(ups, dim=1)]

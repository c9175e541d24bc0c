"""SECOND 2D backbone: strided stages of 3x3 conv-BN-ReLU blocks over the BEV map (mmdet3d vocabulary)."""
from typing import List, Mapping, Optional, Sequence, Tuple, Union

import torch
from mmengine.model import BaseModule
from torch import nn

from rgd3d_plugin.models.layers import (
    BEV_NORM_CFG,
    NO_BIAS_CONV_CFG,
    build_conv_layer,
    build_norm_layer,
    require_default,
)
from rgd3d_plugin.registry import MODELS


def _conv_norm_relu(conv_cfg: Mapping, norm_cfg: Mapping, c_in: int, c_out: int, stride: int) -> List[nn.Module]:
    return [build_conv_layer(conv_cfg, c_in, c_out, 3, stride=stride, padding=1),
            build_norm_layer(norm_cfg, c_out, dim=2), nn.ReLU(inplace=True)]


@MODELS.register_module()
class SECOND(BaseModule):
    """Stage i: one stride-`layer_strides[i]` conv then `layer_nums[i]` stride-1 convs, each conv-BN-ReLU.

    The layers of a stage form one flat nn.Sequential (conv, norm, relu, conv, ...), so the state-dict keys
    are mmdet3d's (`blocks.0.0.weight`, `blocks.0.1.running_mean`, ...).

    Args:
        in_channels: channels of the input BEV map.
        out_channels: channels of each stage.
        layer_nums: extra stride-1 blocks per stage.
        layer_strides: stride of each stage's first conv.
        norm_cfg: a batch-norm config (default BN, eps 1e-3, momentum 0.01).
        conv_cfg: `dict(type='Conv2d', bias=...)` (default no bias).
        init_cfg: mmengine init config; Kaiming on the convs by default.
        pretrained: mmdet3d's deprecated checkpoint path; only None (use init_cfg=dict(type='Pretrained', ...)).
    """

    def __init__(self, in_channels: int = 128, out_channels: Sequence[int] = (128, 128, 256),
                 layer_nums: Sequence[int] = (3, 5, 5), layer_strides: Sequence[int] = (2, 2, 2),
                 norm_cfg: Optional[Mapping] = BEV_NORM_CFG, conv_cfg: Optional[Mapping] = NO_BIAS_CONV_CFG,
                 init_cfg: Union[dict, list, None] = None, pretrained: Optional[str] = None) -> None:
        require_default("SECOND", "pretrained", pretrained, None,
                        "load weights with init_cfg=dict(type='Pretrained', checkpoint=...)")
        if init_cfg is None:
            init_cfg = dict(type="Kaiming", layer="Conv2d")
        super().__init__(init_cfg=init_cfg)
        if not len(out_channels) == len(layer_nums) == len(layer_strides):
            raise ValueError(f"out_channels, layer_nums and layer_strides must have the same length, got "
                             f"{len(out_channels)}, {len(layer_nums)} and {len(layer_strides)}")
        self.in_channels = in_channels
        stages = []
        c_in = in_channels
        for c_out, num, stride in zip(out_channels, layer_nums, layer_strides):
            layers = _conv_norm_relu(conv_cfg, norm_cfg, c_in, c_out, stride)
            for _ in range(num):
                layers += _conv_norm_relu(conv_cfg, norm_cfg, c_out, c_out, 1)
            stages.append(nn.Sequential(*layers))
            c_in = c_out
        self.blocks = nn.ModuleList(stages)

    def forward(self, x: torch.Tensor) -> Tuple[torch.Tensor, ...]:
        """Args: x: [B, in_channels, H, W]. Returns one [B, out_channels[i], H / prod(strides[:i+1]), ...]
        map per stage."""
        if x.dim() != 4 or x.shape[1] != self.in_channels:
            raise ValueError(f"x must have shape [B, {self.in_channels}, H, W], got {tuple(x.shape)}")
        outs = []
        for block in self.blocks:
            x = block(x)
            outs.append(x)
        return tuple(outs)

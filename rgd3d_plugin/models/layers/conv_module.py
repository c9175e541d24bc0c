"""mmcv's ConvModule (conv -> norm -> activation) for the parts the CenterPoint head uses, without mmcv."""
from types import MappingProxyType
from typing import Mapping, Optional, Union

import torch
from mmengine.model import constant_init, kaiming_init
from torch import nn

from .conv import build_activation_layer, build_conv_layer
from .norm import build_norm_layer

_RELU = MappingProxyType(dict(type="ReLU"))


class ConvModule(nn.Module):
    """Conv2d -> batch norm -> ReLU, with mmcv's submodule names (`conv`, `bn`, `activate`), so its state-dict
    keys are mmcv's (`conv.weight`, `bn.running_mean`, ...).

    Like mmcv's, it initialises itself at construction: Kaiming-normal convolution (fan_out, relu, bias 0)
    and a (1, 0) norm. It therefore keeps that initialisation when a detector's `init_weights` is skipped
    (ref §20).

    Args:
        in_channels, out_channels, kernel_size, stride, padding: as nn.Conv2d.
        bias: 'auto' (a bias only without a norm, as mmcv) or a bool.
        conv_cfg: `dict(type='Conv2d' | 'Conv')` or None.
        norm_cfg: a batch-norm config (see build_norm_layer) or None for no norm.
        act_cfg: `dict(type='ReLU')` or None for no activation.
    """

    def __init__(self, in_channels: int, out_channels: int, kernel_size: int, stride: int = 1, padding: int = 0,
                 bias: Union[bool, str] = "auto", conv_cfg: Optional[Mapping] = None,
                 norm_cfg: Optional[Mapping] = None, act_cfg: Optional[Mapping] = _RELU) -> None:
        super().__init__()
        if bias != "auto" and not isinstance(bias, bool):
            raise ValueError(f"bias must be 'auto', True or False, got {bias!r}")
        with_bias = norm_cfg is None if bias == "auto" else bias
        self.conv = build_conv_layer(conv_cfg, in_channels, out_channels, kernel_size, stride=stride,
                                     padding=padding, bias=with_bias)
        self.with_norm = norm_cfg is not None
        self.with_activation = act_cfg is not None
        if self.with_norm:
            self.bn = build_norm_layer(norm_cfg, out_channels, dim=2)
        if self.with_activation:
            self.activate = build_activation_layer(act_cfg)
        kaiming_init(self.conv, mode="fan_out", nonlinearity="relu", distribution="normal")
        if self.with_norm:
            constant_init(self.bn, 1, bias=0)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Args: x: [B, in_channels, H, W]. Returns [B, out_channels, H', W']."""
        x = self.conv(x)
        if self.with_norm:
            x = self.bn(x)
        if self.with_activation:
            x = self.activate(x)
        return x

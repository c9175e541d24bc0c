"""Convolution, transposed-convolution and activation layers from mmcv-style configs, without mmcv."""
from types import MappingProxyType
from typing import Mapping, Optional

from torch import nn

CONV_TYPES = ("Conv2d", "Conv")
UPSAMPLE_TYPES = ("deconv", "ConvTranspose2d")
ACTIVATION_TYPES = ("ReLU",)
# mmdet3d's default of SECOND and SECONDFPN: convolutions followed by a norm need no bias.
NO_BIAS_CONV_CFG = MappingProxyType(dict(type="Conv2d", bias=False))
NO_BIAS_UPSAMPLE_CFG = MappingProxyType(dict(type="deconv", bias=False))


def _layer_cfg(cfg: Optional[Mapping], default_type: str, types: tuple, name: str, key: str = "bias") -> dict:
    """`cfg` without its checked 'type': only `key` may remain (mmcv's layer configs accept more; we refuse)."""
    cfg = dict(type=default_type) if cfg is None else dict(cfg)
    layer_type = cfg.pop("type", None)
    if layer_type not in types:
        raise ValueError(f"{name} type must be one of {types}, got {layer_type!r}")
    unknown = sorted(set(cfg) - {key})
    if unknown:
        raise ValueError(f"{name} has unknown keys {unknown}; only 'type' and '{key}' are accepted")
    return cfg


def _bias(cfg: dict, bias: Optional[bool], name: str) -> bool:
    """The bias flag: from the caller or from the config, never both (mmcv raises on the duplicate too)."""
    if "bias" in cfg and bias is not None:
        raise ValueError(f"{name} sets bias={cfg['bias']!r} but the layer already sets bias={bias!r}")
    value = cfg.get("bias", True if bias is None else bias)
    if not isinstance(value, bool):
        raise ValueError(f"{name} bias must be True or False, got {value!r}")
    return value


def build_conv_layer(conv_cfg: Optional[Mapping], in_channels: int, out_channels: int, kernel_size: int,
                     stride: int = 1, padding: int = 0, bias: Optional[bool] = None) -> nn.Conv2d:
    """nn.Conv2d from `dict(type='Conv2d' | 'Conv', bias=...)` (None: a plain Conv2d, as mmcv).

    Args:
        conv_cfg: the config or None.
        in_channels, out_channels, kernel_size, stride, padding: as nn.Conv2d.
        bias: the caller's bias flag, or None to take the config's (default True, as nn.Conv2d).

    Returns:
        The convolution.
    """
    cfg = _layer_cfg(conv_cfg, "Conv2d", CONV_TYPES, "conv_cfg")
    return nn.Conv2d(in_channels, out_channels, kernel_size, stride=stride, padding=padding,
                     bias=_bias(cfg, bias, "conv_cfg"))


def build_upsample_layer(upsample_cfg: Optional[Mapping], in_channels: int, out_channels: int,
                         kernel_size: int, stride: int) -> nn.ConvTranspose2d:
    """nn.ConvTranspose2d from `dict(type='deconv' | 'ConvTranspose2d', bias=...)` (mmcv's deconv)."""
    cfg = _layer_cfg(upsample_cfg, "deconv", UPSAMPLE_TYPES, "upsample_cfg")
    return nn.ConvTranspose2d(in_channels, out_channels, kernel_size, stride=stride,
                              bias=_bias(cfg, None, "upsample_cfg"))


def build_activation_layer(act_cfg: Optional[Mapping], inplace: bool = True) -> nn.Module:
    """nn.ReLU from `dict(type='ReLU', inplace=...)`, or nn.Identity for None."""
    if act_cfg is None:
        return nn.Identity()
    cfg = _layer_cfg(act_cfg, "ReLU", ACTIVATION_TYPES, "act_cfg", key="inplace")
    return nn.ReLU(inplace=cfg.get("inplace", inplace))

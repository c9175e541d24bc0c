"""One small conv branch per regression / heatmap output of a CenterPoint task."""
from types import MappingProxyType
from typing import Dict, Mapping, Optional, Tuple, Union

import torch
from mmengine.model import BaseModule
from torch import nn

from rgd3d_plugin.models.layers import ConvModule, build_conv_layer
from rgd3d_plugin.registry import MODELS

# mmdet3d's defaults.
DEFAULT_CONV_CFG = MappingProxyType(dict(type="Conv2d"))
DEFAULT_NORM_CFG = MappingProxyType(dict(type="BN2d"))


@MODELS.register_module()
class SeparateHead(BaseModule):
    """For every entry `name: (out_channels, num_conv)` of `heads`: (num_conv - 1) x ConvModule(head_conv)
    followed by a Conv2d(-> out_channels, final_kernel, bias), as the submodule `name` (mmdet3d's layout and
    state-dict keys: `reg.0.conv.weight`, `reg.0.bn.running_mean`, `reg.1.weight`, ...).

    Args:
        in_channels: input channels (the shared conv's output).
        heads: e.g. dict(reg=(2, 2), height=(1, 2), dim=(3, 2), rot=(2, 2), heatmap=(num_class, 2)).
        head_conv: hidden channels.
        final_kernel: kernel size of every conv (3 in the authors' configs).
        init_bias: bias of the heatmap's last conv (-2.19 = logit of a 0.1 prior), set by `init_weights`.
        conv_cfg: conv config of every conv (`dict(type='Conv2d')`).
        norm_cfg: batch-norm config of the hidden convs (default BN2d, eps 1e-5, momentum 0.1).
        bias: bias of the hidden convs: 'auto' (none before a norm, as mmcv) or a bool.
        num_cls: optional class count, checked against heads['heatmap'] (mmdet3d's CenterHead passes it).
        init_cfg: mmengine init config; Kaiming on the convs by default.
    """

    def __init__(self, in_channels: int, heads: Dict[str, Tuple[int, int]], head_conv: int = 64,
                 final_kernel: int = 1, init_bias: float = -2.19, conv_cfg: Optional[Mapping] = DEFAULT_CONV_CFG,
                 norm_cfg: Optional[Mapping] = DEFAULT_NORM_CFG, bias: Union[bool, str] = "auto",
                 num_cls: Optional[int] = None, init_cfg: Union[dict, list, None] = None) -> None:
        if init_cfg is None:
            init_cfg = dict(type="Kaiming", layer="Conv2d")
        super().__init__(init_cfg=init_cfg)
        if not heads:
            raise ValueError("heads must name at least one output")
        if num_cls is not None and ("heatmap" not in heads or heads["heatmap"][0] != num_cls):
            raise ValueError(f"num_cls={num_cls} disagrees with heads['heatmap'] = {heads.get('heatmap')}")
        self.init_bias = init_bias
        self.heads = {}
        for name, branch in heads.items():
            if not name.isidentifier() or hasattr(self, name):
                raise ValueError(f"heads: {name!r} can not name a submodule (an identifier that is no attribute "
                                 f"of the module)")
            out_channels, num_conv = branch
            if num_conv < 1:
                raise ValueError(f"heads[{name!r}] needs num_conv >= 1, got {num_conv}")
            layers = []
            c_in = in_channels
            for _ in range(num_conv - 1):
                layers.append(ConvModule(c_in, head_conv, final_kernel, padding=final_kernel // 2, bias=bias,
                                         conv_cfg=conv_cfg, norm_cfg=norm_cfg))
                c_in = head_conv
            layers.append(build_conv_layer(conv_cfg, c_in, out_channels, final_kernel, padding=final_kernel // 2,
                                           bias=True))
            self.add_module(name, nn.Sequential(*layers))
            self.heads[name] = (out_channels, num_conv)

    def init_weights(self) -> None:
        """The init_cfg initialisers, then the heatmap prior bias."""
        super().init_weights()
        if "heatmap" in self.heads:
            self.heatmap[-1].bias.data.fill_(self.init_bias)

    def forward(self, x: torch.Tensor) -> Dict[str, torch.Tensor]:
        """Args: x: [B, in_channels, H, W]. Returns {name: [B, out_channels, H, W]}."""
        return {name: getattr(self, name)(x) for name in self.heads}

"""Rewrites of a detector for its export: the same function (exact in real arithmetic), computed faster by the
package. Applied to a copy; the detector given is left as it is.

- channels_last weights for the convolutional parts: AOTInductor runs CPU convolutions in channels_last and
  otherwise converts every NCHW weight on every call.
- `TapConv2d` for 3x3 convolutions with few outputs (the head's last layer per box attribute, 1 to 3
  channels): oneDNN's direct convolution runs them at a few GFLOP/s; one matrix product over the channels,
  [H W, C] x [C, 9 k], then the sum of the 9 shifted taps reads the input once.
- `ProjectedConv2d`: the 1x1 BEV projection (384 -> 256 in the paper's configs) folded into the head's first
  3x3 convolution (256 -> 64): 11.3 instead of 12.5 GFLOP at the paper's VoD size, and one pass over the
  384-channel map instead of writing and reading a 256-channel one.
Only fp32 detectors get the last two: in bf16 the taps, or the folded weights, would be rounded differently
from the eager model's.
"""
import copy

import torch
import torch.nn.functional as F
from torch import nn

from rgd3d_plugin.precision import model_precision

TAP_MAX_OUT_CHANNELS = 8  # wider convolutions stay oneDNN's


class TapConv2d(nn.Module):
    """A 3x3, stride 1, padding 1 convolution as a matrix product and 9 shifted sums.

    out[o, h, w] = bias[o] + sum over (dy, dx) in {0, 1, 2}^2 of taps_(dy, dx)[o, h + dy - 1, w + dx - 1], where
    taps_(dy, dx)[o] = sum_c weight[o, c, dy, dx] x[c] (zero outside the map).

    Args:
        conv: an nn.Conv2d with kernel 3, stride 1, padding 1, dilation 1, groups 1 (its weights are copied).
    """

    def __init__(self, conv: nn.Conv2d) -> None:
        super().__init__()
        if not is_tap_convertible(conv):
            raise ValueError(f"TapConv2d needs a 3x3 convolution with stride 1, padding 1, dilation 1 and groups 1 "
                             f"with at most {TAP_MAX_OUT_CHANNELS} outputs, got {conv}")
        self.out_channels = conv.out_channels
        # [C, (dy, dx, o)]: one column per tap and output.
        taps = conv.weight.detach().permute(1, 2, 3, 0).reshape(conv.in_channels, 9 * conv.out_channels)
        self.register_buffer("taps", taps.contiguous().clone())
        bias = conv.bias.detach().clone() if conv.bias is not None else torch.zeros_like(conv.weight[:, 0, 0, 0])
        self.register_buffer("bias", bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """x [B, C, H, W] -> [B, out_channels, H, W] (contiguous in channels_last order)."""
        b, _, h, w = x.shape
        k = self.out_channels
        taps = (x.permute(0, 2, 3, 1) @ self.taps).view(b, h, w, 3, 3, k)
        taps = F.pad(taps, (0, 0, 0, 0, 0, 0, 1, 1, 1, 1))  # zero rows and columns around the map
        out = self.bias
        for dy in range(3):
            for dx in range(3):
                out = out + taps[:, dy:dy + h, dx:dx + w, dy, dx]
        return out.permute(0, 3, 1, 2)


class ProjectedConv2d(nn.Module):
    """conv(proj(x)) for a 1x1 convolution `proj` (with or without bias) and a 3x3 zero-padded `conv`, as one 3x3
    convolution of x with the composed weights, plus the projection's bias carried through `conv`.

    That bias reaches an output pixel only through the window taps that lie inside the map (the padding is
    zero after the projection, not its bias), so it enters as a map: conv's weights summed against the bias,
    applied by a 1-channel convolution of ones with the same padding.

    Args:
        proj: nn.Conv2d with kernel 1, stride 1, no padding, groups 1.
        conv: nn.Conv2d with kernel 3, stride 1, padding 1, dilation 1, groups 1, in_channels = proj's outputs.
    """

    def __init__(self, proj: nn.Conv2d, conv: nn.Conv2d) -> None:
        super().__init__()
        if not is_foldable(proj, conv):
            raise ValueError(f"ProjectedConv2d needs a 1x1 convolution followed by a 3x3 one with stride 1 and "
                             f"padding 1, got {proj} and {conv}")
        w1 = proj.weight.detach().double()[:, :, 0, 0]  # [K, C]
        w3 = conv.weight.detach().double()  # [O, K, 3, 3]
        dtype = conv.weight.dtype
        self.register_buffer("weight", torch.einsum("okyx,kc->ocyx", w3, w1).to(dtype))
        b1 = proj.bias.detach().double() if proj.bias is not None else torch.zeros_like(w1[:, 0])
        self.register_buffer("bias_kernel", torch.einsum("okyx,k->oyx", w3, b1).unsqueeze(1).to(dtype))
        self.register_buffer("bias", conv.bias.detach().clone() if conv.bias is not None else None)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """x [B, C, H, W] -> [B, O, H, W]."""
        ones = x.new_ones(1, 1, x.shape[2], x.shape[3])
        return F.conv2d(x, self.weight, self.bias, padding=1) + F.conv2d(ones, self.bias_kernel, padding=1)


def _is_same_size_3x3(module: nn.Module) -> bool:
    """Exactly an nn.Conv2d with a 3x3 kernel, stride 1, zero padding 1, dilation 1 and groups 1."""
    return (type(module) is nn.Conv2d and module.kernel_size == (3, 3) and module.stride == (1, 1)
            and module.padding == (1, 1) and module.dilation == (1, 1) and module.groups == 1
            and module.padding_mode == "zeros")


def is_foldable(proj: nn.Module, conv: nn.Module) -> bool:
    """Whether `ProjectedConv2d` computes conv(proj(x))."""
    return (type(proj) is nn.Conv2d and proj.kernel_size == (1, 1) and proj.stride == (1, 1)
            and proj.padding == (0, 0) and proj.groups == 1 and _is_same_size_3x3(conv)
            and conv.in_channels == proj.out_channels)


def _fold_projection(dense: nn.Module) -> nn.Module:
    """`dense` (a detector's `dense_network()`) with its projection folded into the head's shared convolution,
    where both have the shapes it needs (else `dense` itself)."""
    proj, head = dense.bev_proj, dense.head
    conv = getattr(getattr(head, "shared_conv", None), "conv", None)
    if proj is None or conv is None or not is_foldable(proj, conv):
        return dense
    head.shared_conv.conv = ProjectedConv2d(proj, conv)
    head.in_channels = proj.in_channels  # the head now takes the neck's map
    return dense.replace(bev_proj=None, head=head)


def is_tap_convertible(module: nn.Module) -> bool:
    """Whether `module` is a convolution that `TapConv2d` computes."""
    return _is_same_size_3x3(module) and module.out_channels <= TAP_MAX_OUT_CHANNELS


def _replace_tap_convolutions(module: nn.Module) -> None:
    for name, child in module.named_children():
        if is_tap_convertible(child):
            setattr(module, name, TapConv2d(child))
        else:
            _replace_tap_convolutions(child)


def rewrite_for_export(detector: nn.Module) -> nn.Module:
    """A copy of `detector` (eval mode) with channels_last convolution weights and, in fp32, the BEV projection
    folded into the head and `TapConv2d` for the narrow 3x3 convolutions of its convolutional part (reached
    through the detector's `dense_network()` / `set_dense_network`)."""
    rewritten = copy.deepcopy(detector).eval()
    fp32 = model_precision(rewritten) == "fp32"
    dense = rewritten.dense_network()
    if fp32:
        dense = _fold_projection(dense)
    for part in dense.conv_parts:
        part.to(memory_format=torch.channels_last)  # the folded weights too
        if fp32:
            _replace_tap_convolutions(part)
    rewritten.set_dense_network(dense)
    return rewritten

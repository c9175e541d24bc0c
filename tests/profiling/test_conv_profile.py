"""profiling/conv_profile.py: convolution FLOPs against the closed form, and the time inside convolutions."""
import time

import pytest
import torch
from torch import nn

from rgd3d_plugin.profiling.conv_profile import (
    convolution_flops,
    convolution_rates,
    convolution_time,
    is_convolution_event,
)


def _conv_flops(c_in, c_out, k, h_out, w_out, groups=1):
    """2 * (multiply-adds) of a convolution, from its definition: every output value sums c_in/groups * k * k
    products."""
    return 2 * c_out * h_out * w_out * (c_in // groups) * k * k


def test_flops_of_convolutions_strided_grouped_and_transposed_and_nothing_else():
    model = nn.Sequential(nn.Conv2d(8, 16, 3, stride=2, padding=1), nn.ReLU(),  # 16x16 -> 8x8
                          nn.Conv2d(16, 16, 3, padding=1, groups=4),
                          nn.ConvTranspose2d(16, 4, 2, stride=2),  # 8x8 -> 16x16, no overlap: 16*4*2*2 per input
                          nn.Flatten(), nn.Linear(4 * 16 * 16, 5))  # a matmul: not counted
    want = (_conv_flops(8, 16, 3, 8, 8) + _conv_flops(16, 16, 3, 8, 8, groups=4)
            + 2 * 16 * 4 * 2 * 2 * 8 * 8)
    assert convolution_flops(model, torch.randn(1, 8, 16, 16)) == want


def test_event_names():
    for name in ("aten::conv2d", "aten::convolution", "aten::_convolution", "aten::mkldnn_convolution",
                 "aten::conv_transpose2d"):
        assert is_convolution_event(name), name
    for name in ("aten::addmm", "aten::relu", "rgd3d_plugin::radius_neighbors", "convolution"):
        assert not is_convolution_event(name), name


class _SleepThenConv(nn.Module):
    """20 ms of non-convolution work (a sleep), then one small convolution."""

    def __init__(self):
        super().__init__()
        self.conv = nn.Conv2d(4, 4, 3, padding=1)

    def forward(self, x):
        time.sleep(0.02)
        return self.conv(x)


def test_time_splits_convolutions_from_the_rest():
    model, x = _SleepThenConv(), torch.randn(1, 4, 32, 32)
    model(x)
    t = convolution_time(model, [x, x, x])
    assert t["total_ms"] >= 20.0 and 0 < t["conv_ms"] < t["total_ms"] - 19.0
    rates = convolution_rates({"m": (model, [x])}, (model, x))["m"]
    assert rates["conv_gflop"] == pytest.approx(_conv_flops(4, 4, 3, 32, 32) / 1e9)
    assert rates["conv_share"] < 0.5  # the sleep dominates
    assert rates["conv_gflops_per_s"] == pytest.approx(rates["conv_gflop"] / (rates["conv_ms"] / 1e3))
    with pytest.raises(ValueError, match="at least one input"):
        convolution_time(model, [])

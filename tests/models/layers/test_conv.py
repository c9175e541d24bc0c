"""build_conv_layer, build_upsample_layer, build_activation_layer: mmcv's layer configs without mmcv; a
transposed convolution's output against its definition by hand."""
import pytest
import torch
from torch import nn

from rgd3d_plugin.models.layers import (
    NO_BIAS_CONV_CFG,
    NO_BIAS_UPSAMPLE_CFG,
    build_activation_layer,
    build_conv_layer,
    build_upsample_layer,
)


def test_a_conv_takes_its_bias_from_the_caller_or_the_config():
    assert build_conv_layer(None, 2, 3, 3).bias is not None  # nn.Conv2d's default, as mmcv
    assert build_conv_layer(NO_BIAS_CONV_CFG, 2, 3, 3).bias is None
    assert build_conv_layer(dict(type="Conv"), 2, 3, 3, bias=False).bias is None
    conv = build_conv_layer(dict(type="Conv2d"), 2, 3, 3, stride=2, padding=1)
    assert (conv.in_channels, conv.out_channels, conv.kernel_size, conv.stride, conv.padding) == (
        2, 3, (3, 3), (2, 2), (1, 1))


def test_a_deconv_paints_each_cell_into_its_block():
    # kernel = stride = 2: input cell (i, j) paints the 2 x 2 block at (2 i, 2 j) with x[i, j] * weight + bias.
    up = build_upsample_layer(None, 1, 1, kernel_size=2, stride=2)
    with torch.no_grad():
        up.weight.copy_(torch.tensor([[[[1.0, 2.0], [3.0, 4.0]]]]))
        up.bias.fill_(0.5)
    out = up(torch.tensor([[[[1.0, -1.0]]]]))
    assert out[0, 0].tolist() == [[1.5, 2.5, -0.5, -1.5], [3.5, 4.5, -2.5, -3.5]]
    assert build_upsample_layer(NO_BIAS_UPSAMPLE_CFG, 1, 1, 2, 2).bias is None


def test_the_activation_is_relu_or_nothing():
    assert isinstance(build_activation_layer(None), nn.Identity)
    relu = build_activation_layer(dict(type="ReLU"))
    assert isinstance(relu, nn.ReLU) and relu.inplace
    assert not build_activation_layer(dict(type="ReLU", inplace=False)).inplace
    assert not build_activation_layer(dict(type="ReLU"), inplace=False).inplace
    assert relu(torch.tensor([-1.0, 2.0])).tolist() == [0.0, 2.0]


def test_refusals_name_the_problem():
    with pytest.raises(ValueError, match=r"^conv_cfg sets bias=False but the layer already sets bias=True$"):
        build_conv_layer(dict(type="Conv2d", bias=False), 2, 3, 3, bias=True)
    with pytest.raises(ValueError, match=r"^conv_cfg bias must be True or False, got 1$"):
        build_conv_layer(dict(type="Conv2d", bias=1), 2, 3, 3)
    with pytest.raises(ValueError, match=r"^conv_cfg type must be one of \('Conv2d', 'Conv'\), got 'Conv3d'$"):
        build_conv_layer(dict(type="Conv3d"), 2, 3, 3)
    with pytest.raises(ValueError, match=r"^upsample_cfg has unknown keys \['groups'\]; only 'type' and 'bias' "):
        build_upsample_layer(dict(type="deconv", groups=2), 1, 1, 2, 2)
    with pytest.raises(ValueError, match=r"^act_cfg type must be one of \('ReLU',\), got 'GELU'$"):
        build_activation_layer(dict(type="GELU"))
    with pytest.raises(ValueError, match=r"^act_cfg has unknown keys \['negative_slope'\]; only 'type' and "):
        build_activation_layer(dict(type="ReLU", negative_slope=0.1))

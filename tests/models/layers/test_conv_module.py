"""ConvModule: mmcv's submodule names, its bias rule and its initialisation at construction; conv -> norm ->
ReLU against values by hand."""
import math

import pytest
import torch

from rgd3d_plugin.models.layers import ConvModule


def test_mmcv_state_dict_names_and_the_auto_bias():
    assert list(ConvModule(2, 3, 3, norm_cfg=dict(type="BN")).state_dict()) == [
        "conv.weight", "bn.weight", "bn.bias", "bn.running_mean", "bn.running_var", "bn.num_batches_tracked"]
    assert list(ConvModule(2, 3, 3).state_dict()) == ["conv.weight", "conv.bias"]  # no norm: a bias
    assert ConvModule(2, 3, 3, bias=True, norm_cfg=dict(type="BN")).conv.bias is not None


@torch.no_grad()
def test_conv_then_norm_then_relu():
    # A 1x1 conv of weight 2 (bias 0 from the initialisation), a fresh norm in eval (mean 0, variance 1,
    # eps 1e-5, weight 1, bias 0), then ReLU: y = max(0, 2 x / sqrt(1 + 1e-5)).
    module = ConvModule(1, 1, 1, norm_cfg=dict(type="BN")).eval()
    module.conv.weight.fill_(2.0)
    x = torch.tensor([-1.0, 0.5, 3.0]).view(1, 1, 1, 3)
    torch.testing.assert_close(module(x).flatten(), torch.tensor([0.0, 1.0, 6.0]) / math.sqrt(1 + 1e-5))
    linear = ConvModule(1, 1, 1, act_cfg=None)
    linear.conv.weight.fill_(2.0)
    assert linear(x).flatten().tolist() == [-2.0, 1.0, 6.0]


def test_initialised_at_construction():
    torch.manual_seed(0)
    module = ConvModule(64, 72, 3, norm_cfg=dict(type="BN"))
    assert torch.equal(module.bn.weight, torch.ones(72)) and torch.equal(module.bn.bias, torch.zeros(72))
    # Kaiming normal over fan_out = 72 x 3 x 3 for ReLU: std sqrt(2 / 648) = 1 / 18 (41472 samples: within 1 %).
    assert module.conv.weight.std().item() == pytest.approx(1 / 18, rel=0.02)
    assert torch.equal(ConvModule(4, 8, 3).conv.bias, torch.zeros(8))


def test_a_bias_other_than_auto_or_a_bool_is_refused():
    with pytest.raises(ValueError, match=r"^bias must be 'auto', True or False, got 'yes'$"):
        ConvModule(2, 3, 3, bias="yes")

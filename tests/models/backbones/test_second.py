"""SECOND's structure and input errors, and its values against a float64 conv / BatchNorm / ReLU oracle written
from the definitions."""
import pytest
import torch
import torch.nn.functional as F
from torch import nn

from rgd3d_plugin.models.backbones import SECOND
from tests.models.batch_norm_oracle import BN_EPS, batch_norm, randomise_batch_norms

# float64 keeps 2.2e-16 relative per operation; the deepest path sums 3 x 3 x 32 products through 16 conv-BN-ReLU
# layers, and the two computations were measured to differ by at most 1.2e-14 of the maps' max.
# TOL (relative to the max) leaves five orders of margin, while a wrong eps (1e-5 for 1e-3) moves the last stage
# by 5e-4 of its max (test_the_oracle_tells_a_wrong_eps_apart).
TOL = 1e-9
STRIDES = [2, 2, 2]  # of the backbone's stages


def test_second_shapes_and_structure():
    backbone = SECOND(in_channels=16, out_channels=[8, 16, 32], layer_nums=[3, 5, 5], layer_strides=[2, 2, 2])
    outs = backbone(torch.randn(2, 16, 32, 48))
    assert [tuple(o.shape) for o in outs] == [(2, 8, 16, 24), (2, 16, 8, 12), (2, 32, 4, 6)]
    convs = [m for m in backbone.modules() if isinstance(m, nn.Conv2d)]
    assert len(convs) == 3 + 3 + 5 + 5 and all(c.bias is None for c in convs)
    bns = [m for m in backbone.modules() if isinstance(m, nn.BatchNorm2d)]
    assert all(bn.eps == 1e-3 and bn.momentum == 0.01 for bn in bns)  # ref §13


def _second_oracle(backbone, x, training, eps=BN_EPS):
    """SECOND's stage outputs: stage i = a 3x3 stride-`layer_strides[i]` conv, then `layer_nums[i]` 3x3 stride-1
    convs, each followed by BatchNorm and ReLU (padding 1, no bias). Also every BatchNorm's running statistics
    after the step, in module order."""
    outs, running = [], []
    for stage, stride in zip(backbone.blocks, STRIDES):
        convs = [m for m in stage if isinstance(m, nn.Conv2d)]
        bns = [m for m in stage if isinstance(m, nn.BatchNorm2d)]
        for k, (conv, bn) in enumerate(zip(convs, bns)):
            x, stats = batch_norm(F.conv2d(x, conv.weight, None, stride if k == 0 else 1, 1), bn, training, eps)
            x = x.clamp(min=0)
            running.append(stats)
        outs.append(x)
    return outs, running


def _backbone():
    torch.manual_seed(0)  # the convolutions keep torch's default init
    gen = torch.Generator().manual_seed(1)
    backbone = SECOND(in_channels=16, out_channels=[8, 16, 32], layer_nums=[3, 5, 5], layer_strides=STRIDES)
    return (randomise_batch_norms(backbone.double(), gen),
            torch.randn(2, 16, 32, 48, generator=gen, dtype=torch.float64))


@pytest.mark.parametrize("training", [False, True], ids=["eval", "train"])
def test_second_equals_the_float64_oracle(training):
    backbone, x = _backbone()
    backbone.train(training)
    with torch.no_grad():
        want_outs, want_running = _second_oracle(backbone, x, training)
        outs = backbone(x)
    assert len(outs) == 3
    for got, want in zip(outs, want_outs):
        torch.testing.assert_close(got, want, rtol=0, atol=TOL * float(want.abs().amax()))
    bns = [m for m in backbone.modules() if isinstance(m, nn.BatchNorm2d)]
    for bn, (mean, var) in zip(bns, want_running, strict=True):  # momentum 0.01: the step moves them 1 %
        torch.testing.assert_close(bn.running_mean, mean, rtol=0, atol=TOL)
        torch.testing.assert_close(bn.running_var, var, rtol=0, atol=TOL)


@torch.no_grad()
def test_the_oracle_tells_a_wrong_eps_apart():
    # The comparison above is not trivial: torch's default BatchNorm eps (1e-5 for ref §13's 1e-3) moves the maps
    # far beyond TOL.
    backbone, x = _backbone()
    backbone.eval()
    outs, _ = _second_oracle(backbone, x, training=False)
    wrong_eps, _ = _second_oracle(backbone, x, training=False, eps=1e-5)
    assert float((wrong_eps[-1] - outs[-1]).abs().amax()) > 1e-5 * float(outs[-1].abs().amax())


def test_second_errors():
    with pytest.raises(ValueError, match=r"x must have shape \[B, 16, H, W\]"):
        SECOND(in_channels=16, out_channels=[8], layer_nums=[1], layer_strides=[2])(torch.randn(1, 3, 8, 8))
    with pytest.raises(ValueError, match="same length"):
        SECOND(in_channels=16, out_channels=[8, 16], layer_nums=[1], layer_strides=[2])
    with pytest.raises(ValueError, match="norm_cfg type must be one of"):
        SECOND(in_channels=16, out_channels=[8], layer_nums=[1], layer_strides=[2], norm_cfg=dict(type="GN"))

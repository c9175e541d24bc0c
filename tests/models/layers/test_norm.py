"""build_norm_layer: mmcv's batch-norm configs without mmcv; values against BatchNorm's definition by hand."""
import math

import pytest
import torch
from torch import nn

from rgd3d_plugin.models.layers import BEV_NORM_CFG, build_norm_layer


def test_a_batch_norm_normalises_by_the_batch_and_moves_its_running_statistics():
    bn = build_norm_layer(dict(type="BN", eps=1e-3, momentum=0.01), 1, dim=2)
    assert isinstance(bn, nn.BatchNorm2d) and bn.eps == 1e-3 and bn.momentum == 0.01
    x = torch.tensor([1.0, 3.0]).view(2, 1, 1, 1)
    # The batch's mean is 2 and its (biased) variance 1: y = (x - 2) / sqrt(1 + 1e-3).
    torch.testing.assert_close(bn.train()(x).flatten(), torch.tensor([-1.0, 1.0]) / math.sqrt(1.001))
    # The running statistics move 1 % from (0, 1) towards the batch's mean 2 and unbiased variance 2.
    assert bn.running_mean.item() == pytest.approx(0.02) and bn.running_var.item() == pytest.approx(1.01)


def test_types_dimensions_and_defaults():
    assert isinstance(build_norm_layer(None, 4, dim=2), nn.Identity)
    assert type(build_norm_layer(dict(type="BN"), 4, dim=1)) is nn.BatchNorm1d
    assert type(build_norm_layer(dict(type="BN1d"), 4, dim=1)) is nn.BatchNorm1d
    assert type(build_norm_layer(dict(type="BN2d"), 4, dim=2)) is nn.BatchNorm2d
    assert type(build_norm_layer(dict(type="SyncBN"), 4, dim=2)) is nn.SyncBatchNorm
    assert build_norm_layer(dict(type="BN"), 4, dim=2).eps == 1e-5  # mmcv's default
    assert dict(BEV_NORM_CFG) == dict(type="BN", eps=1e-3, momentum=0.01)  # ref §13
    frozen = build_norm_layer(dict(type="BN", requires_grad=False), 4, dim=2)
    assert [p.requires_grad for p in frozen.parameters()] == [False, False]


def test_refusals_name_the_problem():
    with pytest.raises(ValueError, match=r"^norm_cfg type 'BN1d' normalises 1D features, but this layer normalises "
                                         r"2D ones: use 'BN' or 'BN2d'$"):
        build_norm_layer(dict(type="BN1d"), 4, dim=2)
    with pytest.raises(ValueError, match=r"^norm_cfg type must be one of \('BN', 'BN1d', 'BN2d', 'SyncBN'\), "
                                         r"got 'GN'$"):
        build_norm_layer(dict(type="GN"), 4, dim=2)
    with pytest.raises(ValueError, match=r"^norm_cfg has unknown keys \['num_groups'\] \(accepted: "):
        build_norm_layer(dict(type="BN", num_groups=2), 4, dim=2)
    with pytest.raises(TypeError, match=r"^norm_cfg must be a dict or None, got str$"):
        build_norm_layer("BN", 4, dim=2)

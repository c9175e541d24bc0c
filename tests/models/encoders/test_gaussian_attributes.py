"""GaussianAttributes: the decoding closed forms, the zero-initialised offsets, the sensor origin."""
import math

import pytest
import torch

from rgd3d_plugin.models.encoders.gaussian_attributes import GaussianAttributes, point_geometry


def test_geometry_matches_arccos_and_is_finite_at_origin():
    xyz = torch.tensor([[3.0, 4.0, 0.0], [1.0, -1.0, 2.0], [0.0, 0.0, 0.0], [-2.0, 0.5, -1.0]], dtype=torch.float64)
    geo = point_geometry(xyz)
    r = xyz.norm(dim=1)
    torch.testing.assert_close(geo[:, 0], r)
    torch.testing.assert_close(geo[:, 1], torch.atan2(xyz[:, 1], xyz[:, 0]))
    nonzero = r > 0
    torch.testing.assert_close(geo[nonzero, 2], torch.arccos(xyz[nonzero, 2] / r[nonzero]))
    assert torch.isfinite(geo).all() and geo[2].tolist() == [0.0, 0.0, 0.0]
    assert geo[0, 2].item() == pytest.approx(math.pi / 2)


@pytest.mark.parametrize("max_offset, max_scale, pred_opacities", [(0.0, 1.0, False), (0.5, 2.0, True)])
def test_decoding_closed_forms(max_offset, max_scale, pred_opacities):
    gen = torch.Generator().manual_seed(0)
    xyz = torch.randn(20, 3, generator=gen, dtype=torch.float64) * 10
    feats = torch.randn(20, 5, generator=gen, dtype=torch.float64)
    extra = torch.randn(20, 4, generator=gen, dtype=torch.float64)
    head = GaussianAttributes(3 + 5 + 4, 6, max_offset, max_scale, pred_opacities).double()
    torch.nn.init.normal_(head.linear.weight, generator=gen)  # non-zero offset rows, to see them act
    means, scales, rotations, opacities, features = head(xyz, feats, [extra])
    desc = torch.cat([point_geometry(xyz), feats, extra], 1)
    g = desc @ head.linear.weight.T + head.linear.bias
    sig = lambda t: 1 / (1 + torch.exp(-t))  # noqa: E731
    torch.testing.assert_close(means, xyz + (2 * sig(g[:, 0:3]) - 1) * max_offset)
    torch.testing.assert_close(scales, sig(g[:, 3:6]) * max_scale)
    torch.testing.assert_close(rotations, g[:, 6:10] / g[:, 6:10].norm(dim=1, keepdim=True))
    torch.testing.assert_close(opacities, sig(g[:, 10]) if pred_opacities else torch.ones(20, dtype=torch.float64))
    torch.testing.assert_close(features, g[:, 11:17])
    if max_offset == 0:
        assert torch.equal(means, xyz)


def test_offset_rows_start_at_zero():
    head = GaussianAttributes(10, 4, max_offset=1.0)
    assert torch.count_nonzero(head.linear.weight[:3]) == 0 and torch.count_nonzero(head.linear.bias[:3]) == 0
    xyz = torch.randn(7, 3)
    means = head(xyz, torch.randn(7, 7), [])[0]
    assert torch.equal(means, xyz)  # 2σ(0) − 1 = 0


def test_bad_options():
    with pytest.raises(ValueError, match="gaussian_cfg.max_scale must be finite and > 0"):
        GaussianAttributes(10, 4, max_scale=0)
    with pytest.raises(ValueError, match="gaussian_cfg.max_offset must be finite and >= 0"):
        GaussianAttributes(10, 4, max_offset=-1)


def test_encoder_init_weights_restores_zero_offsets():
    from rgd3d_plugin.models.encoders import PointGaussianEncoder
    encoder = PointGaussianEncoder(7, 8)
    torch.nn.init.normal_(encoder.attributes.linear.weight)
    encoder.init_weights()
    assert torch.count_nonzero(encoder.attributes.linear.weight[:3]) == 0
    assert torch.count_nonzero(encoder.attributes.linear.weight[3:]) > 0

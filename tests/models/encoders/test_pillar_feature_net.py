"""The pillar baseline's PillarFeatureNet against mmdet3d's definitions, written out in float64."""

import pytest
import torch

from rgd3d_plugin.models.encoders import PillarFeatureNet
from rgd3d_plugin.models.voxelization import Voxelization
from tests.models.pillar_helpers import PCR, VOXEL, random_points


def pfn_oracle(features, num_points, coors, net, legacy, with_distance, batch_stats):
    """mmdet3d's decorations and PFN layers from their definitions, float64, padded slots included in BN/max."""
    f = features.double()
    m, p, _ = f.shape
    real = (torch.arange(p)[None, :] < num_points[:, None]).double()[..., None]
    xyz = f[..., :3]
    mean = xyz.sum(1, keepdim=True) / num_points.double().view(-1, 1, 1)
    vs, lo = torch.tensor(VOXEL, dtype=torch.float64), torch.tensor(PCR[:3], dtype=torch.float64)
    centre = coors[:, [3, 2, 1]].double() * vs + vs / 2 + lo
    offset = xyz - centre[:, None, :]
    raw = torch.cat([offset, f[..., 3:]], 2) if legacy else f
    parts = [raw, xyz - mean, offset]
    if with_distance:
        parts.append((offset if legacy else xyz).norm(dim=2, keepdim=True))
    x = torch.cat(parts, 2) * real
    for layer in net.pfn_layers:
        y = x @ layer.linear.weight.double().T
        bn = layer.norm
        if batch_stats:
            mu, var = y.reshape(-1, y.shape[2]).mean(0), y.reshape(-1, y.shape[2]).var(0, unbiased=False)
        else:
            mu, var = bn.running_mean.double(), bn.running_var.double()
        y = torch.relu((y - mu) / torch.sqrt(var + bn.eps) * bn.weight.double() + bn.bias.double())
        pooled = y.max(1, keepdim=True).values
        x = pooled if layer.last_layer else torch.cat([y, pooled.expand_as(y)], 2)
    return x.squeeze(1)


@pytest.mark.parametrize("legacy, with_distance, feat_channels", [(True, False, [16]), (False, True, [8, 16]),
                                                                 (True, True, [16])])
@pytest.mark.parametrize("train", [False, True])
def test_pillar_feature_net_equals_oracle(legacy, with_distance, feat_channels, train):
    points = random_points(200, seed=2)
    voxels, coors, num = Voxelization(VOXEL, PCR, 5, 100)(points)
    coors = torch.nn.functional.pad(coors, (1, 0))
    torch.manual_seed(0)
    net = PillarFeatureNet(5, feat_channels, with_distance=with_distance, voxel_size=VOXEL, point_cloud_range=PCR,
                           legacy=legacy)
    for layer in net.pfn_layers:
        layer.norm.running_mean.uniform_(-0.5, 0.5)
        layer.norm.running_var.uniform_(0.5, 2.0)
        layer.norm.weight.data.uniform_(0.5, 1.5)
        layer.norm.bias.data.uniform_(-0.5, 0.5)
    before = voxels.clone()
    want = pfn_oracle(voxels, num, coors, net, legacy, with_distance, batch_stats=train)
    got = net.train(train)(voxels, num, coors, None, [{}])
    assert got.shape == (voxels.shape[0], feat_channels[-1])
    torch.testing.assert_close(got.double(), want, rtol=1e-4, atol=1e-4)
    assert torch.equal(voxels, before)  # unlike mmdet3d's legacy path, the input is not modified

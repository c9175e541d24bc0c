"""The pillar baseline against loops transcribed from mmcv / mmdet3d's definitions."""

import numpy as np
import pytest
import torch

from rgd3d_plugin.models.encoders import PillarFeatureNet
from rgd3d_plugin.models.scatters import PointPillarsScatter
from rgd3d_plugin.models.voxelization import Voxelization

PCR = [0.0, -2.0, -1.0, 4.0, 2.0, 1.0]
VOXEL = [0.5, 0.5, 2.0]


def voxelize_loop(points, voxel_size, pcr, max_points, max_voxels):
    """mmcv's sequential hard voxelization, point by point, in float32 as its kernel."""
    grid = [round((pcr[a + 3] - pcr[a]) / voxel_size[a]) for a in range(3)]
    index, voxels, coors = {}, [], []
    for p in points.numpy():
        c = [int(np.floor((np.float32(p[a]) - np.float32(pcr[a])) / np.float32(voxel_size[a]))) for a in range(3)]
        if any(c[a] < 0 or c[a] >= grid[a] for a in range(3)):
            continue
        key = (c[2], c[1], c[0])
        if key not in index:
            if len(voxels) >= max_voxels:
                continue
            index[key] = len(voxels)
            voxels.append([])
            coors.append(key)
        if len(voxels[index[key]]) < max_points:
            voxels[index[key]].append(p)
    dense = np.zeros((len(voxels), max_points, points.shape[1]), np.float32)
    for v, pts in enumerate(voxels):
        dense[v, :len(pts)] = pts
    return dense, np.array(coors, np.int32).reshape(-1, 3), np.array([len(v) for v in voxels], np.int32)


def random_points(n, seed=0):
    gen = torch.Generator().manual_seed(seed)
    xyz = torch.rand(n, 3, generator=gen) * torch.tensor([5.0, 5.0, 2.4]) - torch.tensor([0.5, 2.5, 1.2])
    return torch.cat([xyz, torch.randn(n, 2, generator=gen)], 1)  # some points outside PCR


@pytest.mark.parametrize("max_points, max_voxels", [(3, 1000), (2, 7), (64, 64)])
def test_voxelization_equals_mmcv_loop(max_points, max_voxels):
    points = random_points(300)
    layer = Voxelization(VOXEL, PCR, max_points, max_voxels)
    voxels, coors, num = layer(points)
    want = voxelize_loop(points, VOXEL, PCR, max_points, max_voxels)
    assert coors.dtype == num.dtype == torch.int32
    np.testing.assert_array_equal(voxels.numpy(), want[0])
    np.testing.assert_array_equal(coors.numpy(), want[1])
    np.testing.assert_array_equal(num.numpy(), want[2])


def test_voxelization_train_test_caps_and_empty():
    layer = Voxelization(VOXEL, PCR, 4, (5, 9))
    points = random_points(200, seed=1)
    assert layer.train()(points)[0].shape[0] == 5
    assert layer.eval()(points)[0].shape[0] == 9
    assert layer.grid_size == [8, 8, 1]
    voxels, coors, num = layer(torch.zeros(0, 5))
    assert voxels.shape == (0, 4, 5) and coors.shape == (0, 3) and num.shape == (0,)
    with pytest.raises(ValueError, match="max_num_points must be a positive int"):
        Voxelization(VOXEL, PCR, -1, 100)
    with pytest.raises(ValueError, match="max_voxels must be a positive int or a"):
        Voxelization(VOXEL, PCR, 4, (1, 2, 3))
    with pytest.raises(ValueError, match=r"points must be a Tensor \[N, C >= 3\]"):
        layer(torch.zeros(5, 2))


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


def test_pointpillars_scatter_equals_loop():
    gen = torch.Generator().manual_seed(3)
    coors = torch.tensor([[0, 0, 1, 2], [1, 0, 0, 0], [1, 0, 3, 4], [0, 0, 2, 4]], dtype=torch.int32)
    feats = torch.randn(4, 6, generator=gen)
    out = PointPillarsScatter(6, (4, 5))(feats, coors, torch.tensor(3))
    want = torch.zeros(3, 6, 4, 5)
    for (b, _, y, x), f in zip(coors.tolist(), feats):
        want[b, :, y, x] = f
    assert torch.equal(out, want)
    single = PointPillarsScatter(6, (4, 5))(feats[[0, 3]], coors[[0, 3]])
    assert torch.equal(single, want[:1])
    with pytest.raises(ValueError, match=r"voxel_features must be \[M, in_channels = 6\]"):
        PointPillarsScatter(6, (4, 5))(feats[:, :5], coors, 2)
    with pytest.raises(ValueError, match="batch_size must be a positive int"):
        PointPillarsScatter(6, (4, 5))(feats, coors, 0)

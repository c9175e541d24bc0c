"""The pillar baseline's PointPillarsScatter against a loop."""

import pytest
import torch

from rgd3d_plugin.models.scatters import PointPillarsScatter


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

"""GaussianSplatScatter: calls the splat op with the right geometry; batch_size forms; bad input."""
import pytest
import torch

from rgd3d_plugin.models.scatters import GaussianSplatScatter
from rgd3d_plugin.ops import bev_gaussian_splat
from rgd3d_plugin.structures import Gaussians

PCR = [0.0, -4.0, -2.0, 8.0, 4.0, 2.0]


def gaussians(n=30, channels=5, batch_size=2, seed=0):
    gen = torch.Generator().manual_seed(seed)
    means = torch.rand(n, 3, generator=gen) * torch.tensor([8.0, 8.0, 2.0]) - torch.tensor([0.0, 4.0, 1.0])
    rot = torch.nn.functional.normalize(torch.randn(n, 4, generator=gen), dim=1)
    return Gaussians(means, torch.rand(n, 3, generator=gen) * 0.5 + 0.1, rot, torch.ones(n),
                     torch.randn(n, channels, generator=gen), torch.randint(0, batch_size, (n,), generator=gen),
                     batch_size)


def test_scatter_is_the_splat_of_the_bev_range():
    g = gaussians()
    scatter = GaussianSplatScatter(5, (20, 16), PCR, eps2d=0.2)
    want = bev_gaussian_splat(*g[:6], 2, (0.0, -4.0, 8.0, 4.0), (20, 16), eps2d=0.2)
    assert torch.equal(scatter(g), want)
    assert torch.equal(scatter(g, None, 2), want)
    assert torch.equal(scatter(g, torch.zeros(4, 4), torch.tensor(2)), want)  # mmdet3d: coors, 0-dim tensor
    assert scatter(g, batch_size=3).shape == (3, 5, 20, 16)
    assert not scatter(g, batch_size=3)[2].any()
    alias = GaussianSplatScatter(5, (20, 16), pc_range=PCR, eps2d=0.2)
    assert torch.equal(alias(g), want)


def test_scatter_bad_input():
    scatter = GaussianSplatScatter(5, (20, 16), PCR)
    with pytest.raises(ValueError, match=r"gaussians.features must be \[N, in_channels = 5\]"):
        scatter(gaussians(channels=4))
    with pytest.raises(TypeError, match="gaussians must be rgd3d_plugin.structures.Gaussians"):
        scatter(torch.zeros(3, 5))
    with pytest.raises(ValueError, match="batch_size must be an int or a 0-dim tensor"):
        scatter(gaussians(), batch_size=torch.tensor([1, 2]))
    with pytest.raises(ValueError, match="point_cloud_range must have 6 values"):
        GaussianSplatScatter(5, (20, 16), [0, 0, 1, 1])
    with pytest.raises(ValueError, match=r"output_shape must be \(H, W\)"):
        GaussianSplatScatter(5, (20,), PCR)

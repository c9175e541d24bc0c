"""radius_neighbors on CUDA: the same pairs as the CPU backend (skipped without a GPU and the CUDA build)."""
import pytest
import torch

from rgd3d_plugin.ops import radius_neighbors

pytestmark = pytest.mark.needs_cuda


@pytest.mark.parametrize("n, radius, dtype", [(1, 0.3, torch.float32), (500, 0.3, torch.float32),
                                              (5000, 0.5, torch.float64), (100_000, 0.32, torch.float32)])
def test_cuda_equals_cpu(n, radius, dtype):
    gen = torch.Generator().manual_seed(n)
    side = max(1.0, (n / 2000) ** (1 / 3))
    xyz = (torch.rand(n, 3, generator=gen) * torch.tensor([20.0, 20.0, 3.0]) * side).to(dtype)
    batch = torch.randint(0, 3, (n,), generator=gen)
    want = radius_neighbors(xyz, batch, radius, backend="cpu")
    got = radius_neighbors(xyz.cuda(), batch.cuda(), radius)
    assert got[0].is_cuda
    assert torch.equal(got[0].cpu(), want[0]) and torch.equal(got[1].cpu(), want[1])
    again = radius_neighbors(xyz.cuda(), batch.cuda(), radius)
    assert torch.equal(again[0], got[0]) and torch.equal(again[1], got[1])


def test_cuda_empty_and_bad_input():
    empty = radius_neighbors(torch.empty(0, 3, device="cuda"), torch.empty(0, dtype=torch.long, device="cuda"), 0.3)
    assert empty[0].shape == (0,) and empty[0].is_cuda
    with pytest.raises(ValueError, match="batch_idx is on cpu but xyz is on cuda"):
        radius_neighbors(torch.rand(4, 3, device="cuda"), torch.zeros(4, dtype=torch.long), 0.3)
    bad = torch.rand(4, 3, device="cuda")
    bad[1, 1] = float("inf")
    with pytest.raises(ValueError, match="xyz contains NaN or Inf"):
        radius_neighbors(bad, None, 0.3)


def test_encoder_on_cuda_matches_cpu():
    from rgd3d_plugin.models.encoders import PointGaussianEncoder
    torch.manual_seed(0)
    encoder = PointGaussianEncoder(7, 16)
    frames = [torch.rand(300, 7) * 5, torch.rand(120, 7) * 5]
    want = encoder(points=frames)
    got = encoder.cuda()(points=[f.cuda() for f in frames])
    for a, b in zip(want[:5], got[:5]):
        torch.testing.assert_close(b.cpu(), a, rtol=1e-4, atol=1e-4)

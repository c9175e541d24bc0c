"""circle_nms on CUDA: the same masks as the CPU backend (skipped without a GPU and the CUDA build)."""
import pytest
import torch

from rgd3d_plugin.ops.circle_nms import circle_nms

pytestmark = pytest.mark.needs_cuda


@pytest.mark.parametrize("b, k, dtype", [(1, 1, torch.float32), (3, 350, torch.float32), (2, 1000, torch.float64),
                                         (64, 600, torch.float32)])
def test_cuda_equals_cpu(b, k, dtype):
    gen = torch.Generator().manual_seed(b * k)
    centers = (torch.rand(b, k, 2, generator=gen, dtype=torch.float64) * 12).to(dtype)
    centers[:, k // 2] = centers[:, 0]  # a duplicate of the first candidate
    valid = torch.rand(b, k, generator=gen) > 0.15
    for thresh, post in ((0.25, 83), (0.85, 2000), (4.0, 3), (1.0, 0)):
        want = circle_nms(centers, valid, thresh, post, backend="cpu")
        got = circle_nms(centers.cuda(), valid.cuda(), thresh, post)
        assert got.is_cuda and torch.equal(got.cpu(), want), (thresh, post)


def test_cuda_empty_and_bad_input():
    out = circle_nms(torch.zeros(2, 0, 2, device="cuda"), torch.ones(2, 0, dtype=torch.bool, device="cuda"), 1.0, 5)
    assert out.shape == (2, 0) and out.is_cuda
    with pytest.raises(ValueError, match="valid is on cpu but centers is on cuda"):
        circle_nms(torch.zeros(1, 3, 2, device="cuda"), torch.ones(1, 3, dtype=torch.bool), 1.0, 5)

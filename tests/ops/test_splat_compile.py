"""bev_gaussian_splat under gradcheck, torch.library.opcheck and torch.compile; edge sizes and layouts."""
import pytest
import torch

from rgd3d_plugin.ops import bev_gaussian_splat

RANGE, SHAPE = (0.0, -2.0, 4.0, 2.0), (8, 8)  # 0.5 m pixels


def gaussians(n=6, channels=3, dtype=torch.float64, seed=0, batch_size=2):
    gen = torch.Generator().manual_seed(seed)
    means = torch.rand(n, 3, generator=gen, dtype=torch.float64) * torch.tensor([4.0, 4.0, 2.0])
    means = means - torch.tensor([0.0, 2.0, 1.0])
    scales = 0.2 + 0.5 * torch.rand(n, 3, generator=gen, dtype=torch.float64)
    rotations = torch.randn(n, 4, generator=gen, dtype=torch.float64)
    opacities = 0.3 + 0.6 * torch.rand(n, generator=gen, dtype=torch.float64)
    features = torch.randn(n, channels, generator=gen, dtype=torch.float64)
    batch_idx = torch.randint(0, batch_size, (n,), generator=gen)
    return [t.to(dtype) for t in (means, scales, rotations, opacities, features)], batch_idx


@pytest.mark.parametrize("backend", ["cpu", "torch"])
def test_gradcheck_float64(backend):
    floats, batch_idx = gaussians()
    leaves = [t.clone().requires_grad_() for t in floats]

    def fn(means, scales, rotations, opacities, features):
        return bev_gaussian_splat(means, scales, rotations, opacities, features, batch_idx, 2, RANGE, SHAPE,
                                  backend=backend)

    assert torch.autograd.gradcheck(fn, leaves, eps=1e-6, atol=1e-6, rtol=1e-5)


def _op_args(dtype=torch.float32, requires_grad=False):
    floats, batch_idx = gaussians(dtype=dtype)
    means, scales, rotations, opacities, features = floats
    from rgd3d_plugin.ops.bev_gaussian_projection import project_gaussians_bev
    means2d, cov2d = project_gaussians_bev(means, scales, rotations, RANGE, SHAPE, 0.3)
    tensors = [means2d.detach(), cov2d.detach(), opacities, features]
    tensors = [t.clone().requires_grad_(requires_grad) for t in tensors]
    return (*tensors, means.clone(), batch_idx, 2, SHAPE[0], SHAPE[1], 1 / 255, 0.99, 1e-4)


@pytest.mark.parametrize("requires_grad", [False, True])
def test_opcheck_forward(requires_grad):
    torch.library.opcheck(torch.ops.rgd3d_plugin._bev_gaussian_splat_fwd, _op_args(requires_grad=requires_grad))


def test_opcheck_backward():
    args = _op_args()
    out, final_t, n_contrib = torch.ops.rgd3d_plugin._bev_gaussian_splat_fwd(*args)
    bwd_args = (torch.randn_like(out), *args[:6], final_t, n_contrib, *args[6:11])
    torch.library.opcheck(torch.ops.rgd3d_plugin._bev_gaussian_splat_bwd, bwd_args)


class Splatter(torch.nn.Module):
    def forward(self, means, scales, rotations, opacities, features, batch_idx):
        return bev_gaussian_splat(means, scales, rotations, opacities, features, batch_idx, 2, RANGE, SHAPE).relu()


def test_torch_compile_fullgraph_forward_and_backward():
    torch._dynamo.reset()
    floats, batch_idx = gaussians(dtype=torch.float32, channels=4)
    eager_leaves = [t.clone().requires_grad_() for t in floats]
    compiled_leaves = [t.clone().requires_grad_() for t in floats]
    module = Splatter()
    eager = module(*eager_leaves, batch_idx)
    compiled = torch.compile(module, fullgraph=True, backend="aot_eager")(*compiled_leaves, batch_idx)
    torch.testing.assert_close(compiled, eager)
    eager.sum().backward()
    compiled.sum().backward()
    for a, b in zip(compiled_leaves, eager_leaves):
        torch.testing.assert_close(a.grad, b.grad)


@pytest.mark.slow
def test_torch_compile_inductor():
    torch._dynamo.reset()
    floats, batch_idx = gaussians(dtype=torch.float32, channels=4)
    leaves = [t.clone().requires_grad_() for t in floats]
    compiled = torch.compile(Splatter(), fullgraph=True)(*leaves, batch_idx)
    torch.testing.assert_close(compiled, Splatter()(*floats, batch_idx))
    compiled.sum().backward()
    assert all(t.grad is not None for t in leaves)


@pytest.mark.parametrize("backend", ["cpu", "torch"])
def test_no_gaussians_gives_zeros_and_empty_gradients(backend):
    floats, batch_idx = gaussians(n=0, channels=5)
    leaves = [t.requires_grad_() for t in floats]
    out = bev_gaussian_splat(*leaves, batch_idx, 3, RANGE, SHAPE, backend=backend)
    assert out.shape == (3, 5, *SHAPE) and torch.count_nonzero(out) == 0
    grads = torch.autograd.grad(out.sum(), leaves, allow_unused=True, materialize_grads=True)
    assert [tuple(g.shape) for g in grads] == [(0, 3), (0, 3), (0, 4), (0,), (0, 5)]


@pytest.mark.parametrize("backend", ["cpu", "torch"])
def test_gaussians_wholly_outside_the_map_give_zeros_and_zero_gradients(backend):
    floats, batch_idx = gaussians(n=4)
    floats[0][:, 0] += 50.0  # 50 m beyond xmax, far past any support
    leaves = [t.clone().requires_grad_() for t in floats]
    out = bev_gaussian_splat(*leaves, batch_idx, 2, RANGE, SHAPE, backend=backend)
    assert torch.count_nonzero(out) == 0
    grads = torch.autograd.grad((out * torch.randn_like(out)).sum(), leaves, allow_unused=True,
                                materialize_grads=True)
    assert all(torch.count_nonzero(g) == 0 for g in grads)


@pytest.mark.parametrize("backend", ["cpu", "torch"])
def test_non_contiguous_inputs(backend):
    floats, batch_idx = gaussians(n=7, channels=6)
    # The same values through strided views: every other row of a wider tensor, transposed storage, a step slice.
    strided = [torch.stack([t, torch.full_like(t, 9.0)], dim=1)[:, 0] for t in floats[:3]]
    strided.append(torch.stack([floats[3], floats[3]], dim=1)[:, 1])
    strided.append(floats[4].T.contiguous().T)
    strided_idx = torch.stack([batch_idx, batch_idx], dim=1)[:, 0]
    assert not any(t.is_contiguous() for t in strided + [strided_idx])
    out = bev_gaussian_splat(*strided, strided_idx, 2, RANGE, SHAPE, backend=backend)
    torch.testing.assert_close(out, bev_gaussian_splat(*floats, batch_idx, 2, RANGE, SHAPE, backend=backend),
                               rtol=0, atol=0)


def test_backward_accepts_a_non_contiguous_cotangent():
    floats, batch_idx = gaussians(n=5)
    leaves = [t.clone().requires_grad_() for t in floats]
    out = bev_gaussian_splat(*leaves, batch_idx, 2, RANGE, SHAPE)
    cotangent = torch.randn(2, *SHAPE, 3, dtype=torch.float64).permute(0, 3, 1, 2)
    grads = torch.autograd.grad(out, leaves, cotangent, retain_graph=True)
    expected = torch.autograd.grad(out, leaves, cotangent.contiguous())
    for a, b in zip(grads, expected):
        torch.testing.assert_close(a, b, rtol=0, atol=0)

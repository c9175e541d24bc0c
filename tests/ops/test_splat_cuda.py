"""CUDA backend of bev_gaussian_splat against the compiled CPU backend (run by dev/gpu_check.sh on a GPU)."""
import pytest
import torch

from rgd3d_plugin.ops import bev_gaussian_splat

pytestmark = pytest.mark.needs_cuda

RANGE, SHAPE = (0.0, -12.8, 25.6, 12.8), (160, 160)


def gaussians(n, channels, batch_size, seed=0, items=None):
    gen = torch.Generator().manual_seed(seed)
    means = torch.rand(n, 3, generator=gen) * torch.tensor([27.0, 27.0, 4.0]) - torch.tensor([0.7, 13.5, 2.0])
    items = torch.tensor(items if items is not None else range(batch_size))
    return [means, 0.1 + 0.6 * torch.rand(n, 3, generator=gen), torch.randn(n, 4, generator=gen),
            0.2 + 0.8 * torch.rand(n, generator=gen), torch.randn(n, channels, generator=gen),
            items[torch.randint(len(items), (n,), generator=gen)]]


def run(tensors, batch_size, device, backend):
    *floats, batch_idx = [t.to(device) for t in tensors]
    leaves = [t.clone().requires_grad_() for t in floats]
    out = bev_gaussian_splat(*leaves, batch_idx, batch_size, RANGE, SHAPE, backend=backend)
    cotangent = torch.randn(out.shape, generator=torch.Generator().manual_seed(9)).to(device)
    grads = torch.autograd.grad((out * cotangent).sum(), leaves)
    return out.cpu(), [g.cpu() for g in grads]


def assert_rel(got, want, tol, what):
    scale = max(float(want.abs().max()), 1e-12)
    err = float((got - want).abs().max()) / scale
    assert err <= tol, f"{what}: relative error {err:.2e} > {tol}"


@pytest.mark.parametrize("channels", [1, 3, 64, 100])
@pytest.mark.parametrize("n", [0, 1, 400])
def test_cuda_matches_cpu(n, channels):
    tensors = gaussians(n, channels, 3, items=[0, 2])  # batch item 1 empty
    out_cpu, grads_cpu = run(tensors, 3, "cpu", "cpu")
    out_gpu, grads_gpu = run(tensors, 3, "cuda", "cuda")
    assert_rel(out_gpu, out_cpu, 1e-5, "forward")
    assert torch.count_nonzero(out_gpu[1]) == 0
    for name, a, b in zip(["means", "scales", "rotations", "opacities", "features"], grads_gpu, grads_cpu):
        if n:
            assert_rel(a, b, 1e-4, name)


def test_cuda_non_contiguous_inputs_and_side_stream():
    tensors = gaussians(300, 8, 2)
    *floats, batch_idx = [t.cuda() for t in tensors]
    strided = [torch.stack([t, t], dim=1)[:, 0] for t in floats]
    expected = bev_gaussian_splat(*floats, batch_idx, 2, RANGE, SHAPE)
    stream = torch.cuda.Stream()
    with torch.cuda.stream(stream):
        out = bev_gaussian_splat(*strided, batch_idx, 2, RANGE, SHAPE)
    stream.synchronize()
    torch.testing.assert_close(out, expected, rtol=0, atol=0)


def test_cuda_backward_reports_non_determinism():
    tensors = gaussians(50, 4, 1)
    *floats, batch_idx = [t.cuda() for t in tensors]
    leaves = [t.clone().requires_grad_() for t in floats]
    torch.use_deterministic_algorithms(True)
    try:
        out = bev_gaussian_splat(*leaves, batch_idx, 1, RANGE, SHAPE, backend="cuda")
        with pytest.raises(RuntimeError, match="atomicAdd"):
            out.sum().backward()
        # 'auto' takes the deterministic torch reference instead.
        bev_gaussian_splat(*leaves, batch_idx, 1, RANGE, SHAPE).sum().backward()
        assert all(t.grad is not None for t in leaves)
    finally:
        torch.use_deterministic_algorithms(False)


def test_cuda_is_float32_only():
    *floats, batch_idx = [t.cuda() for t in gaussians(5, 2, 1)]
    with pytest.raises(TypeError, match="float32 only"):
        bev_gaussian_splat(*[t.double() for t in floats], batch_idx, 1, RANGE, SHAPE, backend="cuda")


def test_cuda_opcheck():
    *floats, batch_idx = [t.cuda() for t in gaussians(60, 4, 2)]
    from rgd3d_plugin.ops.bev_gaussian_projection import project_gaussians_bev
    means2d, cov2d = project_gaussians_bev(floats[0], floats[1], floats[2], RANGE, SHAPE, 0.3)
    args = (means2d, cov2d, floats[3].requires_grad_(), floats[4].requires_grad_(), floats[0].clone(),
            batch_idx, 2, SHAPE[0], SHAPE[1], 1 / 255, 0.99, 1e-4)
    # test_autograd_registration compares against itself; the atomics keep results equal to within rounding.
    torch.library.opcheck(torch.ops.rgd3d_plugin._bev_gaussian_splat_fwd, args,
                          test_utils=("test_schema", "test_faketensor", "test_aot_dispatch_static"))


def test_cuda_tie_order_matches_cpu_and_ignores_input_order():
    # Heights and x on coarse grids, as real radar frames have (TJ4D: 16 to 18 points per z value), distinct
    # positions: the two CUB passes must give the CPU's order (z descending, x, then y ascending).
    tensors = gaussians(600, 8, 2, seed=4)
    tensors[0][:, 2] = torch.round(tensors[0][:, 2] * 2) / 2
    tensors[0][:, 0] = torch.round(tensors[0][:, 0])
    assert len({tuple(p) for p in tensors[0].tolist()}) == 600
    out_cpu, grads_cpu = run(tensors, 2, "cpu", "cpu")
    out_gpu, grads_gpu = run(tensors, 2, "cuda", "cuda")
    assert_rel(out_gpu, out_cpu, 1e-5, "forward")
    for name, a, b in zip(["means", "scales", "rotations", "opacities", "features"], grads_gpu, grads_cpu):
        assert_rel(a, b, 1e-4, name)
    perm = torch.randperm(600, generator=torch.Generator().manual_seed(5))
    out_perm, _ = run([t[perm] for t in tensors], 2, "cuda", "cuda")
    assert torch.equal(out_perm, out_gpu)  # the forward is deterministic: the same arithmetic in the same order


def test_cuda_batch_idx_out_of_range_raises_like_cpu():
    *floats, batch_idx = [t.cuda() for t in gaussians(20, 2, 2)]
    batch_idx[7] = 2
    with pytest.raises(ValueError, match=r"batch_idx\[7\] = 2 is outside \[0, 2\)"):
        bev_gaussian_splat(*floats, batch_idx, 2, RANGE, SHAPE, backend="cuda", check_values=False)

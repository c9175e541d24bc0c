"""Property tests of bev_gaussian_splat (hypothesis) and determinism of the CPU backend."""
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from rgd3d_plugin.ops import bev_gaussian_splat
from tests.ops.cpu_capabilities import splat_workload

RANGE, SHAPE = (-3.0, -2.0, 3.0, 2.5), (9, 12)  # 0.5 m pixels


@st.composite
def gaussians(draw, max_n=10, channels=2):
    """Valid Gaussians of any size, pose and opacity, including ones far off the map."""
    n = draw(st.integers(0, max_n))
    finite = dict(allow_nan=False, allow_infinity=False)
    def floats(count, lo, hi):
        return torch.tensor(draw(st.lists(st.floats(lo, hi, **finite), min_size=count, max_size=count)),
                            dtype=torch.float64)
    means = floats(3 * n, -20, 20).view(n, 3)
    scales = torch.exp(floats(3 * n, -9, 4)).view(n, 3)  # 1e-4 m to 55 m
    rotations = floats(4 * n, -1, 1).view(n, 4)
    rotations[(rotations.abs().sum(1) < 1e-3), 0] = 1.0  # no all-zero quaternion
    opacities = floats(n, 1e-6, 1.0)
    features = floats(channels * n, -1e3, 1e3).view(n, channels)
    batch_idx = torch.tensor(draw(st.lists(st.integers(0, 1), min_size=n, max_size=n)), dtype=torch.long)
    return means, scales, rotations, opacities, features, batch_idx


@settings(max_examples=40, deadline=None)
@given(gaussians(channels=1), st.sampled_from(["cpu", "torch"]))
def test_weights_sum_to_at_most_one(g, backend):
    means, scales, rotations, opacities, _, batch_idx = g
    ones = torch.ones(len(means), 1, dtype=torch.float64)
    total = bev_gaussian_splat(means, scales, rotations, opacities, ones, batch_idx, 2, RANGE, SHAPE,
                               backend=backend)
    assert total.min() >= 0 and total.max() <= 1 + 1e-12


@settings(max_examples=40, deadline=None)
@given(gaussians())
def test_output_and_gradients_finite_for_valid_gaussians(g):
    *floats, batch_idx = g
    leaves = [t.float().requires_grad_() for t in floats]
    out = bev_gaussian_splat(*leaves, batch_idx, 2, RANGE, SHAPE)
    assert torch.isfinite(out).all()
    if len(batch_idx):
        grads = torch.autograd.grad(out.square().sum(), leaves)
        assert all(torch.isfinite(t).all() for t in grads)


@st.composite
def tied_gaussians(draw, max_n=72, channels=3):
    """Gaussians at distinct positions (x, y, z) with many exact ties: z from 2 values (-0 equals +0), and half the
    examples with at least 40 Gaussians in 2 frames, so about 10 to 18 per z value and frame, as TJ4D frames have
    16 to 18 points per z value; x from 4 values, so that x and then y must break the ties."""
    z_values = st.sampled_from([0.0, -0.0, 0.5])
    x_values = st.sampled_from([-1.0, 0.0, 0.5, 1.75])
    y_values = st.floats(-2.5, 3.0, allow_nan=False, allow_infinity=False) | st.sampled_from([0.0, 1.0])
    # unique: no two share a position (0.0 == -0.0, so those count as one position too)
    min_n = draw(st.sampled_from([1, 40]))  # hypothesis draws short lists unless told otherwise
    positions = draw(st.lists(st.tuples(x_values, y_values, z_values), min_size=min_n, max_size=max_n, unique=True))
    n = len(positions)
    gen = torch.Generator().manual_seed(draw(st.integers(0, 2 ** 31 - 1)))
    means = torch.tensor(positions, dtype=torch.float64)
    return [means, 0.2 + 0.5 * torch.rand(n, 3, generator=gen, dtype=torch.float64),
            torch.randn(n, 4, generator=gen, dtype=torch.float64),
            0.3 + 0.7 * torch.rand(n, generator=gen, dtype=torch.float64),
            torch.randn(n, channels, generator=gen, dtype=torch.float64),
            torch.randint(0, 2, (n,), generator=gen)]


def _splat_and_grads(tensors, backend, cotangent):
    *floats, batch_idx = tensors
    leaves = [t.clone().requires_grad_() for t in floats]
    out = bev_gaussian_splat(*leaves, batch_idx, 2, RANGE, SHAPE, backend=backend)
    return out.detach(), torch.autograd.grad((out * cotangent).sum(), leaves, allow_unused=True,
                                             materialize_grads=True)


@settings(max_examples=60, deadline=None)
@given(tied_gaussians(), st.randoms(use_true_random=False))
def test_any_permutation_of_distinct_positions_gives_the_same_map_and_gradients(g, rnd):
    n = len(g[-1])
    perm = torch.tensor(rnd.sample(range(n), n), dtype=torch.long)
    inverse = torch.argsort(perm)
    cotangent = torch.randn(2, 3, *SHAPE, dtype=torch.float64, generator=torch.Generator().manual_seed(n))
    outs = {}
    for backend in ("cpu", "torch"):
        out, grads = _splat_and_grads(g, backend, cotangent)
        out_p, grads_p = _splat_and_grads([t[perm] for t in g], backend, cotangent)
        # The compositing order depends only on the Gaussians' own values, so every pixel does the same
        # arithmetic in the same order: bit-identical maps and (permuted back) gradients.
        assert torch.equal(out_p, out), backend
        for name, a, b in zip(("means", "scales", "rotations", "opacities", "features"), grads_p, grads):
            assert torch.equal(a[inverse], b), f"{backend}: gradient of {name}"
        outs[backend] = out, grads
    (cpu, cpu_grads), (ref, ref_grads) = outs["cpu"], outs["torch"]
    torch.testing.assert_close(cpu, ref, rtol=1e-9, atol=1e-9 * max(1.0, float(ref.abs().max())))
    for a, b in zip(cpu_grads, ref_grads):
        torch.testing.assert_close(a, b, rtol=1e-7, atol=1e-9 * max(1.0, float(b.abs().max())))


@settings(max_examples=25, deadline=None)
@given(gaussians(max_n=8, channels=3))
def test_cpu_and_torch_backends_agree(g):
    *floats, batch_idx = g
    floats[0][:, 2] = torch.arange(len(batch_idx), dtype=torch.float64)  # keep ties out of the log-sum path
    out = bev_gaussian_splat(*floats, batch_idx, 2, RANGE, SHAPE, backend="cpu")
    ref = bev_gaussian_splat(*floats, batch_idx, 2, RANGE, SHAPE, backend="torch")
    torch.testing.assert_close(out, ref, rtol=1e-9, atol=1e-9 * max(1.0, float(ref.abs().max())))


def test_cpu_backend_is_deterministic_across_runs_and_thread_counts():
    out_a, grads_a = splat_workload(2)
    out_b, grads_b = splat_workload(2)
    out_c, grads_c = splat_workload(1)
    assert torch.equal(out_a, out_b) and torch.equal(out_a, out_c)
    for a, b, c in zip(grads_a, grads_b, grads_c):
        assert torch.equal(a, b) and torch.equal(a, c)

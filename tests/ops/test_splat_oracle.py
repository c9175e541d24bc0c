"""Compiled CPU and torch backends of bev_gaussian_splat against the float64 loop oracle: forward and gradients.

Every test runs once per CPU code path this machine has (baseline and AVX2, see cpu_capabilities.py).
"""
import pytest
import torch

from rgd3d_plugin.ops import bev_gaussian_splat, build_info
from tests.ops.cpu_capabilities import runnable_capabilities
from tests.ops.splat_oracle import oracle_splat

BEV_RANGE = (-2.0, -1.0, 2.0, 1.5)  # 0.25 m pixels on a 10 x 16 map
BEV_SHAPE = (10, 16)
BACKENDS = ["cpu", "torch"]


@pytest.fixture(autouse=True, params=runnable_capabilities())
def cpu_capability(request, monkeypatch):
    """Runs the test on one CPU code path of the compiled backend."""
    monkeypatch.setenv("RGD3D_CPU_CAPABILITY", request.param)
    assert build_info()["cpu_capability"] == request.param
    return request.param


def random_gaussians(n, channels, batch_size, seed, dtype=torch.float64, items=None, bev_range=BEV_RANGE):
    """Gaussians over and around the map (some partly or wholly outside), moderate sizes, random order."""
    gen = torch.Generator().manual_seed(seed)
    lo = torch.tensor([bev_range[0] - 0.6, bev_range[1] - 0.6, -1.0])
    hi = torch.tensor([bev_range[2] + 0.6, bev_range[3] + 0.6, 1.0])
    means = lo + (hi - lo) * torch.rand(n, 3, generator=gen, dtype=torch.float64)
    scales = 0.08 + 0.4 * torch.rand(n, 3, generator=gen, dtype=torch.float64)
    rotations = torch.randn(n, 4, generator=gen, dtype=torch.float64)
    opacities = 0.2 + 0.8 * torch.rand(n, generator=gen, dtype=torch.float64)
    features = torch.randn(n, channels, generator=gen, dtype=torch.float64)
    items = torch.tensor(items if items is not None else range(batch_size))
    batch_idx = items[torch.randint(len(items), (n,), generator=gen)]
    return [t.to(dtype) for t in (means, scales, rotations, opacities, features)] + [batch_idx]


def oracle_of(tensors, batch_size, bev_range=BEV_RANGE, bev_shape=BEV_SHAPE, **kwargs):
    *floats, batch_idx = tensors
    return oracle_splat(*[t.double() for t in floats], batch_idx, batch_size, bev_range, bev_shape, **kwargs)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("channels", [1, 3, 64, 100])
def test_forward_matches_oracle_float32(backend, channels):
    # Batch item 1 of 3 is empty: its map must be all zeros.
    tensors = random_gaussians(14, channels, 3, seed=channels, dtype=torch.float32, items=[0, 2])
    out = bev_gaussian_splat(*tensors, 3, BEV_RANGE, BEV_SHAPE, backend=backend)
    expected = oracle_of(tensors, 3)
    assert out.shape == (3, channels, *BEV_SHAPE) and out.dtype == torch.float32 and out.is_contiguous()
    assert expected.abs().amax() > 0.5 and (expected[0] != 0).float().mean() > 0.3  # a non-trivial case
    torch.testing.assert_close(out.double(), expected, rtol=1e-5, atol=1e-5)
    assert torch.count_nonzero(out[1]) == 0


@pytest.mark.parametrize("channels", [5, 64])
def test_forward_matches_oracle_float32_on_partial_tiles(channels):
    # 21 x 37 pixels: 2 x 3 tiles, the last tile row 5 pixels tall and the last tile column 5 wide, and map
    # rows that are not 64-byte aligned, so the kernel's partial-row stores and its channel tail (C % 4) run.
    bev_range, bev_shape = (-4.625, -2.625, 4.625, 2.625), (21, 37)  # 0.25 m pixels
    tensors = random_gaussians(60, channels, 2, seed=7, dtype=torch.float32, bev_range=bev_range)
    out = bev_gaussian_splat(*tensors, 2, bev_range, bev_shape, backend="cpu")
    expected = oracle_of(tensors, 2, bev_range, bev_shape)
    assert (expected[:, :, :, 32:] != 0).float().mean() > 0.3 and (expected[:, :, 16:] != 0).float().mean() > 0.3
    torch.testing.assert_close(out.double(), expected, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("backend", BACKENDS)
def test_gradients_match_oracle_float64(backend):
    tensors = random_gaussians(9, 3, 2, seed=7)
    *floats, batch_idx = tensors
    leaves = [t.clone().requires_grad_() for t in floats]
    cotangent = torch.randn(2, 3, *BEV_SHAPE, dtype=torch.float64, generator=torch.Generator().manual_seed(1))
    out = bev_gaussian_splat(*leaves, batch_idx, 2, BEV_RANGE, BEV_SHAPE, backend=backend)
    grads = torch.autograd.grad((out * cotangent).sum(), leaves)
    ref_leaves = [t.clone().requires_grad_() for t in floats]
    ref = oracle_splat(*ref_leaves, batch_idx, 2, BEV_RANGE, BEV_SHAPE)
    ref_grads = torch.autograd.grad((ref * cotangent).sum(), ref_leaves, allow_unused=True)
    torch.testing.assert_close(out, ref, rtol=1e-10, atol=1e-10)
    names = ["means", "scales", "rotations", "opacities", "features"]
    for name, got, want in zip(names, grads, ref_grads):
        want = torch.zeros_like(got) if want is None else want
        torch.testing.assert_close(got, want, rtol=1e-8, atol=1e-9, msg=lambda m: f"{name}: {m}")
    assert torch.count_nonzero(grads[0][:, 2]) == 0  # z only orders
    assert all(torch.count_nonzero(g) > 0 for g in grads)


def test_float32_gradients_close_to_float64_oracle():
    tensors = random_gaussians(9, 5, 1, seed=11, dtype=torch.float32)
    *floats, batch_idx = tensors
    leaves = [t.clone().requires_grad_() for t in floats]
    cotangent = torch.randn(1, 5, *BEV_SHAPE, generator=torch.Generator().manual_seed(2))
    out = bev_gaussian_splat(*leaves, batch_idx, 1, BEV_RANGE, BEV_SHAPE, backend="cpu")
    grads = torch.autograd.grad((out * cotangent).sum(), leaves)
    ref_leaves = [t.double().requires_grad_() for t in floats]
    ref = oracle_splat(*ref_leaves, batch_idx, 1, BEV_RANGE, BEV_SHAPE)
    ref_grads = torch.autograd.grad((ref * cotangent.double()).sum(), ref_leaves, allow_unused=True)
    for got, want in zip(grads, ref_grads):
        want = torch.zeros_like(got, dtype=torch.float64) if want is None else want
        torch.testing.assert_close(got.double(), want, rtol=1e-4, atol=1e-4 * float(want.abs().max()))


@pytest.mark.parametrize("backend", BACKENDS)
def test_equal_heights_match_oracle(backend):
    tensors = random_gaussians(8, 2, 1, seed=3)
    tensors[0][:, 2] = 0.25
    tensors[0][4:, 0] = tensors[0][:4, 0]  # equal x too: y decides
    out = bev_gaussian_splat(*tensors, 1, BEV_RANGE, BEV_SHAPE, backend=backend)
    torch.testing.assert_close(out, oracle_of(tensors, 1), rtol=1e-10, atol=1e-10)
    # Reversing the input leaves the compositing order, and so the map, as it was.
    flipped = [t.flip(0) for t in tensors]
    assert torch.equal(bev_gaussian_splat(*flipped, 1, BEV_RANGE, BEV_SHAPE, backend=backend), out)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("axis", [0, 1])
def test_equal_heights_composite_by_x_then_y_closed_form(backend, axis):
    # Three isotropic opacity-0.6 Gaussians at one height, 0.1 m apart along x (axis 0; y equal) or along y
    # (axis 1; x equal) around pixel (2, 3) of a 1 m grid, given in the order 2, 0, 1.
    # alpha_k = 0.6 exp(-d_k² / 2σ²) with σ² = s² + eps2d, and they composite by ascending x (then y):
    # F = a0 f0 + (1 - a0) a1 f1 + (1 - a0)(1 - a1) a2 f2.
    s, eps2d, o = 0.5, 0.3, 0.6
    offsets = torch.tensor([-0.1, 0.0, 0.1], dtype=torch.float64)
    means = torch.tensor([[3.5, 2.5, 1.0]] * 3, dtype=torch.float64)
    means[:, axis] += offsets
    features = (torch.tensor([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]], dtype=torch.float64)
                * torch.tensor([[1.0], [10.0], [100.0]]))
    alpha = o * torch.exp(-offsets ** 2 / (2 * (s * s + eps2d)))
    weights = torch.stack([alpha[0], (1 - alpha[0]) * alpha[1], (1 - alpha[0]) * (1 - alpha[1]) * alpha[2]])
    expected = (weights[:, None] * features).sum(0)
    given = torch.tensor([2, 0, 1])
    pixel = bev_gaussian_splat(means[given], torch.full((3, 3), s, dtype=torch.float64),
                               torch.tensor([[1.0, 0, 0, 0]] * 3, dtype=torch.float64),
                               torch.full((3,), o, dtype=torch.float64), features[given],
                               torch.zeros(3, dtype=torch.long), 1, (0, 0, 8, 6), (6, 8), eps2d=eps2d,
                               backend=backend)[0, :, 2, 3]
    torch.testing.assert_close(pixel, expected, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_stacked_gaussians_closed_form(backend):
    # Three opacity-0.5 Gaussians centred on pixel (2, 3) of a 1 m grid: alpha = 0.5 there exactly.
    # Heights 3 > 2 > 1 give F = 0.5 f0 + 0.25 f1 + 0.125 f2; with t_min = 0.2 the third would take T to
    # 0.125 < 0.2, so compositing stops before it.
    n = 3
    means = torch.tensor([[3.5, 2.5, 1.0], [3.5, 2.5, 3.0], [3.5, 2.5, 2.0]], dtype=torch.float64)
    scales = torch.full((n, 3), 0.3, dtype=torch.float64)
    rotations = torch.tensor([[1.0, 0, 0, 0]] * n, dtype=torch.float64)
    opacities = torch.full((n,), 0.5, dtype=torch.float64)
    features = torch.tensor([[1.0, 0], [10.0, 1], [100.0, 2]], dtype=torch.float64)
    args = (means, scales, rotations, opacities, features, torch.zeros(n, dtype=torch.long), 1, (0, 0, 8, 6), (6, 8))
    pixel = bev_gaussian_splat(*args, backend=backend)[0, :, 2, 3]
    torch.testing.assert_close(pixel, 0.5 * features[1] + 0.25 * features[2] + 0.125 * features[0])
    pixel = bev_gaussian_splat(*args, t_min=0.2, backend=backend)[0, :, 2, 3]
    torch.testing.assert_close(pixel, 0.5 * features[1] + 0.25 * features[2])


@pytest.mark.parametrize("backend", BACKENDS)
def test_single_gaussian_closed_form_and_support(backend):
    # One isotropic Gaussian at pixel (4, 5) of a 1 m grid: Σ2d = (s² + eps2d) I, alpha = o exp(-d²/2σ²)
    # inside the square of half-side ceil(3σ), zero outside it.
    s, o, eps2d = 0.8, 0.7, 0.3
    var = s * s + eps2d
    args = (torch.tensor([[5.5, 4.5, 0.0]]), torch.full((1, 3), s), torch.tensor([[1.0, 0, 0, 0]]),
            torch.tensor([o]), torch.ones(1, 1), torch.zeros(1, dtype=torch.long), 1, (0, 0, 16, 12), (12, 16))
    out = bev_gaussian_splat(*args, eps2d=eps2d, backend=backend)[0, 0]
    r, c = torch.meshgrid(torch.arange(12.0), torch.arange(16.0), indexing="ij")
    expected = o * torch.exp(-((r - 4) ** 2 + (c - 5) ** 2) / (2 * var))
    radius = torch.ceil(3 * torch.sqrt(torch.tensor(var) + 0.1 ** 0.5))  # m² - det = 0 < 0.1
    expected[((r - 4).abs() > radius) | ((c - 5).abs() > radius) | (expected < 1 / 255)] = 0
    torch.testing.assert_close(out, expected, rtol=1e-5, atol=1e-6)


def faint_elongated_gaussians(n, channels, seed, dtype):
    """Low opacities and needle-like, rotated Gaussians: their alpha_min ellipse is far inside the 3-sigma
    square, which exercises the kernel's skipping of pixels that provably stay below alpha_min."""
    gen = torch.Generator().manual_seed(seed)
    lo, hi = torch.tensor([BEV_RANGE[0], BEV_RANGE[1], -1.0]), torch.tensor([BEV_RANGE[2], BEV_RANGE[3], 1.0])
    means = lo + (hi - lo) * torch.rand(n, 3, generator=gen, dtype=torch.float64)
    long_axis = 0.3 + 0.5 * torch.rand(n, 1, generator=gen, dtype=torch.float64)
    thin = 0.02 + 0.05 * torch.rand(n, 2, generator=gen, dtype=torch.float64)
    scales = torch.cat([long_axis, thin], 1)
    angle = torch.rand(n, generator=gen, dtype=torch.float64) * torch.pi  # rotation about z
    rotations = torch.stack([torch.cos(angle / 2), torch.zeros(n, dtype=torch.float64),
                             torch.zeros(n, dtype=torch.float64), torch.sin(angle / 2)], 1)
    opacities = 0.006 + 0.06 * torch.rand(n, generator=gen, dtype=torch.float64)
    features = torch.randn(n, channels, generator=gen, dtype=torch.float64)
    batch_idx = torch.zeros(n, dtype=torch.long)
    return [t.to(dtype) for t in (means, scales, rotations, opacities, features)] + [batch_idx]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("alpha_min", [1 / 255, 0.02])
def test_faint_elongated_gaussians_match_oracle(backend, alpha_min):
    tensors = faint_elongated_gaussians(12, 8, seed=11, dtype=torch.float32)
    out = bev_gaussian_splat(*tensors, 1, BEV_RANGE, BEV_SHAPE, alpha_min=alpha_min, backend=backend)
    expected = oracle_of(tensors, 1, alpha_min=alpha_min)
    assert (expected[0, 0] != 0).float().mean() > 0.1  # non-trivial, but far from filling the map
    torch.testing.assert_close(out.double(), expected, rtol=1e-5, atol=1e-6)
    # float64: the same case and its gradients against the oracle's autograd
    *floats, batch_idx = faint_elongated_gaussians(12, 8, seed=11, dtype=torch.float64)
    leaves = [t.clone().requires_grad_() for t in floats]
    ref_leaves = [t.clone().requires_grad_() for t in floats]
    cotangent = torch.randn(1, 8, *BEV_SHAPE, dtype=torch.float64, generator=torch.Generator().manual_seed(2))
    out = bev_gaussian_splat(*leaves, batch_idx, 1, BEV_RANGE, BEV_SHAPE, alpha_min=alpha_min, backend=backend)
    ref = oracle_splat(*ref_leaves, batch_idx, 1, BEV_RANGE, BEV_SHAPE, alpha_min=alpha_min)
    torch.testing.assert_close(out, ref, rtol=1e-10, atol=1e-12)
    grads = torch.autograd.grad((out * cotangent).sum(), leaves)
    ref_grads = torch.autograd.grad((ref * cotangent).sum(), ref_leaves, allow_unused=True)
    for got, want in zip(grads, ref_grads):
        torch.testing.assert_close(got, torch.zeros_like(got) if want is None else want, rtol=1e-8, atol=1e-10)

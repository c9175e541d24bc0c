"""radius_neighbors: compiled CPU backend and the brute-force reference against independent oracles."""
import itertools
import subprocess
import sys

import numpy as np
import pytest
import torch
from scipy.spatial import cKDTree

from rgd3d_plugin.ops import build_info, radius_neighbors, radius_neighbors_ref

needs_compiled = pytest.mark.skipif(not build_info()["cpu"], reason="rgd3d_plugin._C is not built")
BACKENDS = [pytest.param("cpu", marks=needs_compiled), "torch"]


def loop_pairs(xyz, batch, radius):
    """float64 double loop from the definition: same frame and ‖p_j − p_i‖² < r²."""
    p = np.asarray(xyz, dtype=np.float64)
    pairs = []
    for i, j in itertools.product(range(len(p)), repeat=2):
        d = p[j] - p[i]
        if batch[i] == batch[j] and (d[0] * d[0] + d[1] * d[1]) + d[2] * d[2] < radius * radius:
            pairs.append((i, j))
    return pairs


def as_pairs(center, neighbor):
    return list(zip(center.tolist(), neighbor.tolist()))


def kdtree_pairs(xyz, radius):
    """Independent O(N log N) oracle for one frame (scipy), as sorted (center, neighbor) incl. self."""
    p = xyz.double().numpy()
    half = cKDTree(p).query_pairs(radius, output_type="ndarray")
    n = len(p)
    both = np.concatenate([half, half[:, ::-1], np.stack([np.arange(n)] * 2, axis=1)])
    keys = np.unique(both[:, 0] * n + both[:, 1])
    return keys // n, keys % n


def read_frame(path, dims):
    return torch.from_numpy(np.fromfile(path, dtype=np.float32).reshape(-1, dims)[:, :3].copy())


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_random_clouds_match_loop(backend, dtype):
    gen = torch.Generator().manual_seed(0)
    xyz = (torch.rand(150, 3, generator=gen) * torch.tensor([2.0, 2.0, 0.5])).to(dtype)
    batch = torch.randint(0, 3, (150,), generator=gen)  # unsorted frames
    center, neighbor = radius_neighbors(xyz, batch, 0.3, backend=backend)
    assert center.dtype == neighbor.dtype == torch.long
    assert as_pairs(center, neighbor) == loop_pairs(xyz, batch.tolist(), 0.3)


@needs_compiled
@pytest.mark.parametrize("radius", [0.05, 0.32, 1.5, 100.0])
def test_compiled_equals_reference_across_radii(radius):
    gen = torch.Generator().manual_seed(1)
    xyz = torch.randn(600, 3, generator=gen) * torch.tensor([5.0, 5.0, 1.0])
    batch = torch.randint(0, 4, (600,), generator=gen)
    got = radius_neighbors(xyz, batch, radius, backend="cpu")
    want = radius_neighbors_ref(xyz, batch, radius)
    assert torch.equal(got[0], want[0]) and torch.equal(got[1], want[1])


@needs_compiled
def test_points_on_cell_boundaries_and_duplicates():
    """Points exactly one radius apart (excluded: strict <), duplicates and grid-aligned values."""
    r = 0.25
    grid = torch.stack(torch.meshgrid(*[torch.arange(4) * r] * 3, indexing="ij"), -1).reshape(-1, 3).double()
    xyz = torch.cat([grid, grid[:5], grid[:3] + 1e-9])
    batch = torch.zeros(len(xyz), dtype=torch.long)
    got = radius_neighbors(xyz, batch, r, backend="cpu")
    assert as_pairs(*got) == loop_pairs(xyz, [0] * len(xyz), r)


@needs_compiled
@pytest.mark.parametrize("which", ["vod", "tj4d"])
def test_real_frames_match_brute_force(which, request):
    if which == "vod":
        files, dim = sorted((request.getfixturevalue("vod_example") / "radar/training/velodyne").glob("*.bin")), 7
    else:
        files, dim = sorted((request.getfixturevalue("tj4d_sample") / "training/velodyne").glob("*.bin"))[:3], 8
    frames = [read_frame(p, dim) for p in files]
    assert len(frames) == 3, files
    xyz = torch.cat(frames)
    batch = torch.repeat_interleave(torch.arange(len(frames)), torch.tensor([len(f) for f in frames]))
    got = radius_neighbors(xyz, batch, 0.32, backend="cpu")
    want = radius_neighbors_ref(xyz, batch, 0.32)
    assert torch.equal(got[0], want[0]) and torch.equal(got[1], want[1])
    assert got[0].numel() > xyz.shape[0]  # real neighbourhoods exist, not only self pairs
    for frame in frames:  # and against an independent k-d tree
        c, n = radius_neighbors(frame, None, 0.32, backend="cpu")
        kc, kn = kdtree_pairs(frame, 0.32)
        assert np.array_equal(c.numpy(), kc) and np.array_equal(n.numpy(), kn)


@needs_compiled
def test_hundred_thousand_points_match_kdtree():
    gen = torch.Generator().manual_seed(2)
    xyz = torch.rand(100_000, 3, generator=gen) * torch.tensor([60.0, 60.0, 6.0])
    center, neighbor = radius_neighbors(xyz, None, 0.32, backend="cpu")
    kc, kn = kdtree_pairs(xyz, 0.32)
    assert np.array_equal(center.numpy(), kc) and np.array_equal(neighbor.numpy(), kn)


@needs_compiled
@pytest.mark.slow
def test_hundred_thousand_points_use_linear_memory():
    """Peak memory in a fresh process stays far below one N×N bool matrix (10 GB at N = 100,000)."""
    code = ("import resource, torch; from rgd3d_plugin.ops import radius_neighbors\n"
            "base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n"
            "x = torch.rand(100000, 3) * torch.tensor([60., 60., 6.])\n"
            "c, n = radius_neighbors(x, None, 0.32)\n"
            "print((resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - base) / 1024)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert float(out.stdout.strip().splitlines()[-1]) < 200  # MB


@pytest.mark.parametrize("backend", BACKENDS)
def test_empty_single_and_frames_separate(backend):
    empty = radius_neighbors(torch.empty(0, 3), torch.empty(0, dtype=torch.long), 0.3, backend=backend)
    assert empty[0].shape == (0,) and empty[1].shape == (0,)
    one = radius_neighbors(torch.zeros(1, 3), torch.zeros(1, dtype=torch.long), 0.3, backend=backend)
    assert as_pairs(*one) == [(0, 0)]
    same_place = torch.zeros(4, 3)
    pairs = radius_neighbors(same_place, torch.tensor([0, 1, 0, 1]), 0.3, backend=backend)
    assert as_pairs(*pairs) == [(0, 0), (0, 2), (1, 1), (1, 3), (2, 0), (2, 2), (3, 1), (3, 3)]


@needs_compiled
def test_deterministic_and_non_contiguous():
    gen = torch.Generator().manual_seed(3)
    base = torch.rand(5000, 6, generator=gen) * 10
    xyz = base[:, ::2]  # non-contiguous view
    batch = torch.randint(0, 2, (5000,), generator=gen)
    first = radius_neighbors(xyz, batch, 0.5)
    for _ in range(3):
        again = radius_neighbors(xyz, batch, 0.5)
        assert torch.equal(first[0], again[0]) and torch.equal(first[1], again[1])
    contiguous = radius_neighbors(xyz.contiguous(), batch, 0.5)
    assert torch.equal(first[1], contiguous[1])


@needs_compiled
@pytest.mark.slow
def test_opcheck_and_compile():
    xyz = torch.rand(64, 3)
    batch = torch.randint(0, 2, (64,))
    for points in (xyz, xyz.clone().requires_grad_()):  # integer outputs: no autograd formula needed
        torch.library.opcheck(torch.ops.rgd3d_plugin.radius_neighbors.default, (points, batch, 0.4))

    def count(x, b):
        c, n = radius_neighbors(x, b, 0.4)
        return torch.zeros(x.shape[0], dtype=torch.long).index_add_(0, c, torch.ones_like(n))

    compiled = torch.compile(count, fullgraph=True)
    assert torch.equal(compiled(xyz, batch), count(xyz, batch))


@pytest.mark.parametrize("call, error, match", [
    (lambda: radius_neighbors(torch.rand(5, 2), None, 0.3), ValueError, r"xyz must have shape \[N, 3\]"),
    (lambda: radius_neighbors(torch.rand(5, 3).half(), None, 0.3), TypeError, "xyz must be float32 or float64"),
    (lambda: radius_neighbors([[0.0, 0, 0]], None, 0.3), TypeError, "xyz must be a Tensor"),
    (lambda: radius_neighbors(torch.rand(5, 3), torch.zeros(4, dtype=torch.long), 0.3), ValueError,
     r"batch_idx must have shape \[N\] = \[5\]"),
    (lambda: radius_neighbors(torch.rand(5, 3), torch.zeros(5, dtype=torch.int32), 0.3), TypeError,
     "batch_idx must be int64"),
    (lambda: radius_neighbors(torch.rand(5, 3), torch.zeros(5, dtype=torch.long, device="meta"), 0.3),
     ValueError, "batch_idx is on meta"),
    (lambda: radius_neighbors(torch.rand(5, 3), None, 0.0), ValueError, "radius must be a finite number > 0"),
    (lambda: radius_neighbors(torch.rand(5, 3), None, float("nan")), ValueError, "radius must be"),
    (lambda: radius_neighbors(torch.rand(5, 3), None, 0.3, backend="gpu"), ValueError, "backend must be one of"),
])
def test_bad_input_names_the_argument(call, error, match):
    with pytest.raises(error, match=match):
        call()


@needs_compiled
def test_bad_values_in_the_kernel():
    bad = torch.rand(5, 3)
    bad[2, 1] = float("nan")
    with pytest.raises(ValueError, match="xyz contains NaN or Inf"):
        radius_neighbors(bad, None, 0.3)
    with pytest.raises(ValueError, match="batch_idx must be >= 0"):
        radius_neighbors(torch.rand(5, 3), torch.tensor([0, 1, -1, 0, 0]), 0.3)
    with pytest.raises(ValueError, match="too small for the extent"):
        radius_neighbors(torch.tensor([[0.0, 0, 0], [1e6, 1e6, 1e6]], dtype=torch.float64), None, 1e-4)

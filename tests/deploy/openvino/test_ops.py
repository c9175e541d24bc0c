"""The OpenVINO ops (csrc/openvino/) against the torch ops, through the real path: a module calling the torch op,
torch.export with a dynamic point count, openvino.convert_model with the ops library, OpenVINO's CPU plugin, run at
two point counts. Both sides run the same torch-free CPU core, so every output must be bit-identical."""
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import torch

from rgd3d_plugin.deploy.openvino.ops_library import BUILD_COMMAND, ops_library_path

ov = pytest.importorskip("openvino", reason="the OpenVINO ops need the `openvino` package (the `openvino` extra)")
try:
    LIBRARY = ops_library_path()
except FileNotFoundError as err:
    pytest.skip(f"the OpenVINO ops library is not built ({BUILD_COMMAND}): {err}", allow_module_level=True)

import rgd3d_plugin.ops  # noqa: E402,F401  (loads rgd3d_plugin._C: the torch ops)

OPS = torch.ops.rgd3d_plugin
REPOSITORY = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
N = torch.export.Dim("n", min=0, max=100_000)


def _compile(module, args, dynamic_shapes):
    """module exported, converted with the ops library, compiled for OpenVINO's CPU plugin."""
    program = torch.export.export(module, tuple(args), dynamic_shapes=dynamic_shapes)
    model = ov.convert_model(program, extension=[LIBRARY])
    core = ov.Core()
    core.add_extension(LIBRARY)
    return core.compile_model(model, "CPU")


def _run(compiled, args):
    """The compiled model's outputs, as torch tensors, for torch inputs."""
    result = compiled([a.numpy() for a in args])
    return [torch.from_numpy(np.array(result[out])) for out in compiled.outputs]


def _assert_bit_identical(actual, expected):
    for a, e in zip(actual, expected, strict=True):
        assert a.shape == e.shape
        assert torch.equal(a.to(e.dtype), e), (a - e).abs().max() if e.is_floating_point() else (a != e).sum()


class Splat(torch.nn.Module):
    def __init__(self, batch_size, height, width, alpha_min=1 / 255, alpha_max=0.99, t_min=1e-4):
        super().__init__()
        self.scalars = (batch_size, height, width, alpha_min, alpha_max, t_min)

    def forward(self, means2d, cov2d, opacities, features, means3d, batch_idx):
        return OPS._bev_gaussian_splat_fwd(means2d, cov2d, opacities, features, means3d, batch_idx, *self.scalars)


def splat_inputs(n, channels, batch_size, height, width, dtype=torch.float32, seed=0):
    """Gaussians in pixel units, partly outside the map, many with equal heights (ties in the order)."""
    gen = torch.Generator().manual_seed(seed)
    means2d = torch.rand(n, 2, generator=gen, dtype=torch.float64) * torch.tensor([width + 16.0, height + 16.0]) - 8
    a = 0.3 + 6 * torch.rand(n, generator=gen, dtype=torch.float64)
    c = 0.3 + 6 * torch.rand(n, generator=gen, dtype=torch.float64)
    b = (torch.rand(n, generator=gen, dtype=torch.float64) - 0.5) * 1.8 * torch.sqrt(a * c)
    opacities = 0.05 + 0.9 * torch.rand(n, generator=gen, dtype=torch.float64)
    features = torch.randn(n, channels, generator=gen, dtype=torch.float64)
    means3d = torch.randn(n, 3, generator=gen, dtype=torch.float64)
    means3d[:, 2] = torch.round(means3d[:, 2] * 2) / 2
    batch_idx = torch.randint(0, batch_size, (n,), generator=gen)
    floats = [means2d, torch.stack([a, b, c], 1), opacities, features, means3d]
    return [t.to(dtype) for t in floats] + [batch_idx]


SPLAT_DYNAMIC = ({0: N}, {0: N}, {0: N}, {0: N}, {0: N}, {0: N})


@pytest.mark.parametrize("capability", ["default", "avx2"])
def test_splat_matches_the_torch_op_at_two_point_counts(capability, monkeypatch):
    """On each CPU variant (RGD3D_CPU_CAPABILITY caps both libraries alike; avx2 is the default cap)."""
    monkeypatch.setenv("RGD3D_CPU_CAPABILITY", capability)
    module = Splat(batch_size=3, height=37, width=53)
    compiled = _compile(module, splat_inputs(40, 5, 3, 37, 53), SPLAT_DYNAMIC)
    for n, seed in ((300, 1), (17, 2)):
        args = splat_inputs(n, 5, 3, 37, 53, seed=seed)
        out = _run(compiled, args)
        assert [o.shape for o in out] == [(3, 5, 37, 53), (3, 37, 53), (3, 37, 53)]
        assert out[0].abs().sum() > 0  # something landed
        _assert_bit_identical(out, module(*args))


def test_splat_of_no_gaussians_is_zero():
    module = Splat(batch_size=2, height=20, width=24)
    compiled = _compile(module, splat_inputs(30, 3, 2, 20, 24), SPLAT_DYNAMIC)
    out = _run(compiled, splat_inputs(0, 3, 2, 20, 24))
    empty = [torch.zeros(2, 3, 20, 24), torch.ones(2, 20, 24), torch.zeros(2, 20, 24, dtype=torch.int32)]
    _assert_bit_identical(out, empty)


def test_splat_float64_runs_in_float32_on_the_cpu_plugin():
    """OpenVINO's CPU plugin lowers f64 to f32 before the op: a float64 model gives the float32 op's bits."""
    module = Splat(batch_size=2, height=20, width=24)
    compiled = _compile(module, splat_inputs(30, 3, 2, 20, 24, torch.float64), SPLAT_DYNAMIC)
    args = splat_inputs(80, 3, 2, 20, 24, torch.float64, seed=3)
    out = _run(compiled, args)
    assert out[0].dtype == torch.float64
    as_float32 = module(*[a.float() if a.is_floating_point() else a for a in args])
    _assert_bit_identical(out, [t.double() if t.is_floating_point() else t for t in as_float32])


def test_splat_batch_idx_out_of_range_raises_the_torch_message():
    module = Splat(batch_size=2, height=20, width=24)
    compiled = _compile(module, splat_inputs(30, 3, 2, 20, 24), SPLAT_DYNAMIC)
    args = splat_inputs(10, 3, 2, 20, 24)
    args[5][4] = 2
    with pytest.raises(RuntimeError, match=r"bev_gaussian_splat: batch_idx\[4\] = 2 is outside \[0, 2\)"):
        _run(compiled, args)


def test_splat_inputs_with_different_point_counts_are_refused():
    module = Splat(batch_size=2, height=20, width=24)
    compiled = _compile(module, splat_inputs(30, 3, 2, 20, 24), SPLAT_DYNAMIC)
    args = splat_inputs(10, 3, 2, 20, 24)
    args[1] = args[1][:7]
    with pytest.raises(RuntimeError, match="BevGaussianSplat: cov2d has"):
        _run(compiled, args)


def test_splat_bad_attribute_is_refused_at_conversion():
    program = torch.export.export(Splat(batch_size=0, height=20, width=24), tuple(splat_inputs(30, 3, 1, 20, 24)),
                                  dynamic_shapes=SPLAT_DYNAMIC)
    with pytest.raises(Exception, match="BevGaussianSplat: batch_size must be >= 1, got 0"):
        ov.convert_model(program, extension=[LIBRARY])


class RadiusNeighbors(torch.nn.Module):
    def __init__(self, radius):
        super().__init__()
        self.radius = radius

    def forward(self, xyz, batch_idx):
        return OPS.radius_neighbors(xyz, batch_idx, self.radius)


def radius_inputs(n, batch_size, scale, seed=0, dtype=torch.float32):
    gen = torch.Generator().manual_seed(seed)
    xyz = (torch.randn(n, 3, generator=gen, dtype=torch.float64) * scale).to(dtype)
    if n > 3:
        xyz[3] = xyz[1]  # a duplicate point
    return [xyz, torch.randint(0, batch_size, (n,), generator=gen)]


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_radius_neighbors_gives_the_same_pairs_at_two_point_counts_and_none(dtype):
    module = RadiusNeighbors(0.75)  # exact in float32, so the f32 attribute is the torch op's radius
    compiled = _compile(module, radius_inputs(50, 2, 2.0, dtype=dtype), ({0: N}, {0: N}))
    for n, seed in ((400, 1), (3000, 2), (0, 3)):
        args = radius_inputs(n, 3, 4.0, seed, dtype)
        out = _run(compiled, args)
        assert all(o.dtype == torch.int64 for o in out)
        # float64 runs in float32 on the CPU plugin (above): the pairs of the float32 points
        expected = module(args[0].float(), args[1])
        _assert_bit_identical(out, expected)
        assert n == 0 or expected[0].numel() > n  # not only the points themselves


def test_radius_neighbors_bad_input_raises_the_torch_message():
    compiled = _compile(RadiusNeighbors(0.75), radius_inputs(50, 2, 2.0), ({0: N}, {0: N}))
    xyz, batch_idx = radius_inputs(20, 2, 2.0)
    xyz[7, 1] = float("nan")
    with pytest.raises(RuntimeError, match="radius_neighbors: xyz contains NaN or Inf"):
        _run(compiled, [xyz, batch_idx])
    program = torch.export.export(RadiusNeighbors(-1.0), tuple(radius_inputs(50, 2, 2.0)),
                                  dynamic_shapes=({0: N}, {0: N}))
    with pytest.raises(Exception, match="RadiusNeighbors: radius must be finite and > 0, got -1"):
        ov.convert_model(program, extension=[LIBRARY])


class CircleNms(torch.nn.Module):
    def __init__(self, dist_thresh, post_max_size):
        super().__init__()
        self.dist_thresh, self.post_max_size = dist_thresh, post_max_size

    def forward(self, centers, valid):
        return OPS.circle_nms(centers, valid, self.dist_thresh, self.post_max_size)


def nms_inputs(batch, k, seed=0, dtype=torch.float32):
    gen = torch.Generator().manual_seed(seed)
    centers = (torch.randn(batch, k, 2, generator=gen, dtype=torch.float64) * 3).to(dtype)
    return [centers, torch.rand(batch, k, generator=gen) > 0.2]


@pytest.mark.parametrize("post_max_size", [0, 9, 1000])
def test_circle_nms_gives_the_same_mask_at_two_candidate_counts_and_none(post_max_size):
    module = CircleNms(0.5, post_max_size)
    k_dim = torch.export.Dim("k", min=0, max=100_000)
    compiled = _compile(module, nms_inputs(3, 40), ({1: k_dim}, {1: k_dim}))
    for k, seed in ((200, 1), (31, 2), (0, 3)):
        args = nms_inputs(3, k, seed)
        out = _run(compiled, args)
        assert out[0].dtype == torch.bool and out[0].shape == (3, k)
        expected = module(*args)
        assert k == 0 or post_max_size == 0 or expected.any()
        _assert_bit_identical(out, [expected])


def test_circle_nms_bad_attribute_is_refused_at_conversion():
    k_dim = torch.export.Dim("k", min=0, max=100_000)
    program = torch.export.export(CircleNms(0.5, -1), tuple(nms_inputs(2, 10)), dynamic_shapes=({1: k_dim}, {1: k_dim}))
    with pytest.raises(Exception, match="CircleNms: post_max_size must be >= 0, got -1"):
        ov.convert_model(program, extension=[LIBRARY])


def test_a_model_saved_as_ir_reads_back_with_the_library(tmp_path):
    """What a C++ program does: read the IR with the library added to its Core, compile and run."""
    module = CircleNms(0.5, 20)
    k_dim = torch.export.Dim("k", min=0, max=100_000)
    program = torch.export.export(module, tuple(nms_inputs(2, 40)), dynamic_shapes=({1: k_dim}, {1: k_dim}))
    ov.save_model(ov.convert_model(program, extension=[LIBRARY]), tmp_path / "nms.xml")
    core = ov.Core()
    core.add_extension(LIBRARY)
    model = core.read_model(tmp_path / "nms.xml")
    assert [op.get_type_name() for op in model.get_ordered_ops() if op.get_type_info().version_id == "rgd3d_plugin"] \
        == ["CircleNms"]
    compiled = core.compile_model(model, "CPU")
    args = nms_inputs(2, 150, seed=4)
    _assert_bit_identical(_run(compiled, args), [module(*args)])


# Reads the IR in a process where torch cannot be imported, as a deployment does, and runs it on saved inputs.
_TORCH_FREE_RUN = textwrap.dedent("""
    import sys
    sys.modules["torch"] = None  # any import of torch now fails
    import numpy as np
    import openvino as ov
    from rgd3d_plugin.deploy.openvino.ops_library import ops_library_path
    folder = sys.argv[1]
    core = ov.Core()
    core.add_extension(ops_library_path())
    compiled = core.compile_model(core.read_model(folder + "/model.xml"), "CPU")
    inputs = np.load(folder + "/inputs.npz")
    result = compiled([inputs[f"arr_{i}"] for i in range(len(inputs.files))])
    np.savez(folder + "/outputs.npz", *[np.array(result[out]) for out in compiled.outputs])
""")


def test_a_splat_saved_as_ir_runs_without_torch(tmp_path):
    module = Splat(batch_size=2, height=40, width=36)
    program = torch.export.export(module, tuple(splat_inputs(30, 4, 2, 40, 36)), dynamic_shapes=SPLAT_DYNAMIC)
    ov.save_model(ov.convert_model(program, extension=[LIBRARY]), tmp_path / "model.xml")
    args = splat_inputs(120, 4, 2, 40, 36, seed=5)
    np.savez(tmp_path / "inputs.npz", *[a.numpy() for a in args])
    run = subprocess.run([sys.executable, "-c", _TORCH_FREE_RUN, str(tmp_path)], capture_output=True, text=True,
                         timeout=300, env={**os.environ, "PYTHONPATH": REPOSITORY})
    assert run.returncode == 0, run.stderr
    outputs = np.load(tmp_path / "outputs.npz")
    _assert_bit_identical([torch.from_numpy(outputs[f"arr_{i}"]) for i in range(3)], module(*args))

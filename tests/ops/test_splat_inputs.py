"""bev_gaussian_splat rejects bad input with an error naming the argument."""
import pytest
import torch

from rgd3d_plugin.ops import bev_gaussian_splat, build_info, require_backend
from tests.no_skip import machine_has

RANGE, SHAPE = (0.0, -4.0, 8.0, 4.0), (16, 16)


def good(n=5, channels=3):
    gen = torch.Generator().manual_seed(0)
    return dict(means=torch.rand(n, 3, generator=gen) * 4, scales=torch.full((n, 3), 0.3),
                rotations=torch.randn(n, 4, generator=gen), opacities=torch.full((n,), 0.8),
                features=torch.randn(n, channels, generator=gen), batch_idx=torch.tensor([0, 1, 1, 0, 1][:n]),
                batch_size=2, bev_range=RANGE, bev_shape=SHAPE)


def with_(**changes):
    kwargs = good()
    for key, fn in changes.items():
        kwargs[key] = fn(kwargs[key]) if callable(fn) else fn
    return kwargs


def nan_at(t, index=0):
    t = t.clone()
    t.view(-1)[index] = float("nan")
    return t


BAD = [
    ("means", lambda t: t[:, :2], ValueError, r"means must have shape \[N, 3\]"),
    ("means", lambda t: t.long(), TypeError, r"means must be float32 or float64, got torch.int64"),
    ("scales", lambda t: t[:4], ValueError, r"scales must have shape \[N, 3\] = \[5, 3\], got \[4, 3\]"),
    ("scales", lambda t: t.double(), TypeError, r"scales must be float32, the dtype of means, got torch.float64"),
    ("rotations", lambda t: t[:, :3], ValueError, r"rotations must have shape \[N, 4\]"),
    ("opacities", lambda t: t[:, None], ValueError, r"opacities must have shape \[N\]"),
    ("features", lambda t: t[:, 0], ValueError, r"features must have shape \[N, C\]"),
    ("features", lambda t: t[:, :0], ValueError, r"features must have C >= 1"),
    ("features", lambda t: t.to("meta"), ValueError, r"features is on meta"),
    ("batch_idx", lambda t: t.int(), TypeError, r"batch_idx must be int64, got torch.int32"),
    ("batch_idx", lambda t: t + 1, ValueError, r"batch_idx has values outside \[0, 2\)"),
    ("batch_idx", lambda t: t - 1, ValueError, r"batch_idx has values outside"),
    ("means", lambda t: t.numpy(), TypeError, r"means must be a Tensor"),
    ("means", nan_at, ValueError, r"means has non-finite values"),
    ("scales", lambda t: t.index_fill(0, torch.tensor([2]), float("inf")), ValueError, r"scales has non-finite"),
    ("rotations", nan_at, ValueError, r"rotations has non-finite values"),
    ("opacities", nan_at, ValueError, r"opacities has non-finite values"),
    ("features", lambda t: nan_at(t, 7), ValueError, r"features has non-finite values"),
    ("scales", lambda t: t.index_fill(0, torch.tensor([1]), 0.0), ValueError, r"scales has values <= 0"),
    ("scales", lambda t: -t, ValueError, r"scales has values <= 0"),
    ("rotations", lambda t: t.index_fill(0, torch.tensor([3]), 0.0), ValueError, r"rotations has all-zero quaternions"),
    ("opacities", lambda t: t * 0, ValueError, r"opacities has values outside \(0, 1\]"),
    ("opacities", lambda t: t * 2, ValueError, r"opacities has values outside \(0, 1\]"),
    ("batch_size", 0, ValueError, r"batch_size must be an int >= 1"),
    ("batch_size", True, ValueError, r"batch_size must be an int >= 1"),
    ("batch_size", 2.0, ValueError, r"batch_size must be an int >= 1"),
    ("bev_range", (0.0, 1.0, 2.0), ValueError, r"bev_range must be \(xmin, ymin, xmax, ymax\)"),
    ("bev_range", (8.0, -4.0, 0.0, 4.0), ValueError, r"bev_range must be finite with xmax > xmin"),
    ("bev_shape", (0, 16), ValueError, r"bev_shape must be two ints"),
    ("bev_shape", (16, 16, 1), ValueError, r"bev_shape must be two ints"),
    ("bev_shape", (16.0, 16), ValueError, r"bev_shape must be two ints"),
]


@pytest.mark.parametrize("key, change, error, match", BAD, ids=[f"{b[0]}-{i}" for i, b in enumerate(BAD)])
@pytest.mark.parametrize("backend", ["cpu", "torch"])
def test_bad_argument_raises_naming_it(key, change, error, match, backend):
    with pytest.raises(error, match=match):
        bev_gaussian_splat(**with_(**{key: change}), backend=backend)


@pytest.mark.parametrize("option, value, match", [
    ("eps2d", -0.1, r"eps2d must be finite and >= 0"),
    ("alpha_min", -0.1, r"need 0 <= alpha_min <= alpha_max < 1"),
    ("alpha_max", 1.0, r"need 0 <= alpha_min <= alpha_max < 1"),
    ("alpha_min", 0.995, r"alpha_min=0.995"),
    ("t_min", 1.0, r"t_min must be in \[0, 1\)"),
    ("backend", "gpu", r"backend must be one of"),
    ("backend", "cuda", r"backend 'cuda' needs inputs on cuda, got cpu"),
])
def test_bad_option_raises_naming_it(option, value, match):
    with pytest.raises(ValueError, match=match):
        bev_gaussian_splat(**good(), **{option: value})


def test_value_checks_can_be_switched_off():
    # NaN features pass through when the checks are off (NaN only where they land).
    out = bev_gaussian_splat(**with_(features=lambda t: nan_at(t, 0)), check_values=False)
    assert out.isnan().any() and not out.isnan().all()


@pytest.mark.parametrize("backend", ["cpu", "torch"])
@pytest.mark.parametrize("change, first_bad", [(lambda t: t + 1, 1),
                                               (lambda t: t.index_fill(0, torch.tensor([3]), -4), 3)])
def test_batch_idx_out_of_range_raises_on_every_backend_without_value_checks(backend, change, first_bad):
    # good() has batch_idx [0, 1, 1, 0, 1] and B = 2: +1 puts index 1 (value 2) first out of range; the fill
    # puts -4 at index 3 only. Every backend names the first bad index and its value, never drops the Gaussian.
    kwargs = with_(batch_idx=change)
    value = int(kwargs["batch_idx"][first_bad])
    with pytest.raises(ValueError, match=rf"batch_idx\[{first_bad}\] = {value} is outside \[0, 2\)"):
        bev_gaussian_splat(**kwargs, check_values=False, backend=backend)


def test_non_finite_geometry_is_culled_when_unchecked():
    kwargs = with_(means=lambda t: nan_at(t, 0))
    out = bev_gaussian_splat(**kwargs, check_values=False)
    kwargs = good()
    keep = torch.arange(5) != 0
    ref = bev_gaussian_splat(**{k: (v[keep] if isinstance(v, torch.Tensor) else v) for k, v in kwargs.items()})
    torch.testing.assert_close(out, ref)


def _raw_args(**changes):
    """Arguments of the compiled forward op; `changes` replaces some by name."""
    args = good()
    n = 5
    raw = dict(means2d=torch.zeros(n, 2), cov2d=torch.ones(n, 3), opacities=args["opacities"],
               features=args["features"], means3d=torch.zeros(n, 3), batch_idx=args["batch_idx"])
    raw.update(changes)
    return (*raw.values(), args["batch_size"], 16, 16, 1 / 255, 0.99, 1e-4)


FWD_BAD = [
    (dict(means2d=torch.zeros(5, 1)), ValueError, r"means2d must have shape \[5, 2\]"),
    (dict(means3d=torch.zeros(5)), ValueError, r"means3d must have shape \[5, 3\]"),
    (dict(opacities=torch.ones(4)), ValueError, r"opacities must have shape \[5\]"),
    (dict(cov2d=torch.ones(5, 3, dtype=torch.float64)), TypeError, r"cov2d has dtype Double"),
    (dict(batch_idx=torch.zeros(5, dtype=torch.int32)), TypeError, r"batch_idx must be int64"),
    (dict(features=torch.zeros(5, 3, dtype=torch.float16)), TypeError, r"features must be float32 or float64"),
]


@pytest.mark.parametrize("changes, error, match", FWD_BAD)
def test_compiled_op_checks_its_arguments(changes, error, match):
    with pytest.raises(error, match=match):
        torch.ops.rgd3d_plugin._bev_gaussian_splat_fwd(*_raw_args(**changes))


def test_compiled_backward_checks_its_arguments():
    args = _raw_args()
    out, final_t, n_contrib = torch.ops.rgd3d_plugin._bev_gaussian_splat_fwd(*args)
    bwd = torch.ops.rgd3d_plugin._bev_gaussian_splat_bwd
    with pytest.raises(ValueError, match=r"grad_out must be Float \[2, 3, 16, 16\]"):
        bwd(out[:1], *args[:6], final_t, n_contrib, *args[6:11])
    with pytest.raises(TypeError, match=r"n_contrib must be Int \[2, 16, 16\]"):
        bwd(out, *args[:6], final_t, n_contrib.long(), *args[6:11])


@pytest.mark.parametrize("changes, error, match", FWD_BAD[:3])
def test_fake_kernel_checks_shapes(changes, error, match):
    # Under FakeTensorMode (what torch.compile traces with) the registered fake kernel raises the compiled op's
    # error for the same shapes.
    from torch._subclasses.fake_tensor import FakeTensorMode
    with FakeTensorMode() as mode:
        args = [mode.from_tensor(a) if isinstance(a, torch.Tensor) else a for a in _raw_args(**changes)]
        with pytest.raises(error, match=match):
            torch.ops.rgd3d_plugin._bev_gaussian_splat_fwd(*args)


@machine_has(not build_info()["cuda"], "a build without CUDA (this one has the CUDA backend)")
def test_missing_cuda_backend_says_how_to_build():
    with pytest.raises(RuntimeError, match=r"built without CUDA.*FORCE_CUDA=1"):
        require_backend("cuda", "bev_gaussian_splat")

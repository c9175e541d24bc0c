"""`bev_gaussian_splat`: occlusion-aware splatting of 3D Gaussians into a bird's-eye-view feature map.

The per-Gaussian projection (quaternion → R → Σ → pixel covariance, pixel centre) runs in PyTorch, so autograd
carries the gradients of scales, rotations and means; the compiled ops `rgd3d_plugin::_bev_gaussian_splat_fwd`
and `_bev_gaussian_splat_bwd` rasterise the 2D Gaussians. Their fake kernels and autograd formula are
registered here when the compiled library loads. The maths is in docs/ops.md.
"""
import math
import numbers
from typing import Sequence

import torch
from torch import Tensor

from . import dispatch
from .bev_gaussian_projection import project_gaussians_bev
from .bev_gaussian_splat_ref import bev_gaussian_splat_ref
from .tensor_checks import FLOATS, check_tensor

_OP_NAME = "bev_gaussian_splat"


def bev_gaussian_splat(means: Tensor, scales: Tensor, rotations: Tensor, opacities: Tensor, features: Tensor,
                       batch_idx: Tensor, batch_size: int, bev_range: Sequence[float], bev_shape: Sequence[int], *,
                       eps2d: float = 0.3, alpha_min: float = 1 / 255, alpha_max: float = 0.99, t_min: float = 1e-4,
                       backend: str = "auto", check_values: bool = True) -> Tensor:
    """Splats N 3D Gaussians of B frames onto the ground plane, front to back from above.

    Per pixel, over the Gaussians of its batch item in compositing order (z descending, then x ascending, then
    y ascending, of `means`; Gaussians at one position keep their input order):
    α = min(alpha_max, o·exp(−½ dᵀ Σ2d⁻¹ d)), skipped if α < alpha_min; compositing stops (without that
    Gaussian) once T·(1 − α) < t_min; otherwise F += f·α·T and T ← T·(1 − α), T starting at 1.
    Σ2d = J Σ_xy J + eps2d·I with Σ = R(q) diag(s²) R(q)ᵀ and J = diag(1/dx, 1/dy); a Gaussian touches only
    the pixels within ceil(3·sqrt(λ_max(Σ2d))) of its centre along each axis.

    Args:
        means: Tensor,  # [N, 3] metres; z only orders (zero gradient)
        scales: Tensor,  # [N, 3] standard deviations in metres, > 0
        rotations: Tensor,  # [N, 4] quaternions (w, x, y, z), normalised here
        opacities: Tensor,  # [N] in (0, 1]
        features: Tensor,  # [N, C], any C >= 1
        batch_idx: Tensor,  # [N] int64 in [0, batch_size); every backend raises on a value outside
        batch_size: number of frames B.
        bev_range: (xmin, ymin, xmax, ymax) metres.
        bev_shape: (H, W); row index = y, column index = x, pixel (r, c) centred at
            (xmin + (c + 0.5)·dx, ymin + (r + 0.5)·dy).
        eps2d: pixel² added to the diagonal of Σ2d.
        alpha_min, alpha_max, t_min: compositing thresholds (0 <= alpha_min <= alpha_max < 1, 0 <= t_min < 1).
        backend: 'auto', 'cpu', 'cuda' or 'torch' (the pure-PyTorch reference), chosen by
            `dispatch.select_backend` ('auto': the compiled backend of the inputs' device when it is built, else
            the reference; on CUDA with deterministic algorithms enabled and gradients needed, 'torch').
        check_values: check finiteness, scales > 0, non-zero quaternions, opacities in (0, 1] and the batch_idx
            range. One pass over the inputs (a host sync on CUDA); switch off for speed. Skipped under
            torch.compile. Every backend checks the batch_idx range even without it.

    Returns:
        Tensor,  # [B, C, H, W] contiguous, dtype of features; zeros where nothing lands

    Raises:
        ValueError: a bad shape, device, value or option, naming the argument.
        TypeError: an argument of the wrong type or dtype.
        RuntimeError: the compiled backend asked for by name is not built (the message says how to build it).
    """
    height, width = _check_args(means, scales, rotations, opacities, features, batch_idx, batch_size, bev_range,
                                bev_shape, eps2d, alpha_min, alpha_max, t_min)
    if check_values and not dispatch.tracing():
        _check_values(means, scales, rotations, opacities, features, batch_idx, batch_size)
    needs_grad = torch.is_grad_enabled() and any(t.requires_grad for t in (means, scales, rotations, opacities,
                                                                          features))
    # The CUDA backward sums with atomicAdd.
    backend = dispatch.select_backend(_OP_NAME, backend, means.device, library_op="_bev_gaussian_splat_fwd",
                                      needs_grad=needs_grad, deterministic_cuda_backward=False)
    if backend == "torch":
        return bev_gaussian_splat_ref(means, scales, rotations, opacities, features, batch_idx, batch_size,
                                      bev_range, bev_shape, eps2d=eps2d, alpha_min=alpha_min, alpha_max=alpha_max,
                                      t_min=t_min)
    means2d, cov2d = project_gaussians_bev(means, scales, rotations, bev_range, bev_shape, eps2d)
    out, _, _ = torch.ops.rgd3d_plugin._bev_gaussian_splat_fwd(
        means2d, cov2d, opacities, features, means.detach(), batch_idx, int(batch_size), height, width,
        float(alpha_min), float(alpha_max), float(t_min))
    return out


def _check_args(means, scales, rotations, opacities, features, batch_idx, batch_size, bev_range, bev_shape, eps2d,
                alpha_min, alpha_max, t_min):
    """Checks what needs no pass over the data. Returns (H, W)."""
    check_tensor(_OP_NAME, "means", means, ("N", 3), FLOATS)
    n, like = ("N", means.shape[0]), ("means", means)  # the others: N rows, the dtype and device of means
    check_tensor(_OP_NAME, "scales", scales, (n, 3), like=like)
    check_tensor(_OP_NAME, "rotations", rotations, (n, 4), like=like)
    check_tensor(_OP_NAME, "opacities", opacities, (n,), like=like)
    check_tensor(_OP_NAME, "features", features, (n, "C"), like=like)
    if features.shape[1] < 1:
        raise ValueError(f"{_OP_NAME}: features must have C >= 1 channels, got {list(features.shape)}")
    check_tensor(_OP_NAME, "batch_idx", batch_idx, (n,), torch.int64, like=like)
    if dispatch.tracing():  # see dispatch: the scalars were checked eagerly, and may be symbolic now
        return bev_shape[0], bev_shape[1]
    if isinstance(batch_size, bool) or not isinstance(batch_size, numbers.Integral) or batch_size < 1:
        raise ValueError(f"{_OP_NAME}: batch_size must be an int >= 1, got {batch_size!r}")
    if len(bev_range) != 4:
        raise ValueError(f"{_OP_NAME}: bev_range must be (xmin, ymin, xmax, ymax), got {bev_range!r}")
    xmin, ymin, xmax, ymax = (float(v) for v in bev_range)
    if not all(math.isfinite(v) for v in (xmin, ymin, xmax, ymax)) or xmax <= xmin or ymax <= ymin:
        raise ValueError(f"{_OP_NAME}: bev_range must be finite with xmax > xmin and ymax > ymin, got {bev_range!r}")
    if len(bev_shape) != 2 or not all(isinstance(s, (numbers.Integral, torch.SymInt)) and s >= 1 for s in bev_shape):
        raise ValueError(f"{_OP_NAME}: bev_shape must be two ints (H, W) >= 1, got {bev_shape!r}")
    if not (eps2d >= 0 and math.isfinite(eps2d)):
        raise ValueError(f"{_OP_NAME}: eps2d must be finite and >= 0, got {eps2d!r}")
    if not 0 <= alpha_min <= alpha_max < 1:
        raise ValueError(f"{_OP_NAME}: need 0 <= alpha_min <= alpha_max < 1, got alpha_min={alpha_min!r}, "
                         f"alpha_max={alpha_max!r}")
    if not 0 <= t_min < 1:
        raise ValueError(f"{_OP_NAME}: t_min must be in [0, 1), got {t_min!r}")
    return bev_shape[0], bev_shape[1]


def _check_values(means, scales, rotations, opacities, features, batch_idx, batch_size):
    """Data checks, gathered into one host transfer."""
    checks = [
        ("means", "non-finite values", torch.isfinite(means).all()),
        ("scales", "non-finite values", torch.isfinite(scales).all()),
        ("rotations", "non-finite values", torch.isfinite(rotations).all()),
        ("opacities", "non-finite values", torch.isfinite(opacities).all()),
        ("features", "non-finite values", torch.isfinite(features).all()),
        ("scales", "values <= 0", (scales > 0).all()),
        ("rotations", "all-zero quaternions", (rotations != 0).any(dim=1).all()),
        ("opacities", "values outside (0, 1]", ((opacities > 0) & (opacities <= 1)).all()),
        ("batch_idx", f"values outside [0, {batch_size})", ((batch_idx >= 0) & (batch_idx < batch_size)).all()),
    ]
    passed = torch.stack([ok for _, _, ok in checks]).tolist()
    for (name, problem, _), ok in zip(checks, passed):
        if not ok:
            raise ValueError(f"{_OP_NAME}: {name} has {problem}")


def _check_fake_args(means2d, cov2d, opacities, features, means3d, batch_idx):
    """The shapes, dtypes and devices the compiled kernels check (symbolic shapes allowed)."""
    check_tensor(_OP_NAME, "features", features, ("N", "C"), FLOATS, fake=True)
    n, like = features.shape[0], ("features", features)
    for name, t, shape in (("means2d", means2d, (n, 2)), ("cov2d", cov2d, (n, 3)), ("means3d", means3d, (n, 3)),
                           ("opacities", opacities, (n,))):
        check_tensor(_OP_NAME, name, t, shape, like=like, fake=True)
    check_tensor(_OP_NAME, "batch_idx", batch_idx, (n,), torch.int64, like=like, fake=True)


def _fwd_fake(means2d, cov2d, opacities, features, means3d, batch_idx, batch_size, height, width, alpha_min,
              alpha_max, t_min):
    _check_fake_args(means2d, cov2d, opacities, features, means3d, batch_idx)
    out = features.new_empty((batch_size, features.shape[1], height, width))
    final_t = features.new_empty((batch_size, height, width))
    n_contrib = features.new_empty((batch_size, height, width), dtype=torch.int32)
    return out, final_t, n_contrib


def _bwd_fake(grad_out, means2d, cov2d, opacities, features, means3d, batch_idx, final_t, n_contrib, batch_size,
              height, width, alpha_min, alpha_max):
    _check_fake_args(means2d, cov2d, opacities, features, means3d, batch_idx)
    pixels, like = (batch_size, height, width), ("features", features)
    check_tensor(_OP_NAME, "grad_out", grad_out, (batch_size, features.shape[1], height, width), like=like, fake=True)
    check_tensor(_OP_NAME, "final_t", final_t, pixels, like=like, fake=True)
    check_tensor(_OP_NAME, "n_contrib", n_contrib, pixels, torch.int32, like=like, fake=True)
    return (torch.empty_like(means2d, memory_format=torch.contiguous_format),
            torch.empty_like(cov2d, memory_format=torch.contiguous_format),
            torch.empty_like(opacities, memory_format=torch.contiguous_format),
            torch.empty_like(features, memory_format=torch.contiguous_format))


def _setup_context(ctx, inputs, output):
    means2d, cov2d, opacities, features, means3d, batch_idx, batch_size, height, width, alpha_min, alpha_max, _ = inputs
    _, final_t, n_contrib = output
    ctx.save_for_backward(means2d, cov2d, opacities, features, means3d, batch_idx, final_t, n_contrib)
    ctx.sizes = (batch_size, height, width, alpha_min, alpha_max)
    ctx.mark_non_differentiable(final_t, n_contrib)


def _backward(ctx, grad_out, _grad_final_t, _grad_n_contrib):
    means2d, cov2d, opacities, features, means3d, batch_idx, final_t, n_contrib = ctx.saved_tensors
    grads = torch.ops.rgd3d_plugin._bev_gaussian_splat_bwd(
        grad_out.contiguous(), means2d, cov2d, opacities, features, means3d, batch_idx, final_t, n_contrib,
        *ctx.sizes)
    return (*grads, None, None, None, None, None, None, None, None)


def _register() -> None:
    """Fake kernels and autograd of the compiled ops; a no-op when the library is not built."""
    if not dispatch.load_library()[0]:
        return
    torch.library.register_fake("rgd3d_plugin::_bev_gaussian_splat_fwd")(_fwd_fake)
    torch.library.register_fake("rgd3d_plugin::_bev_gaussian_splat_bwd")(_bwd_fake)
    torch.library.register_autograd("rgd3d_plugin::_bev_gaussian_splat_fwd", _backward, setup_context=_setup_context)


_register()

"""`radius_neighbors`: all point pairs of the same frame closer than a radius, by spatial hashing.

The compiled op (csrc/ops/radius_neighbors.cpp, CPU and CUDA backends) bins the points into cells of side
≈ radius, sorts them by cell and scans the 3×3×3 cells around each point: O(N) memory, never an N×N
matrix. The output size depends on the data, so the fake kernel declares a dynamic size. The brute force
`radius_neighbors_ref` is the reference.
"""
import math
from typing import Optional, Tuple

import torch

from . import dispatch
from .radius_neighbors_ref import radius_neighbors_ref
from .tensor_checks import FLOATS, check_tensor

_OP_NAME = "radius_neighbors"


def _check_tensors(xyz, batch_idx, fake: bool = False) -> None:
    check_tensor(_OP_NAME, "xyz", xyz, ("N", 3), FLOATS, fake=fake)
    check_tensor(_OP_NAME, "batch_idx", batch_idx, (("N", xyz.shape[0]),), torch.int64, like=("xyz", xyz), fake=fake)


def _fake(xyz, batch_idx, radius):
    """Fake kernel: the compiled kernels' shape, dtype and device checks, and a data-dependent number of pairs."""
    _check_tensors(xyz, batch_idx, fake=True)
    num_pairs = torch.library.get_ctx().new_dynamic_size()
    return xyz.new_empty(num_pairs, dtype=torch.long), xyz.new_empty(num_pairs, dtype=torch.long)


def _check_inputs(xyz, batch_idx, radius) -> None:
    _check_tensors(xyz, batch_idx)
    if dispatch.tracing():  # see dispatch: the radius was checked eagerly, and may be symbolic now
        return
    if isinstance(radius, bool) or not isinstance(radius, (int, float)) or not math.isfinite(radius) or radius <= 0:
        raise ValueError(f"{_OP_NAME}: radius must be a finite number > 0, got {radius!r}")


def radius_neighbors(xyz: torch.Tensor, batch_idx: Optional[torch.Tensor], radius: float, *,
                     backend: str = "auto") -> Tuple[torch.Tensor, torch.Tensor]:
    """Every pair (i, j) of points of the same batch item with ‖p_j − p_i‖ < radius (i == j included).

    Distances are compared in float64 (as ((dx² + dy²) + dz²)), so every backend returns the same pairs.
    Deterministic; sorted by (center, neighbor). The output size is data-dependent, so the compiled path
    copies a few numbers to the host (bounds and the pair count).

    Args:
        xyz: [N, 3] float32 or float64 coordinates in metres, finite.
        batch_idx: [N] int64 batch item of each point (>= 0, any order), or None for one frame.
        radius: neighbourhood radius in metres (> 0).
        backend: 'auto', 'cpu', 'cuda' or 'torch' (the brute-force reference, O(N²) time, chunked memory),
            chosen by `dispatch.select_backend` ('auto': the compiled backend of xyz's device when it is
            built, else the reference).

    Returns:
        (center [P], neighbor [P]) int64 point indices.

    Raises:
        TypeError / ValueError: naming the argument that has the wrong type, shape, device or value.
        RuntimeError: when the compiled backend asked for by name is not built.
    """
    if batch_idx is None and isinstance(xyz, torch.Tensor):
        batch_idx = torch.zeros(xyz.shape[0], dtype=torch.long, device=xyz.device)
    _check_inputs(xyz, batch_idx, radius)
    if dispatch.select_backend(_OP_NAME, backend, xyz.device, library_op=_OP_NAME) == "torch":
        return radius_neighbors_ref(xyz, batch_idx, float(radius))
    return torch.ops.rgd3d_plugin.radius_neighbors(xyz.detach(), batch_idx, float(radius))


def _register() -> None:
    """Fake kernel of the compiled op; a no-op when the library is not built (calling the op then explains)."""
    if not dispatch.load_library()[0]:
        return
    torch.library.register_fake("rgd3d_plugin::radius_neighbors")(_fake)


_register()

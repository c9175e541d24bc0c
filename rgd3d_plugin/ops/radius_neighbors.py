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

_OP_NAME = "radius_neighbors"


def _fake(xyz, batch_idx, radius):
    """Fake kernel: the compiled kernels' shape and dtype checks, and a data-dependent number of pairs."""
    torch._check(xyz.dim() == 2, lambda: f"{_OP_NAME}: xyz must have shape [N, 3], got {xyz.shape}")
    torch._check(xyz.shape[1] == 3, lambda: f"{_OP_NAME}: xyz must have shape [N, 3], got {xyz.shape}")
    torch._check(xyz.dtype in (torch.float32, torch.float64),
                 lambda: f"{_OP_NAME}: xyz must be float32 or float64, got {xyz.dtype}")
    torch._check(batch_idx.dim() == 1, lambda: f"{_OP_NAME}: batch_idx must have shape [N], got {batch_idx.shape}")
    torch._check(batch_idx.shape[0] == xyz.shape[0],
                 lambda: f"{_OP_NAME}: batch_idx must have shape [N] = [{xyz.shape[0]}], got {batch_idx.shape}")
    torch._check(batch_idx.dtype == torch.int64, lambda: f"{_OP_NAME}: batch_idx must be int64, got {batch_idx.dtype}")
    num_pairs = torch.library.get_ctx().new_dynamic_size()
    return xyz.new_empty(num_pairs, dtype=torch.long), xyz.new_empty(num_pairs, dtype=torch.long)


def _check_inputs(xyz, batch_idx, radius) -> None:
    if not isinstance(xyz, torch.Tensor):
        raise TypeError(f"radius_neighbors: xyz must be a Tensor, got {type(xyz).__name__}")
    if xyz.dim() != 2 or xyz.shape[1] != 3:
        raise ValueError(f"radius_neighbors: xyz must have shape [N, 3], got {list(xyz.shape)}")
    if xyz.dtype not in (torch.float32, torch.float64):
        raise TypeError(f"radius_neighbors: xyz must be float32 or float64, got {xyz.dtype}")
    if not isinstance(batch_idx, torch.Tensor):
        raise TypeError(f"radius_neighbors: batch_idx must be a Tensor, got {type(batch_idx).__name__}")
    if batch_idx.shape != (xyz.shape[0],):
        raise ValueError(f"radius_neighbors: batch_idx must have shape [N] = [{xyz.shape[0]}], "
                         f"got {list(batch_idx.shape)}")
    if batch_idx.dtype != torch.long:
        raise TypeError(f"radius_neighbors: batch_idx must be int64, got {batch_idx.dtype}")
    if batch_idx.device != xyz.device:
        raise ValueError(f"radius_neighbors: batch_idx is on {batch_idx.device} but xyz is on {xyz.device}")
    if dispatch.tracing():  # see dispatch: the radius was checked eagerly, and may be symbolic now
        return
    if isinstance(radius, bool) or not isinstance(radius, (int, float)) or not math.isfinite(radius) or radius <= 0:
        raise ValueError(f"radius_neighbors: radius must be a finite number > 0, got {radius!r}")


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

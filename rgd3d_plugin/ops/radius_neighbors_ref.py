"""Pure-PyTorch reference of `radius_neighbors`: the brute force over all pairs, in chunks of centres."""
from typing import Tuple

import torch

# Centres per chunk are chosen so one chunk's [chunk, N] distance block stays near this many elements.
_CHUNK_ELEMENTS = 1 << 22


def radius_neighbors_ref(xyz: torch.Tensor, batch_idx: torch.Tensor,
                         radius: float) -> Tuple[torch.Tensor, torch.Tensor]:
    """All (center, neighbor) pairs of the same batch item with ‖p_j − p_i‖ < radius, by brute force.

    O(N²) time but only O(chunk · N) memory: centres are processed in chunks. The squared distance is
    computed in float64 as ((dx² + dy²) + dz²), exactly as the compiled backends do, so all agree bit for bit.

    Args:
        xyz: [N, 3] float32 or float64 point coordinates.
        batch_idx: [N] int64 batch item of each point.
        radius: neighbourhood radius (> 0).

    Returns:
        (center [P], neighbor [P]) int64, sorted by (center, neighbor); every point is its own neighbour.
    """
    n = xyz.shape[0]
    p = xyz.detach().to(torch.float64)
    chunk = max(1, _CHUNK_ELEMENTS // max(n, 1))
    centers, neighbors = [], []
    for start in range(0, n, chunk):
        d = p[None, :, :] - p[start:start + chunk, None, :]  # [chunk, N, 3]
        d2 = (d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1]) + d[..., 2] * d[..., 2]
        inside = (d2 < radius * radius) & (batch_idx[start:start + chunk, None] == batch_idx[None, :])
        i, j = inside.nonzero(as_tuple=True)  # row-major: sorted by (center, neighbor)
        centers.append(i + start)
        neighbors.append(j)
    if not centers:
        empty = torch.empty(0, dtype=torch.long, device=xyz.device)
        return empty, empty.clone()
    return torch.cat(centers), torch.cat(neighbors)

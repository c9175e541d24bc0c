"""The splat's first half: 3D Gaussians projected onto the BEV pixel grid, in PyTorch.

Shared by `bev_gaussian_splat` (before the compiled rasteriser) and its pure-PyTorch reference, so that both
backends rasterise the same 2D Gaussians and autograd carries the scale, rotation and mean gradients.
The maths is in docs/ops.md.
"""
from typing import Sequence, Tuple

import torch
from torch import Tensor


def project_gaussians_bev(means: Tensor, scales: Tensor, rotations: Tensor, bev_range: Sequence[float],
                          bev_shape: Sequence[int], eps2d: float) -> Tuple[Tensor, Tensor]:
    """Orthographic projection of 3D Gaussians onto the BEV pixel grid.

    Args:
        means: Tensor,  # [N, 3] metres
        scales: Tensor,  # [N, 3] standard deviations in metres
        rotations: Tensor,  # [N, 4] quaternions (w, x, y, z), normalised here
        bev_range: (xmin, ymin, xmax, ymax) in metres.
        bev_shape: (H, W) pixels.
        eps2d: added to both diagonal entries of the pixel covariance.

    Returns:
        means2d: Tensor,  # [N, 2] centre (u, v) in pixels, u = (x - xmin) / dx - 0.5
        cov2d: Tensor,  # [N, 3] (a, b, c) of the pixel covariance [[a, b], [b, c]] = J Σ_xy J + eps2d I
    """
    xmin, ymin, xmax, ymax = (float(v) for v in bev_range)
    height, width = int(bev_shape[0]), int(bev_shape[1])
    dx, dy = (xmax - xmin) / width, (ymax - ymin) / height
    q = rotations / rotations.norm(dim=1, keepdim=True)
    w, x, y, z = q.unbind(1)
    # The first two rows of R(q): only the x-y block of Σ = R diag(s²) Rᵀ is needed (the ground-plane marginal).
    r0 = torch.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], dim=1)
    r1 = torch.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], dim=1)
    var = scales * scales
    sxx = (r0 * r0 * var).sum(1)
    sxy = (r0 * r1 * var).sum(1)
    syy = (r1 * r1 * var).sum(1)
    cov2d = torch.stack([sxx / (dx * dx) + eps2d, sxy / (dx * dy), syy / (dy * dy) + eps2d], dim=1)
    offset = means.new_tensor([xmin, ymin])
    pixel = means.new_tensor([dx, dy])
    means2d = (means[:, :2] - offset) / pixel - 0.5
    return means2d, cov2d

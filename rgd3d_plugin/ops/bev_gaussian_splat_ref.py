"""Pure-PyTorch reference of the BEV Gaussian splat: the 'torch' backend of `bev_gaussian_splat`.

Batched and differentiable through autograd. It enumerates (Gaussian, pixel) pairs inside each Gaussian's
support square, composites each pixel's pairs in compositing order with a segmented cumulative sum of
log(1 - alpha), and processes the map in bands of rows so that memory stays near `max_elements` values.
The maths (the op's contract) is in docs/ops.md.
"""
from typing import Sequence

import torch
from torch import Tensor

from .bev_gaussian_projection import project_gaussians_bev


def _support(means2d: Tensor, cov2d: Tensor, height: int, width: int):
    """Integer support square [x0, x1] x [y0, y1] clipped to the map, and which Gaussians touch the map."""
    a, b, c = cov2d.detach().unbind(1)
    det = a * c - b * b
    mid = 0.5 * (a + c)
    radius = torch.ceil(3 * torch.sqrt(mid + torch.sqrt(torch.clamp(mid * mid - det, min=0.1))))
    u, v = means2d.detach().unbind(1)
    x0 = torch.ceil(u - radius).clamp(min=0)
    x1 = torch.floor(u + radius).clamp(max=width - 1)
    y0 = torch.ceil(v - radius).clamp(min=0)
    y1 = torch.floor(v + radius).clamp(max=height - 1)
    valid = (det > 0) & (a > 0) & (x0 <= x1) & (y0 <= y1)
    # Where not valid the bounds may be NaN or huge: zero them before the integer cast.
    bounds = [torch.where(valid, t, torch.zeros_like(t)).long() for t in (x0, x1, y0, y1)]
    return (*bounds, valid)


def _pair_alpha(means2d: Tensor, conic: Tensor, opacities: Tensor, gid: Tensor, px: Tensor, py: Tensor,
                alpha_max: float) -> Tensor:
    """alpha = min(alpha_max, o exp(-0.5 d^T conic d)) of Gaussian gid at pixel (px, py); [P]."""
    ddx = px.to(means2d.dtype) - means2d[gid, 0]
    ddy = py.to(means2d.dtype) - means2d[gid, 1]
    cg = conic[gid]
    power = -0.5 * (cg[:, 0] * ddx * ddx + cg[:, 2] * ddy * ddy) - cg[:, 1] * ddx * ddy
    return torch.clamp(opacities[gid] * torch.exp(power), max=alpha_max)


def compositing_order(means3d: Tensor, batch_idx: Tensor) -> Tensor:
    """Gaussian indices in compositing order: by frame, then z descending (NaN last), then x ascending, then y
    ascending; Gaussians at one position keep their input order. Stable sorts from the last key to the first.

    Args:
        means3d: Tensor,  # [N, 3] the Gaussians' centres (x, y, z)
        batch_idx: Tensor,  # [N] int64

    Returns:
        Tensor,  # [N] int64 permutation
    """
    m = means3d.detach()
    order = torch.argsort(m[:, 1], stable=True)
    order = order[torch.argsort(m[order, 0], stable=True)]
    order = order[torch.argsort(-m[order, 2], stable=True)]  # ascending sorts put NaN last
    return order[torch.argsort(batch_idx[order], stable=True)]


def check_batch_idx(batch_idx: Tensor, batch_size: int) -> None:
    """Raises the compiled kernels' ValueError for the first batch_idx outside [0, batch_size) (one host sync)."""
    bad = torch.nonzero((batch_idx < 0) | (batch_idx >= batch_size))
    if bad.numel():
        i = int(bad[0, 0])
        raise ValueError(f"bev_gaussian_splat: batch_idx[{i}] = {int(batch_idx[i])} is outside [0, {batch_size})")


def rasterize_bev_ref(means2d: Tensor, cov2d: Tensor, opacities: Tensor, features: Tensor, means3d: Tensor,
                      batch_idx: Tensor, batch_size: int, height: int, width: int, alpha_min: float,
                      alpha_max: float, t_min: float, max_elements: int = 1 << 24) -> Tensor:
    """Composites 2D Gaussians (pixel units) into a [B, C, H, W] map; see `bev_gaussian_splat`.

    Args:
        means2d: Tensor,  # [N, 2] (u, v) pixels
        cov2d: Tensor,  # [N, 3] (a, b, c) pixel covariance
        opacities: Tensor,  # [N]
        features: Tensor,  # [N, C]
        means3d: Tensor,  # [N, 3] centres in metres; they only set the compositing order (compositing_order)
        batch_idx: Tensor,  # [N] int64 in [0, batch_size), else ValueError
        batch_size, height, width: output size.
        alpha_min, alpha_max, t_min: the compositing thresholds.
        max_elements: soft bound on the values held per band of rows (pairs x channels).

    Returns:
        Tensor,  # [B, C, H, W] contiguous

    Raises:
        ValueError: a batch_idx outside [0, batch_size), as the compiled kernels.
    """
    n, channels = features.shape
    check_batch_idx(batch_idx, batch_size)
    out = features.new_zeros(batch_size * height * width, channels)
    x0, x1, y0, y1, valid = _support(means2d, cov2d, height, width)
    order = compositing_order(means3d, batch_idx)
    order = order[valid[order]]
    widths = x1 - x0 + 1
    total_pairs = int((widths[order] * (y1 - y0 + 1)[order]).sum()) if n else 0
    if total_pairs == 0:  # nothing lands; the zero map still depends on the inputs for autograd
        out = out + 0 * (features.sum() + opacities.sum() + means2d.sum() + cov2d.sum())
        return out.view(batch_size, height, width, channels).permute(0, 3, 1, 2).contiguous()
    bands = max(1, -(-total_pairs * max(channels, 8) // max_elements))
    band_rows = max(1, -(-height // bands))

    a, b, c = cov2d.unbind(1)
    det = a * c - b * b
    conic = torch.stack([c / det, -b / det, a / det], dim=1)
    for r0 in range(0, height, band_rows):
        r1 = min(height, r0 + band_rows)
        by0, by1 = y0.clamp(min=r0), y1.clamp(max=r1 - 1)
        counts = widths[order] * (by1 - by0 + 1)[order].clamp(min=0)
        hit = counts > 0
        gauss, counts = order[hit], counts[hit]
        if gauss.numel() == 0:
            continue
        # Pairs in compositing order of their Gaussians; a stable sort by pixel keeps that order per pixel.
        gid = torch.repeat_interleave(gauss, counts)
        first = torch.repeat_interleave(torch.cumsum(counts, 0) - counts, counts)
        local = torch.arange(gid.numel(), device=gid.device) - first
        px = x0[gid] + local % widths[gid]
        py = by0[gid] + torch.div(local, widths[gid], rounding_mode="floor")
        # Skipped pairs (alpha < alpha_min) never matter: drop them before the per-channel work.
        with torch.no_grad():
            hit = _pair_alpha(means2d, conic, opacities, gid, px, py, alpha_max) >= alpha_min
        gid, px, py = gid[hit], px[hit], py[hit]
        key, perm = torch.sort((batch_idx[gid] * height + py) * width + px, stable=True)
        gid, px, py = gid[perm], px[perm], py[perm]
        alpha = _pair_alpha(means2d, conic, opacities, gid, px, py, alpha_max)
        # T before each pair = exp(exclusive segmented cumsum of log(1 - alpha)), in float64 for the long sum.
        log_t = torch.log1p(-alpha.double())
        csum = torch.cumsum(log_t, 0)
        seg_start = torch.ones_like(key, dtype=torch.bool)
        seg_start[1:] = key[1:] != key[:-1]
        seg_id = torch.cumsum(seg_start.long(), 0) - 1
        base = (csum - log_t)[seg_start][seg_id]
        t_before = torch.exp(csum - log_t - base)
        # Compositing stops at the first Gaussian that would take T below t_min; T only falls after it.
        keep = torch.exp(csum - base).detach() >= t_min
        weight = torch.where(keep, alpha * t_before.to(alpha.dtype), torch.zeros_like(alpha))
        out.index_add_(0, key, weight[:, None] * features[gid])
    return out.view(batch_size, height, width, channels).permute(0, 3, 1, 2).contiguous()


def bev_gaussian_splat_ref(means: Tensor, scales: Tensor, rotations: Tensor, opacities: Tensor, features: Tensor,
                           batch_idx: Tensor, batch_size: int, bev_range: Sequence[float], bev_shape: Sequence[int],
                           *, eps2d: float = 0.3, alpha_min: float = 1 / 255, alpha_max: float = 0.99,
                           t_min: float = 1e-4, max_elements: int = 1 << 24) -> Tensor:
    """The 'torch' backend of `rgd3d_plugin.ops.bev_gaussian_splat` (same arguments, no input checks).

    Returns:
        Tensor,  # [B, C, H, W]
    """
    means2d, cov2d = project_gaussians_bev(means, scales, rotations, bev_range, bev_shape, eps2d)
    return rasterize_bev_ref(means2d, cov2d, opacities, features, means.detach(), batch_idx, int(batch_size),
                             int(bev_shape[0]), int(bev_shape[1]), alpha_min, alpha_max, t_min, max_elements)

"""Float64 loop oracle of the BEV Gaussian splat, transcribed from the op's contract (docs/ops.md, ref §12).

Deliberately naive: one Python loop over pixels and, inside, over the batch item's Gaussians in compositing
order, with scalar torch maths so that autograd gives the reference gradients. Use at tiny sizes only.
"""
import math

import torch


def _rotation(q):
    w, x, y, z = q / torch.sqrt((q * q).sum())
    return torch.stack([
        torch.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)]),
        torch.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)]),
        torch.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]),
    ])


def _compositing_key(g):
    """z descending (NaN last), then x ascending, then y ascending; one position keeps the input order."""
    z_key = (1, 0.0) if math.isnan(g["z"]) else (0, -g["z"])
    return (*z_key, g["x"], g["y"], g["index"])


def oracle_splat(means, scales, rotations, opacities, features, batch_idx, batch_size, bev_range, bev_shape,
                 eps2d=0.3, alpha_min=1 / 255, alpha_max=0.99, t_min=1e-4):
    """Returns [B, C, H, W] float64, differentiable in means (x, y), scales, rotations, opacities, features."""
    xmin, ymin, xmax, ymax = bev_range
    height, width = bev_shape
    dx, dy = (xmax - xmin) / width, (ymax - ymin) / height
    n, channels = features.shape
    gaussians = []
    for i in range(n):
        rot = _rotation(rotations[i])
        sigma = rot @ torch.diag(scales[i] ** 2) @ rot.T
        a = sigma[0, 0] / dx ** 2 + eps2d
        b = sigma[0, 1] / (dx * dy)
        c = sigma[1, 1] / dy ** 2 + eps2d
        det = a * c - b * b
        m = float((a + c).detach()) / 2
        lam = m + math.sqrt(max(0.1, m * m - float(det.detach())))
        gaussians.append(dict(
            u=(means[i, 0] - xmin) / dx - 0.5, v=(means[i, 1] - ymin) / dy - 0.5,
            inv=(c / det, -b / det, a / det), radius=math.ceil(3 * math.sqrt(lam)),
            x=float(means[i, 0].detach()), y=float(means[i, 1].detach()), z=float(means[i, 2].detach()),
            batch=int(batch_idx[i]), index=i))
    pixels = []
    for bi in range(batch_size):
        mine = sorted((g for g in gaussians if g["batch"] == bi), key=_compositing_key)
        for r in range(height):
            for col in range(width):
                acc = torch.zeros(channels, dtype=torch.float64)
                trans = 1.0
                for g in mine:
                    u, v = float(g["u"].detach()), float(g["v"].detach())
                    if abs(col - u) > g["radius"] or abs(r - v) > g["radius"]:
                        continue
                    ox, oy = col - g["u"], r - g["v"]
                    ia, ib, ic = g["inv"]
                    q = ia * ox * ox + 2 * ib * ox * oy + ic * oy * oy
                    alpha = torch.clamp(opacities[g["index"]] * torch.exp(-0.5 * q), max=alpha_max)
                    if float(alpha.detach()) < alpha_min:
                        continue
                    if float((trans * (1 - alpha)).detach()) < t_min:
                        break
                    acc = acc + features[g["index"]] * alpha * trans
                    trans = trans * (1 - alpha)
                pixels.append(acc)
    return torch.stack(pixels).view(batch_size, height, width, channels).permute(0, 3, 1, 2)

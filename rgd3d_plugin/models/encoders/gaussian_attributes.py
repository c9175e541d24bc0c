"""Gaussian attribute prediction: per-point descriptor → one Linear → mean, scale, rotation, opacity, feature."""
import math
from typing import Sequence, Tuple

import torch
import torch.nn.functional as F
from torch import nn

# Output rows of the Linear: 3 offset, 3 scale, 4 quaternion (w, x, y, z), 1 opacity, then the features.
_OFFSET, _SCALE, _ROT, _OPACITY, _FEAT = slice(0, 3), slice(3, 6), slice(6, 10), 10, 11


def point_geometry(xyz: torch.Tensor) -> torch.Tensor:
    """[N, 3] → [N, 3] (range r, azimuth atan2(y, x), polar elevation from +z).

    The elevation is atan2(√(x² + y²), z), equal to the authors' arccos(z / r) for r > 0 (ref §8) and
    finite (0) at the sensor origin, where arccos(z / r) is NaN.
    """
    x, y, z = xyz.unbind(-1)
    planar = torch.hypot(x, y)
    return torch.stack([torch.hypot(planar, z), torch.atan2(y, x), torch.atan2(planar, z)], dim=-1)


class GaussianAttributes(nn.Module):
    """descriptor = [r, azimuth, elevation, raw features, *aggregated]; g = Linear(descriptor) (11 + D values).

    μ = p + (2σ(g₀:₃) − 1)·max_offset, s = σ(g₃:₆)·max_scale, q = g₆:₁₀/‖g₆:₁₀‖ (w, x, y, z),
    o = σ(g₁₀) if pred_opacities else 1, features = g₁₁:. The offset rows start at zero (authors), so with
    max_offset > 0 the means start at the points. Authors' values (ref §11): max_offset 0, max_scale 1 m,
    pred_opacities False.

    Args:
        descriptor_channels: 3 + C + the widths of the aggregated features.
        out_channels: D, feature channels of each Gaussian.
        max_offset: largest mean offset per axis in metres (0: the means are the points).
        max_scale: largest standard deviation in metres.
        pred_opacities: predict opacities instead of fixing them at 1.
    """

    def __init__(self, descriptor_channels: int, out_channels: int, max_offset: float = 0.0,
                 max_scale: float = 1.0, pred_opacities: bool = False):
        super().__init__()
        if not (math.isfinite(max_offset) and max_offset >= 0):
            raise ValueError(f"gaussian_cfg.max_offset must be finite and >= 0, got {max_offset!r}")
        if not (math.isfinite(max_scale) and max_scale > 0):
            raise ValueError(f"gaussian_cfg.max_scale must be finite and > 0, got {max_scale!r}")
        self.max_offset = float(max_offset)
        self.max_scale = float(max_scale)
        self.pred_opacities = bool(pred_opacities)
        self.linear = nn.Linear(descriptor_channels, _FEAT + out_channels)
        self.init_weights()

    def init_weights(self) -> None:
        """Zeroes the offset rows (weights and biases), as the authors do."""
        with torch.no_grad():
            self.linear.weight[_OFFSET].zero_()
            self.linear.bias[_OFFSET].zero_()

    def forward(self, xyz: torch.Tensor, feats: torch.Tensor,
                aggregated: Sequence[torch.Tensor]) -> Tuple[torch.Tensor, ...]:
        """Args: xyz [N, 3]; feats [N, C] raw features; aggregated: [N, D_k] tensors (LFA, GFA).

        Returns:
            means [N, 3], scales [N, 3], rotations [N, 4], opacities [N], features [N, D].
        """
        g = self.linear(torch.cat([point_geometry(xyz), feats, *aggregated], dim=-1))
        means = xyz
        if self.max_offset > 0:
            means = xyz + (2 * torch.sigmoid(g[:, _OFFSET]) - 1) * self.max_offset
        scales = torch.sigmoid(g[:, _SCALE]) * self.max_scale
        rotations = F.normalize(g[:, _ROT], dim=-1)
        opacities = torch.sigmoid(g[:, _OPACITY]) if self.pred_opacities else g.new_ones(g.shape[0])
        return means, scales, rotations, opacities, g[:, _FEAT:]

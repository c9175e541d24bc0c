"""Local feature aggregation (LFA): a linear PointNet over each point's spherical neighbourhood."""
import torch
import torch.nn.functional as F
from torch import nn

from rgd3d_plugin.ops import radius_neighbors

_REDUCTIONS = ("mean", "max")


class LocalFeatureAggregation(nn.Module):
    """f_LFA(i) = reduce_{j : ‖p_j − p_i‖ < radius} Linear([f_j, p_j − p_i]), i itself included.

    The Linear is affine, so Linear([f_j, p_j − p_i]) = g_j − W_p p_i + b with g_j = W_f f_j + W_p p_j:
    every point is projected once, g is reduced over the neighbour pairs, then W_p p_i and b are applied
    per centre. Exact for the mean and for the max (the per-centre term is constant within a
    neighbourhood). Memory is O(pairs), never N × N. No activation, as in the authors' block (ref §9).

    Args:
        in_channels: C, feature channels per point (the raw features, xyz included).
        out_channels: D.
        radius: neighbourhood radius in metres (authors: 0.32).
        reduce: 'mean' (authors) or 'max'.
        backend: backend of `rgd3d_plugin.ops.radius_neighbors` ('auto', 'cpu', 'cuda', 'torch').
    """

    def __init__(self, in_channels: int, out_channels: int, radius: float = 0.32, reduce: str = "mean",
                 backend: str = "auto"):
        super().__init__()
        if reduce not in _REDUCTIONS:
            raise ValueError(f"lfa_cfg.reduce must be one of {_REDUCTIONS}, got {reduce!r}")
        if not radius > 0:
            raise ValueError(f"lfa_cfg.radius must be > 0, got {radius!r}")
        self.in_channels = in_channels
        self.radius = float(radius)
        self.reduce = reduce
        self.backend = backend
        # Weight columns: [features (C), offset p_j − p_i (3)], the authors' layout.
        self.linear = nn.Linear(in_channels + 3, out_channels)

    def forward(self, xyz: torch.Tensor, feats: torch.Tensor, batch_idx: torch.Tensor) -> torch.Tensor:
        """Aggregates every point's neighbourhood.

        Args:
            xyz: [N, 3] coordinates in metres.
            feats: [N, C] point features.
            batch_idx: [N] int64 frame of each point (neighbours never cross frames).

        Returns:
            [N, D] aggregated features.
        """
        center, neighbor = radius_neighbors(xyz, batch_idx, self.radius, backend=self.backend)
        w_feat = self.linear.weight[:, :self.in_channels]
        w_pos = self.linear.weight[:, self.in_channels:]
        pos_term = F.linear(xyz, w_pos)  # [N, D]
        projected = F.linear(feats, w_feat) + pos_term  # g_j
        gathered = projected.index_select(0, neighbor)  # [P, D]
        out_shape = (xyz.shape[0], projected.shape[1])
        if self.reduce == "mean":
            counts = torch.zeros(xyz.shape[0], dtype=projected.dtype, device=xyz.device)
            counts.index_add_(0, center, torch.ones_like(center, dtype=projected.dtype))
            summed = projected.new_zeros(out_shape).index_add_(0, center, gathered)
            reduced = summed / counts.clamp_min(1)[:, None]  # every point is its own neighbour: counts >= 1
        else:
            index = center[:, None].expand(-1, projected.shape[1])
            reduced = projected.new_zeros(out_shape).scatter_reduce_(0, index, gathered, "amax", include_self=False)
        return reduced - pos_term + self.linear.bias

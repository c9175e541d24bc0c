"""Global feature aggregation (GFA): one self-attention block over the points of each frame."""
from typing import Optional

import torch
import torch.nn.functional as F
from torch import nn

from .frames import Frames

_RESIDUALS = ("normed", "input")


class GlobalFeatureAggregation(nn.Module):
    """x = Linear(f); x̂ = LN₁(x); h = Attn(x̂) + r; out = FFN(LN₂(h)) + h, attention within each frame only.

    The defaults reproduce the authors' `PointAttention` (ref §10): single head, unscaled logits
    (qk_scale=1.0), no output projection, the residual r = x̂ (the normalised input), FFN
    Linear → GELU → Linear, LayerNorm eps 1e-5, no dropout. `num_heads`, `qk_scale=None` (1/√d_head),
    `out_proj=True` and `residual='input'` give the standard pre-norm transformer block (paper eq. 2).
    Frames are padded to the longest and attended in one `scaled_dot_product_attention` call with a
    key-padding mask, so no frame ever attends to another and there is no per-frame loop.

    Args:
        in_channels: C, raw feature channels.
        out_channels: D (divisible by num_heads).
        num_heads: attention heads.
        qk_scale: logit scale; 1.0 = the authors' unscaled logits, None = 1/√(D / num_heads).
        residual: 'normed' (authors: added to LN₁(x)) or 'input' (added to x).
        out_proj: apply a Linear(D, D) to the attention output.
        ffn_channels: hidden width of the FFN (default D).
        ln_eps: LayerNorm epsilon.
    """

    def __init__(self, in_channels: int, out_channels: int, num_heads: int = 1, qk_scale: Optional[float] = 1.0,
                 residual: str = "normed", out_proj: bool = False, ffn_channels: Optional[int] = None,
                 ln_eps: float = 1e-5):
        super().__init__()
        if out_channels % num_heads:
            raise ValueError(f"gfa_cfg.num_heads = {num_heads} must divide out_channels = {out_channels}")
        if residual not in _RESIDUALS:
            raise ValueError(f"gfa_cfg.residual must be one of {_RESIDUALS}, got {residual!r}")
        self.num_heads = num_heads
        self.qk_scale = qk_scale
        self.residual = residual
        hidden = ffn_channels or out_channels
        self.input_proj = nn.Linear(in_channels, out_channels)
        self.norm1 = nn.LayerNorm(out_channels, eps=ln_eps)
        self.q_proj = nn.Linear(out_channels, out_channels)
        self.k_proj = nn.Linear(out_channels, out_channels)
        self.v_proj = nn.Linear(out_channels, out_channels)
        self.out_proj = nn.Linear(out_channels, out_channels) if out_proj else nn.Identity()
        self.norm2 = nn.LayerNorm(out_channels, eps=ln_eps)
        self.ffn = nn.Sequential(nn.Linear(out_channels, hidden), nn.GELU(), nn.Linear(hidden, out_channels))

    def _attend(self, x: torch.Tensor, frames: Frames) -> torch.Tensor:
        """Self-attention of x [N, D] within each frame, batched over padded frames."""
        n, d = x.shape
        b, length, heads = frames.batch_size, frames.max_len, self.num_heads
        dense = frames.in_order and not frames.ragged  # equal frames in order: padding is a reshape

        def padded_heads(t: torch.Tensor) -> torch.Tensor:  # [N, D] -> [B, heads, L, D / heads]
            padded = t.view(b, length, d) if dense else t.new_zeros(b, length, d).index_put(
                (frames.batch_idx, frames.pos), t)
            return padded.view(b, length, heads, d // heads).transpose(1, 2)

        mask = None
        if frames.ragged:
            valid = torch.arange(length, device=x.device) < frames.counts[:, None]  # [B, L]
            # An empty frame may attend to its padding: its rows are never read, but must stay finite.
            mask = (valid | (frames.counts == 0)[:, None])[:, None, None, :]
        out = F.scaled_dot_product_attention(padded_heads(self.q_proj(x)), padded_heads(self.k_proj(x)),
                                             padded_heads(self.v_proj(x)), attn_mask=mask, scale=self.qk_scale)
        out = out.transpose(1, 2).reshape(b, length, d)
        return out.reshape(n, d) if dense else out[frames.batch_idx, frames.pos]

    def forward(self, feats: torch.Tensor, frames: Frames) -> torch.Tensor:
        """Args: feats [N, C]; frames: the packed layout of the points. Returns [N, D]."""
        x = self.input_proj(feats)
        normed = self.norm1(x)
        attended = self._attend(normed, frames) if x.shape[0] > 0 else torch.zeros_like(normed)
        h = self.out_proj(attended) + (normed if self.residual == "normed" else x)
        return self.ffn(self.norm2(h)) + h

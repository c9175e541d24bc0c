"""Keeping diverging predictions finite before a loss."""
import torch


def clamp_finite(x: torch.Tensor, bound: float) -> torch.Tensor:
    """NaN -> 0, then everything clamped into [-bound, bound] (so +-inf -> +-bound).

    A loss of a diverging or NaN prediction is then large but finite, and its gradient is defined.
    """
    return torch.nan_to_num(x, nan=0.0, posinf=bound, neginf=-bound).clamp(-bound, bound)

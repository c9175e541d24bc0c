"""Pure-PyTorch greedy non-maximum suppression of score-sorted candidates, batched and on the tensors' device.

Each round keeps, in every row at once, the best candidate still standing and removes the candidates it
suppresses, so min(K, post_max_size) rounds give the greedy answer truncated to post_max_size, with no host
sync. A round compares one candidate per row with the others, so the work is O(post_max_size K), never a
K x K matrix. It is production code, not only a reference: the heads' `rotated_nms` runs it (by rotated IoU),
and `circle_nms_ref.py`, the reference of the compiled `circle_nms`, runs it by centre distance; the rounds
unroll under torch.export, which is why the compiled `circle_nms` exists.
"""
from typing import Callable

import torch


def greedy_suppression(suppresses: Callable[[torch.Tensor], torch.Tensor], valid: torch.Tensor,
                       post_max_size: int) -> torch.Tensor:
    """The greedy NMS pass.

    Args:
        suppresses: maps the index [B, 1] of each row's kept candidate to the [B, K] bool mask of the
            candidates it suppresses.
        valid: [B, K] bool candidates taking part (the others neither suppress nor are kept); each row is
            sorted by descending score.
        post_max_size: at most this many kept per row (the best ones).

    Returns:
        [B, K] bool mask of the kept candidates.
    """
    b, k = valid.shape
    keep = torch.zeros_like(valid)
    if k == 0:
        return keep
    order = torch.arange(k, device=valid.device).expand(b, k)
    remaining = valid.clone()
    for _ in range(min(k, post_max_size)):
        picked = remaining.any(dim=1, keepdim=True)  # [B, 1]
        first = torch.where(remaining, order, k).min(dim=1, keepdim=True).values.clamp(max=k - 1)
        chosen = order == first
        keep |= chosen & picked
        remaining &= ~((suppresses(first) | chosen) & picked)
    return keep

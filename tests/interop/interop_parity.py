"""Helpers of the parity tests: non-trivial weights, strict weight transfer and detection comparison."""
import math

import torch
from torch import nn

TOL = dict(rtol=1e-5, atol=1e-5)


def randomize_batch_norms(model: nn.Module, seed: int = 0) -> None:
    """Gives every BatchNorm random affine parameters and running statistics, so that eval-mode outputs
    depend on all of them (fresh BN in eval mode is close to the identity)."""
    gen = torch.Generator().manual_seed(seed)
    for module in model.modules():
        if isinstance(module, nn.modules.batchnorm._BatchNorm):
            n = module.num_features
            with torch.no_grad():
                module.weight.copy_(1 + 0.2 * torch.randn(n, generator=gen))
                module.bias.copy_(0.2 * torch.randn(n, generator=gen))
                module.running_mean.copy_(0.2 * torch.randn(n, generator=gen))
                module.running_var.copy_(0.5 + torch.rand(n, generator=gen))


def load_strictly(ours: nn.Module, theirs: nn.Module) -> None:
    """mmdet3d's state dict into ours with strict=True: every key and shape must match, none left over."""
    ours.load_state_dict(theirs.state_dict(), strict=True)


def box_tensor(boxes) -> torch.Tensor:
    """mmdet3d box objects or plain tensors -> [K, D] tensor."""
    return boxes.tensor if hasattr(boxes, "tensor") else boxes


def _tied_values(*scores: torch.Tensor) -> set:
    """Score values that occur more than once within any one of the lists."""
    tied = set()
    for s in scores:
        values, counts = torch.unique(s, return_counts=True)
        tied |= set(values[counts > 1].tolist())
    return tied


# Yaw is atan2 of the head's two rot outputs. With untrained weights these are small, and atan2 magnifies their
# fp32 rounding (seen: 1e-4 rad on an AMD EPYC); the rot maps themselves are compared within 1e-5 by the
# module parity tests.
YAW_ATOL = 1e-3


def assert_same_detections(theirs, ours, box_columns: int) -> int:
    """Same boxes, scores and labels apart from exactly tied scores (whose order, and hence which box a
    top-K or NMS keeps, is implementation-defined). Returns the number of boxes compared.

    Args:
        theirs, ours: InstanceData with bboxes_3d, scores_3d, labels_3d of one frame.
        box_columns: columns compared (7, or 9 with velocity); yaw (column 6) modulo 2 pi, within YAW_ATOL.
    """
    tb, ob = box_tensor(theirs.bboxes_3d), box_tensor(ours.bboxes_3d)
    assert ob.shape[1] >= box_columns, f"our boxes have {ob.shape[1]} columns, expected {box_columns}"
    tied = _tied_values(theirs.scores_3d, ours.scores_3d)
    rows_t, rows_o = [], []
    for boxes, scores, labels, rows in ((tb, theirs.scores_3d, theirs.labels_3d, rows_t),
                                        (ob, ours.scores_3d, ours.labels_3d, rows_o)):
        order = sorted(range(len(scores)), key=lambda i: (int(labels[i]), -float(scores[i])))
        rows.extend((int(labels[i]), float(scores[i]), boxes[i, :box_columns].double())
                    for i in order if float(scores[i]) not in tied)
    assert [r[0] for r in rows_t] == [r[0] for r in rows_o], "labels differ"
    for (_, st, bt), (_, so, bo) in zip(rows_t, rows_o):
        assert math.isclose(st, so, rel_tol=1e-5, abs_tol=1e-6), (st, so)
        diff = (bt - bo).abs()
        yaw_diff = abs(math.remainder(float(bt[6] - bo[6]), 2 * math.pi))
        diff[6] = 0.0
        assert diff.max() <= 1e-5 * max(1.0, float(bt.abs().max())), (bt, bo)
        assert yaw_diff <= YAW_ATOL, (bt, bo, yaw_diff)
    return len(rows_t)

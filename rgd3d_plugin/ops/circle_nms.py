"""`circle_nms`: greedy suppression of score-sorted candidates by squared BEV centre distance (mmdet3d's).

The compiled op (csrc/ops/circle_nms.cpp, CPU and CUDA backends) scans each row's candidates once. It exists
for export: the vectorised reference `circle_nms_ref` runs up to post_max_size rounds of small tensor ops,
which torch.export unrolls into one enormous graph (83 rounds per task in the paper's configs) that takes
AOTInductor minutes to compile; the op is one node. Both give the same mask bit for bit.
"""
import torch

from . import dispatch
from .circle_nms_ref import circle_nms_ref
from .tensor_checks import FLOATS, check_tensor

_OP_NAME = "circle_nms"


def _check_tensors(centers, valid, fake: bool = False) -> None:
    check_tensor(_OP_NAME, "centers", centers, ("B", "K", 2), FLOATS, fake=fake)
    rows = (("B", centers.shape[0]), ("K", centers.shape[1]))
    check_tensor(_OP_NAME, "valid", valid, rows, torch.bool, like=("centers", centers), fake=fake)


def _fake(centers, valid, dist_thresh, post_max_size):
    """Fake kernel: the compiled kernels' shape, dtype and device checks; the mask has valid's shape."""
    _check_tensors(centers, valid, fake=True)
    return torch.empty_like(valid)


def _check_inputs(centers, valid, dist_thresh, post_max_size) -> None:
    _check_tensors(centers, valid)
    if dispatch.tracing():  # the scalars were checked eagerly, and may be symbolic now
        return
    if isinstance(dist_thresh, bool) or not isinstance(dist_thresh, (int, float)):
        raise TypeError(f"{_OP_NAME}: dist_thresh must be a number, got {dist_thresh!r}")
    if isinstance(post_max_size, bool) or not isinstance(post_max_size, int) or post_max_size < 0:
        raise ValueError(f"{_OP_NAME}: post_max_size must be an int >= 0, got {post_max_size!r}")


def circle_nms(centers: torch.Tensor, valid: torch.Tensor, dist_thresh: float, post_max_size: int, *,
               backend: str = "auto") -> torch.Tensor:
    """Greedy circle NMS: candidate j is suppressed when some kept candidate i < j has |c_i - c_j|^2 <= dist_thresh.

    The threshold is a squared distance, compared in the centres' dtype; a NaN centre suppresses nothing.

    Args:
        centers: [B, K, 2] BEV centres, each row sorted by descending score.
        valid: [B, K] bool candidates taking part (the others neither suppress nor are kept).
        dist_thresh: squared-distance threshold in m^2.
        post_max_size: at most this many kept per row (the best ones).
        backend: 'auto', 'cpu', 'cuda' or 'torch' (`circle_nms_ref`), chosen by `dispatch.select_backend`
            ('auto': the compiled backend of the device when it is built, else the reference).

    Returns:
        [B, K] bool mask of the kept candidates.

    Raises:
        TypeError / ValueError: naming the argument that has the wrong type, shape, device or value.
        RuntimeError: when the compiled backend asked for by name is not built.
    """
    _check_inputs(centers, valid, dist_thresh, post_max_size)
    # The reference gives the same mask, only slower (and unrolled under torch.export).
    if dispatch.select_backend(_OP_NAME, backend, centers.device, library_op=_OP_NAME) == "torch":
        return circle_nms_ref(centers, valid, dist_thresh, post_max_size)
    return torch.ops.rgd3d_plugin.circle_nms(centers.detach(), valid, float(dist_thresh), int(post_max_size))


def _register() -> None:
    """Fake kernel of the compiled op; a no-op when the library is not built or predates the op."""
    if not dispatch.has_op(_OP_NAME):
        return
    torch.library.register_fake("rgd3d_plugin::circle_nms")(_fake)


_register()

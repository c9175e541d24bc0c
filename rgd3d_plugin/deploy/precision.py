"""bf16 for the convolutional parts of a detector: autocast and channels_last, the rest in fp32.

At the paper's VoD size the detector is convolution-bound (backbone, neck and head are 99% of a CPU frame),
and CPUs with AMX or AVX512-BF16 run bf16 convolutions several times faster in channels_last. The encoder's
geometry, the splat and the box decoding keep fp32: `bf16_convolutions` enters autocast only inside the
forward of `CONV_PARTS` (through forward hooks that are removed on exit) and returns the head's maps in fp32,
so decoding and NMS never see bf16. Torch only: `rgd3d_plugin.deploy` must import without mmengine.
"""
import contextlib
from typing import Iterator, List, Optional, Tuple

import torch
from torch import nn

PRECISIONS = ("fp32", "bf16")
# The detector's convolutional parts, by their mmdet3d attribute names; the first one receives the BEV map.
CONV_PARTS = ("pts_backbone", "pts_neck", "pts_bev_proj", "pts_bbox_head")
_HEAD = "pts_bbox_head"


def check_precision(precision: str) -> str:
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {PRECISIONS}, got {precision!r}")
    return precision


def bf16_supported(device: torch.device) -> bool:
    """Whether `device` computes bf16 convolutions natively (CPU: AMX or AVX512-BF16; CUDA: compute >= 8.0)."""
    device = torch.device(device)
    if device.type == "cuda":
        return torch.cuda.is_available() and torch.cuda.is_bf16_supported()
    if device.type == "cpu":
        return bool(torch.cpu._is_amx_tile_supported() or torch.cpu._is_avx512_bf16_supported())
    return False


def resolve_precision(precision: str, device: torch.device) -> Tuple[str, Optional[str]]:
    """The precision to run at, and a note to log when bf16 was asked for but `device` lacks it.

    Returns:
        ('bf16', None), ('fp32', None) or ('fp32', note).
    """
    check_precision(precision)
    if precision == "bf16" and not bf16_supported(device):
        return "fp32", (f"precision bf16: {torch.device(device)} has no native bf16 support (a CPU needs AMX or "
                        f"AVX512-BF16); running in fp32 instead")
    return precision, None


def conv_parts(model: nn.Module) -> List[Tuple[str, nn.Module]]:
    """The detector's convolutional submodules that exist (pts_neck and pts_bev_proj may be None)."""
    if getattr(model, _HEAD, None) is None or getattr(model, CONV_PARTS[0], None) is None:
        raise ValueError(f"{type(model).__name__} has no {CONV_PARTS[0]} and {_HEAD}: bf16 needs a detector "
                         f"with mmdet3d's attribute names")
    return [(name, getattr(model, name)) for name in CONV_PARTS if getattr(model, name, None) is not None]


def to_channels_last(model: nn.Module) -> nn.Module:
    """Stores the 4D weights of the convolutional parts in channels_last (values unchanged)."""
    for _, module in conv_parts(model):
        module.to(memory_format=torch.channels_last)
    return model


def _to_fp32(outputs):
    return torch.utils._pytree.tree_map(
        lambda t: t.float() if isinstance(t, torch.Tensor) and t.is_floating_point() else t, outputs)


@contextlib.contextmanager
def bf16_convolutions(model: nn.Module, enabled: bool = True) -> Iterator[None]:
    """Within the block, the detector's convolutional parts run under bf16 autocast in channels_last.

    Each part enters autocast in a forward pre-hook and leaves it in a forward hook that also runs when
    the forward raises; the head's outputs come back as fp32. With `enabled=False` nothing changes.
    """
    if not enabled:
        yield
        return
    handles = []
    for name, module in conv_parts(model):
        contexts: List[torch.autocast] = []

        def enter(mod, args, first=name == CONV_PARTS[0], contexts=contexts):
            device_type = next(mod.parameters()).device.type
            ctx = torch.autocast(device_type=device_type, dtype=torch.bfloat16)
            ctx.__enter__()
            contexts.append(ctx)
            if first:  # the splatted BEV map arrives in the default (NCHW) layout
                return (args[0].contiguous(memory_format=torch.channels_last),) + tuple(args[1:])
            return None

        def leave(mod, args, output, head=name == _HEAD, contexts=contexts):
            if contexts:  # empty only when the pre-hook itself failed
                contexts.pop().__exit__(None, None, None)
            return _to_fp32(output) if head else None

        handles.append(module.register_forward_pre_hook(enter))
        handles.append(module.register_forward_hook(leave, always_call=True))
    try:
        yield
    finally:
        for handle in handles:
            handle.remove()

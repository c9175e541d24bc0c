"""bf16 for the convolutional parts of a detector (backbone, neck, projection, head); the rest in fp32.

At the paper's VoD size the detector is convolution-bound, and CPUs with AMX or AVX512-BF16 run bf16
convolutions several times faster in channels_last. `to_bf16_convolutions` computes what
`torch.autocast(dtype=torch.bfloat16)` would compute there, with the casts done once instead of per call:
the convolution weights and biases are stored in bf16 and channels_last, the BEV map is cast to bf16 when it
enters the backbone, BatchNorm keeps its fp32 statistics (autocast leaves it alone too), and the head's maps
come back in fp32. So the encoder's geometry, the splat and the decoding with NMS never see bf16. The change
is two stateless forward hooks and the weights' dtype, so eager calls, torch.compile and torch.export all
see the same model. `init_detector` (apis/) and the export (deploy/) share it; it imports torch only, so that
`rgd3d_plugin.deploy` imports without mmengine.
"""
from typing import List, Optional, Tuple

import torch
from torch import nn

PRECISIONS = ("fp32", "bf16")
_CONV_TYPES = (nn.Conv1d, nn.Conv2d, nn.Conv3d, nn.ConvTranspose1d, nn.ConvTranspose2d, nn.ConvTranspose3d)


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


def conv_parts(model: nn.Module) -> List[nn.Module]:
    """The detector's convolutional parts, through its `dense_network()` interface (backbone, neck, projection,
    head: those that exist): the first receives the BEV map and the last returns the maps that are decoded."""
    if not callable(getattr(model, "dense_network", None)):
        raise ValueError(f"{type(model).__name__} has no dense_network(): bf16 needs a detector that exposes its "
                         f"convolutional part (RadarGaussianDet3D does)")
    return model.dense_network().conv_parts


def _bev_map_to_bf16(module: nn.Module, args: tuple) -> tuple:
    return (args[0].to(torch.bfloat16, memory_format=torch.channels_last),) + tuple(args[1:])


def _maps_to_fp32(module: nn.Module, args: tuple, output):
    return torch.utils._pytree.tree_map(
        lambda t: t.float() if isinstance(t, torch.Tensor) and t.is_floating_point() else t, output)


def to_bf16_convolutions(model: nn.Module) -> nn.Module:
    """Converts the detector in place: bf16 channels_last convolutions in backbone, neck, projection and head.

    Returns:
        `model`, whose `pts_backbone` casts its input to bf16 (channels_last) and whose `pts_bbox_head`
        returns fp32 maps. Idempotent.
    """
    parts = conv_parts(model)
    if getattr(model, "_bf16_convolutions", False):
        return model
    for part in parts:
        for module in part.modules():
            if isinstance(module, _CONV_TYPES):
                module.to(torch.bfloat16)
        part.to(memory_format=torch.channels_last)
    parts[0].register_forward_pre_hook(_bev_map_to_bf16)
    parts[-1].register_forward_hook(_maps_to_fp32)
    model._bf16_convolutions = True
    return model


def model_precision(model: nn.Module) -> str:
    """'bf16' after `to_bf16_convolutions`, else 'fp32'."""
    return "bf16" if getattr(model, "_bf16_convolutions", False) else "fp32"

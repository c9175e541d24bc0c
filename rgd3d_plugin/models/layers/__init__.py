"""Building blocks several model components share: norm / conv / ConvModule builders, the box code layout,
argument checks and small numeric helpers."""
from .arguments import require_default
from .box_code import (
    BOX_CODE_SIZE,
    BOX_CODE_SIZE_WITH_VELOCITY,
    BOX_SIZE,
    BOX_SIZE_WITH_VELOCITY,
    REGRESSION_HEADS,
    VELOCITY_HEAD,
    box_code_size,
    box_size,
)
from .conv import NO_BIAS_CONV_CFG, NO_BIAS_UPSAMPLE_CFG, build_activation_layer, build_conv_layer, build_upsample_layer
from .conv_module import ConvModule
from .finite import clamp_finite
from .norm import BEV_NORM_CFG, build_norm_layer
from .point_cloud_range import resolve_point_cloud_range

__all__ = ["require_default", "BOX_CODE_SIZE", "BOX_CODE_SIZE_WITH_VELOCITY", "BOX_SIZE", "BOX_SIZE_WITH_VELOCITY",
           "REGRESSION_HEADS", "VELOCITY_HEAD", "box_code_size", "box_size", "NO_BIAS_CONV_CFG", "NO_BIAS_UPSAMPLE_CFG",
           "build_activation_layer", "build_conv_layer", "build_upsample_layer", "ConvModule", "clamp_finite",
           "BEV_NORM_CFG", "build_norm_layer", "resolve_point_cloud_range"]

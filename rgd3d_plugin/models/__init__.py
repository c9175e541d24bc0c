"""Detector components, each registered in MODELS (or TASK_UTILS) when its subpackage is imported."""
from . import backbones, detectors, encoders, heads, layers, losses, necks, scatters, voxelization  # noqa: F401
from . import data_preprocessor  # noqa: F401

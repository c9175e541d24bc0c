"""Detector components, each registered in MODELS (or TASK_UTILS) when its subpackage is imported."""
# Imported for their side effect: each subpackage registers its modules.
from . import (  # noqa: F401
    backbones,
    data_preprocessor,
    detectors,
    encoders,
    heads,
    layers,
    losses,
    necks,
    scatters,
    voxelization,
)

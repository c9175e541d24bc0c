"""Deployment: exported detectors (`tools/export.py`) and their runners.

`load(path)` takes either export: an AOTInductor package (`.pt2`: runs with torch and the op library only,
no mmengine) or an OpenVINO folder (runs with numpy and `openvino` only: neither torch nor mmengine is
imported). This module imports neither itself; each runner is imported when it is used.
"""
import os
from typing import Optional

__all__ = ["DetectorRunner", "OpenVINODetector", "load"]


def load(path: str, device: Optional[str] = None, threads: Optional[int] = None):
    """Loads an exported detector: `boxes, scores, labels = load(path)(points)`.

    Args:
        path: a `.pt2` package, or an exported OpenVINO folder.
        device: for a `.pt2` package, where it runs (default the CPU; a package runs on the device type it was
            exported for). An OpenVINO folder runs on the CPU.
        threads: for an OpenVINO folder, its inference threads (default: every core).

    Returns:
        A `DetectorRunner` (torch tensors in and out) or an `OpenVINODetector` (numpy arrays in and out).
    """
    if os.path.isdir(str(path)):  # the OpenVINO loader says what a folder without a model lacks
        if device is not None and str(device) != "cpu":
            raise ValueError(f"{path}: an exported OpenVINO folder runs on the CPU, not on {device}")
        from .openvino.runner import load as load_openvino

        return load_openvino(str(path), threads)
    from .runner import load as load_package

    return load_package(str(path), device)


def __getattr__(name: str):
    if name == "DetectorRunner":
        from .runner import DetectorRunner

        return DetectorRunner
    if name == "OpenVINODetector":
        from .openvino.runner import OpenVINODetector

        return OpenVINODetector
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

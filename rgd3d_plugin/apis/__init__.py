"""Inference on a user's own radar frames: mmdet3d's `init_detector` / `inference_detector` and an inferencer."""
from .inference import inference_detector, init_detector
from .inferencer import RadarDet3DInferencer

__all__ = ["RadarDet3DInferencer", "inference_detector", "init_detector"]

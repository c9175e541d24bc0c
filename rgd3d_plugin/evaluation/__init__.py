"""Evaluation: KITTI-style AP engine, dataset protocols, mmengine metrics."""
from .folders import evaluate_kitti_folders
from .kitti_eval import kitti_eval
from .tj4d_metric import TJ4DMetric
from .vod_metric import VoDMetric

__all__ = ["kitti_eval", "evaluate_kitti_folders", "VoDMetric", "TJ4DMetric"]

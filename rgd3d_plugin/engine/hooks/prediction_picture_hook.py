"""Writes a BEV picture of each test frame's points, ground truth and predictions (tools/test.py --show-dir)."""
import logging
import os
import os.path as osp
from typing import Optional, Sequence

import numpy as np
from mmengine.hooks import Hook
from mmengine.logging import print_log

from rgd3d_plugin.datasets.ground_truth import radar_ground_truth
from rgd3d_plugin.registry import HOOKS


def gt_boxes_of(sample) -> np.ndarray:
    """A sample's ground truth as radar boxes [M, 7]: `gt_instances_3d` when packed, else the camera-frame
    `eval_ann_info` (DontCare left out), else none."""
    gt = sample.get("gt_instances_3d")
    if gt is not None and len(gt.bboxes_3d):
        return gt.bboxes_3d.detach().cpu().numpy().astype(np.float64)
    annos = sample.metainfo.get("eval_ann_info")
    if not annos:
        return np.zeros((0, 7))
    return radar_ground_truth(annos, sample.metainfo["calib"])[0]


@HOOKS.register_module()
class PredictionPictureHook(Hook):
    """After each test iteration, `<show_dir>/<frame>_bev.png`: points, ground truth, predictions, ego.

    Args:
        show_dir: the folder of pictures.
        point_cloud_range: [xmin, ymin, zmin, xmax, ymax, zmax], the picture's extent (None: fitted).
        score_thr: the lowest prediction score drawn.
    """

    priority = "LOW"

    def __init__(self, show_dir: str, point_cloud_range: Optional[Sequence[float]] = None,
                 score_thr: float = 0.1) -> None:
        if point_cloud_range is not None and len(point_cloud_range) != 6:
            raise ValueError(f"point_cloud_range must be [xmin, ymin, zmin, xmax, ymax, zmax], "
                             f"got {point_cloud_range}")
        self.show_dir = show_dir
        self.point_cloud_range = None if point_cloud_range is None else [float(v) for v in point_cloud_range]
        self.score_thr = score_thr
        self._warned = False
        os.makedirs(show_dir, exist_ok=True)

    def after_test_iter(self, runner, batch_idx: int, data_batch=None, outputs=None) -> None:
        from rgd3d_plugin.visualization import save_bev

        if not outputs or "pred_instances_3d" not in outputs[0]:
            if not self._warned:
                print_log("PredictionPictureHook: the model's outputs hold no pred_instances_3d; no pictures",
                          logger="current", level=logging.WARNING)
                self._warned = True
            return
        inputs = data_batch.get("inputs", {}) if isinstance(data_batch, dict) else {}
        for sample, points in zip(outputs, inputs.get("points", [None] * len(outputs))):
            pred, frame = sample.pred_instances_3d, str(sample.metainfo["sample_idx"])
            save_bev(osp.join(self.show_dir, f"{frame}_bev.png"), points, gt_boxes_of(sample), pred.bboxes_3d,
                     pred.scores_3d, self.point_cloud_range, self.score_thr, title=f"frame {frame}")

"""What the inferencer writes per frame: `<id>.json`, `kitti/<id>.txt` (with a calibration), `<id>_bev.png`.

Files are written to a temporary name and renamed, so an interrupted run never leaves a half-written file.
"""
import json
import os
from typing import Dict, List, Optional, Sequence

import numpy as np
from mmengine.config import Config

from rgd3d_plugin.datasets.kitti_io import write_kitti_result
from rgd3d_plugin.registry import METRICS
from rgd3d_plugin.runtime.atomic_write import atomic_write
from rgd3d_plugin.structures.boxes import radar_boxes_to_kitti_annos

BOX_FORMAT = "x, y, z_bottom, dx, dy, dz, yaw: radar frame (x forward, y left, z up), metres and radians"


def kitti_limit_range(cfg: Config) -> List[float]:
    """The radar-frame range of the KITTI conversion: the test evaluator's `pcd_limit_range` (or its default),
    else the config's `point_cloud_range`."""
    evaluator = cfg.get("test_evaluator")
    if isinstance(evaluator, dict):
        if "pcd_limit_range" in evaluator:
            return [float(v) for v in evaluator["pcd_limit_range"]]
        metric = METRICS.get(evaluator.get("type")) if evaluator.get("type") else None
        default = getattr(metric, "DEFAULT_PCD_LIMIT_RANGE", None)
        if default is not None:
            return [float(v) for v in default]
    if cfg.get("point_cloud_range") is None:
        raise ValueError(f"{cfg.filename}: no test_evaluator.pcd_limit_range and no point_cloud_range for the "
                         f"KITTI label files")
    return [float(v) for v in cfg.point_cloud_range]


def select(pred, score_thr: float):
    """(boxes [K, 7], scores [K], labels [K]) numpy of a sample's predictions with score >= score_thr."""
    inst = pred.pred_instances_3d
    keep = inst.scores_3d >= score_thr
    return (inst.bboxes_3d[keep].detach().cpu().numpy(), inst.scores_3d[keep].detach().cpu().numpy(),
            inst.labels_3d[keep].detach().cpu().numpy())


def frame_record(pred, class_names: Sequence[str], score_thr: float, config: Optional[str],
                 checkpoint: Optional[str], precision: str) -> Dict:
    """The JSON-ready dict of one frame (mmdet3d's `bboxes_3d`, `scores_3d`, `labels_3d` keys)."""
    meta = pred.metainfo
    return arrays_record(str(meta.get("sample_idx")), str(meta.get("lidar_path")), *select(pred, score_thr),
                         class_names, score_thr, config, checkpoint, precision)


def arrays_record(frame: str, source: str, boxes: np.ndarray, scores: np.ndarray, labels: np.ndarray,
                  class_names: Sequence[str], score_thr: float, config: Optional[str], checkpoint: Optional[str],
                  precision: str) -> Dict:
    """`frame_record` of predictions given as arrays (boxes [K, 7], scores [K], labels [K], already selected)."""
    boxes, scores, labels = (np.asarray(a) for a in (boxes, scores, labels))
    return dict(frame=frame, source=source, config=config, checkpoint=checkpoint, precision=precision,
                score_thr=score_thr, box_format=BOX_FORMAT, class_names=list(class_names),
                bboxes_3d=boxes.astype(np.float64).tolist(), scores_3d=scores.astype(np.float64).tolist(),
                labels_3d=labels.astype(np.int64).tolist(), label_names=[class_names[int(i)] for i in labels])


def write_json(out_dir: str, record: Dict) -> str:
    path = os.path.join(out_dir, f"{record['frame']}.json")
    # One key per line, each value compact (a box per row would be 9 lines in json's indented style).
    atomic_write(path, "{\n" + ",\n".join(f" {json.dumps(k)}: {json.dumps(v)}" for k, v in record.items()) + "\n}\n")
    return path


def write_kitti(out_dir: str, pred, class_names: Sequence[str], score_thr: float,
                limit_range: Sequence[float]) -> Optional[str]:
    """`kitti/<id>.txt` in the camera frame (boxes off the image or outside `limit_range` are dropped, as in
    the evaluation, ref §24); None when the sample has no calibration."""
    meta = pred.metainfo
    if "calib" not in meta:
        return None
    return write_kitti_arrays(out_dir, str(meta["sample_idx"]), *select(pred, score_thr), class_names,
                              meta["calib"], meta["image_shape"], limit_range)


def write_kitti_arrays(out_dir: str, frame: str, boxes: np.ndarray, scores: np.ndarray, labels: np.ndarray,
                       class_names: Sequence[str], calib: Dict[str, np.ndarray], image_shape: Sequence[int],
                       limit_range: Sequence[float]) -> str:
    """`write_kitti` of predictions given as arrays (already selected) with the frame's calibration."""
    annos = radar_boxes_to_kitti_annos(np.asarray(boxes), np.asarray(scores), np.asarray(labels), class_names,
                                       calib, image_shape, limit_range)
    folder = os.path.join(out_dir, "kitti")
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, f"{frame}.txt")
    write_kitti_result(path, annos)
    return path

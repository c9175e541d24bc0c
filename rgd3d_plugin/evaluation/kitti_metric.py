"""The shared part of VoDMetric and TJ4DMetric: radar-frame predictions -> KITTI results -> `kitti_eval`."""
import os
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np
import torch
from mmengine.evaluator import BaseMetric
from mmengine.logging import print_log

from rgd3d_plugin.datasets.kitti_io import write_kitti_result
from rgd3d_plugin.structures.boxes import radar_boxes_to_kitti_annos

from .kitti_eval import kitti_eval
from .protocols import get_protocol


def _item(obj: Any, key: str, where: str):
    """`obj[key]` for the dicts mmengine's Evaluator passes, `obj.key` for data elements."""
    if isinstance(obj, dict):
        if key in obj:
            return obj[key]
    elif hasattr(obj, key):
        return getattr(obj, key)
    raise ValueError(f"{where} has no '{key}'")


def _numpy(x) -> np.ndarray:
    return x.detach().cpu().numpy() if isinstance(x, torch.Tensor) else np.asarray(x)


class KittiStyleMetric(BaseMetric):
    """Base metric: converts each frame's predictions (ref §24) and evaluates with a protocol.

    Args:
        protocol: the `kitti_eval` protocol.
        pcd_limit_range: [xmin, ymin, zmin, xmax, ymax, zmax] radar-frame range; predictions whose
            bottom centre is not strictly inside are dropped (the authors use post_center_range).
        result_dir: if set, one KITTI result file per frame is written there (`<sample_idx>.txt`).
        protocol_options: passed to `kitti_eval` (`vod_devkit_1_0_3`, `tj4d_overall_map`).
        collect_device, prefix, collect_dir: see mmengine's BaseMetric.

    Class constants (read by apis/ and tools/ instead of the constructor's signature):
        DEFAULT_PCD_LIMIT_RANGE: the subclass's default `pcd_limit_range` (None: it has none).
        WRITES_KITTI_RESULT_FILES: the metric takes `result_dir` and writes KITTI result files there.
    """

    DEFAULT_PCD_LIMIT_RANGE: Optional[Tuple[float, ...]] = None
    WRITES_KITTI_RESULT_FILES: bool = True

    def __init__(self, protocol: str, pcd_limit_range: Sequence[float], result_dir: Optional[str] = None,
                 protocol_options: Optional[Dict] = None, collect_device: str = "cpu",
                 prefix: Optional[str] = None, collect_dir: Optional[str] = None) -> None:
        super().__init__(collect_device=collect_device, prefix=prefix, collect_dir=collect_dir)
        if len(pcd_limit_range) != 6:
            raise ValueError(f"pcd_limit_range must have 6 values, got {list(pcd_limit_range)}")
        self.protocol = protocol
        self.pcd_limit_range = [float(v) for v in pcd_limit_range]
        self.result_dir = result_dir
        self.protocol_options = dict(protocol_options or {})
        get_protocol(protocol, **self.protocol_options)  # a bad option fails here, not after a whole test run

    def _classes(self) -> List[str]:
        if not self.dataset_meta or "classes" not in self.dataset_meta:
            raise RuntimeError(f"{type(self).__name__} needs dataset_meta['classes'] (set by the Runner "
                               "from the dataset's metainfo)")
        return list(self.dataset_meta["classes"])

    def process(self, data_batch: Any, data_samples: Sequence) -> None:
        """Keeps each frame's ground-truth annos and its converted KITTI result dict (numpy, CPU).

        Args:
            data_batch: unused.
            data_samples: the model's outputs, dicts or Det3DDataSample, with `pred_instances_3d`
                (`bboxes_3d` [K, 7] radar frame, bottom z; `scores_3d` [K]; `labels_3d` [K]) and the
                metainfo `sample_idx`, `calib`, `image_shape`, `eval_ann_info`.
        """
        classes = self._classes()
        for sample in data_samples:
            idx = str(_item(sample, "sample_idx", "a data sample's metainfo"))
            where = f"data sample '{idx}'"
            pred = _item(sample, "pred_instances_3d", where)
            gt = _item(sample, "eval_ann_info", f"{where} metainfo (build the dataset with test_mode=True)")
            boxes = _numpy(_item(pred, "bboxes_3d", f"{where} pred_instances_3d")).astype(np.float64)
            scores = _numpy(_item(pred, "scores_3d", f"{where} pred_instances_3d")).astype(np.float64)
            labels = _numpy(_item(pred, "labels_3d", f"{where} pred_instances_3d")).astype(np.int64)
            dt = radar_boxes_to_kitti_annos(boxes.reshape(-1, 7), scores.reshape(-1), labels.reshape(-1),
                                            classes, _item(sample, "calib", where),
                                            _item(sample, "image_shape", where), self.pcd_limit_range)
            self.results.append(dict(sample_idx=idx, gt={k: np.asarray(v) for k, v in gt.items()}, dt=dt))

    def _write(self, results: List[Dict]) -> None:
        os.makedirs(self.result_dir, exist_ok=True)
        for r in results:
            write_kitti_result(os.path.join(self.result_dir, f"{r['sample_idx']}.txt"), r["dt"])
        print_log(f"wrote {len(results)} KITTI result files to {self.result_dir}", logger="current")

    def compute_metrics(self, results: List[Dict]) -> Dict[str, float]:
        """Writes the result files if asked, then evaluates; returns a flat dict of AP in percent."""
        results = sorted(results, key=lambda r: r["sample_idx"])
        if self.result_dir:
            self._write(results)
        ap = kitti_eval([r["gt"] for r in results], [r["dt"] for r in results], self._classes(),
                        self.protocol, **self.protocol_options)
        flat = {}
        for key, value in ap.items():
            if isinstance(value, dict):
                flat.update({f"{key}/{k}": float(v) for k, v in value.items()})
            else:
                flat[key] = float(value)
        return flat

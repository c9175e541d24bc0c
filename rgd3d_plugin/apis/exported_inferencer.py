"""Detection on a user's frames with an exported model (a `.pt2` package or an OpenVINO folder), writing the
same files as `RadarDet3DInferencer` does with a config and a checkpoint: `<id>.json`, with a calibration
`kitti/<id>.txt`, and `<id>_bev.png` on request. No config or checkpoint is read: what the files need (class
names, point columns, the dataset's camera and the evaluation range) comes from the export itself."""
import json
import os
from typing import Dict, List, Optional, Sequence

import numpy as np
import torch
from mmengine.utils import ProgressBar

from rgd3d_plugin.deploy import load
from rgd3d_plugin.structures.points import camera_fov_mask
from rgd3d_plugin.visualization import save_bev

from .inferencer import expand_inputs, frame_ids
from .pipeline import frame_calibration
from .point_files import dataset_fact, points_from_array, read_point_file
from .results import arrays_record, write_json, write_kitti_arrays


def model_facts(runner) -> Dict:
    """class_names, point_features, dataset_type, kitti_limit_range, config, checkpoint, precision of an export
    (the `.pt2` package's `rgd3d.*` metadata or the OpenVINO folder's manifest)."""
    if hasattr(runner, "manifest"):
        facts = dict(runner.manifest)
    else:
        meta = runner.metadata
        facts = dict(class_names=runner.class_names, precision=runner.precision,
                     point_features=json.loads(meta.get("rgd3d.point_features", "[]")),
                     dataset_type=meta.get("rgd3d.dataset_type") or None, config=meta.get("rgd3d.config"),
                     checkpoint=meta.get("rgd3d.checkpoint"),
                     kitti_limit_range=json.loads(meta["rgd3d.kitti_limit_range"])
                     if "rgd3d.kitti_limit_range" in meta else None)
    return facts


class ExportedInferencer:
    """`ExportedInferencer(model)(inputs, out_dir=...)` for an exported model.

    Args:
        model: a `.pt2` package or an exported OpenVINO folder (`tools/export.py`).
        device: where a `.pt2` package runs (an OpenVINO folder runs on the CPU).
        calib: a KITTI calibration file or a folder of `<frame id>.txt`: the points outside the camera's view
            are dropped first and KITTI label files are written.
        image_shape: (H, W) of the camera image (default: the dataset's camera).
        pcd_fields: the PCD field names of the model's point columns.
        show_progress: a progress bar over the frames.
    """

    def __init__(self, model: str, device: str = "cpu", calib: Optional[str] = None,
                 image_shape: Optional[Sequence[int]] = None, pcd_fields: Optional[Sequence[str]] = None,
                 show_progress: bool = True) -> None:
        self.path = os.path.abspath(model)
        self.runner = load(model, None if device == "cpu" else device)
        self.facts = model_facts(self.runner)
        self.class_names: List[str] = list(self.facts["class_names"])
        self.names = list(self.facts.get("point_features") or [f"column {i}" for i in range(self.runner.point_dim)])
        self.calib, self.pcd_fields, self.show_progress = calib, pcd_fields, show_progress
        shape = image_shape if image_shape is not None else dataset_fact(self.facts.get("dataset_type"), "IMAGE_SHAPE")
        if calib is not None and shape is None:
            raise ValueError(f"{model}: the camera field-of-view crop needs --image-shape H W (the export names no "
                             f"dataset with a default camera)")
        if calib is not None and self.facts.get("kitti_limit_range") is None:
            raise ValueError(f"{model}: the export records no evaluation range for KITTI label files (re-export it "
                             f"with this version of tools/export.py)")
        self.image_shape = None if shape is None else (int(shape[0]), int(shape[1]))
        self._is_torch = not hasattr(self.runner, "manifest")
        self._device = device

    def _detect(self, points: np.ndarray):
        if not self._is_torch:
            return self.runner(points)
        with torch.no_grad():
            out = self.runner(torch.from_numpy(points).to(self._device))
        return tuple(t.cpu().numpy() for t in out)

    def _detector_points(self, points: np.ndarray) -> np.ndarray:
        if not self._is_torch:
            return self.runner.preprocess(points)
        with torch.no_grad():
            return self.runner.preprocess(torch.from_numpy(points).to(self._device)).cpu().numpy()

    def __call__(self, inputs, out_dir: str = "", score_thr: float = 0.0, draw_bev: bool = False) -> dict:
        """Runs the model on every frame (files, folders or arrays [N, D]), writing each frame's files.

        Returns:
            dict(predictions=[per frame the dict of `<id>.json`], visualization=[picture path or None]).
        """
        items = expand_inputs(inputs)
        ids = frame_ids(items)
        if out_dir:
            os.makedirs(out_dir, exist_ok=True)
        progress = ProgressBar(len(items)) if self.show_progress and len(items) > 1 else None
        results = dict(predictions=[], visualization=[])
        for item, frame in zip(items, ids):
            is_path = isinstance(item, (str, os.PathLike))
            source = os.fspath(item) if is_path else f"points of frame {frame}"
            points = read_point_file(source, self.runner.point_dim, self.names, self.pcd_fields) if is_path \
                else points_from_array(item, self.runner.point_dim, self.names, source)
            calib = frame_calibration(self.calib, frame)
            if calib is not None:
                points = points[camera_fov_mask(points, calib, self.image_shape)]
            boxes, scores, labels = self._detect(points)
            keep = scores >= score_thr
            boxes, scores, labels = boxes[keep], scores[keep], labels[keep]
            record = arrays_record(frame, source, boxes, scores, labels, self.class_names, score_thr,
                                   self.facts.get("config"), self.facts.get("checkpoint"), self.facts["precision"])
            record["model"] = self.path
            picture = None
            if out_dir:
                write_json(out_dir, record)
                if calib is not None:
                    write_kitti_arrays(out_dir, frame, boxes, scores, labels, self.class_names, calib,
                                       self.image_shape, self.facts["kitti_limit_range"])
                if draw_bev:
                    picture = save_bev(os.path.join(out_dir, f"{frame}_bev.png"), self._detector_points(points), None,
                                       boxes, scores, None, score_thr, title=f"frame {frame}")
            results["predictions"].append(record)
            results["visualization"].append(picture)
            if progress is not None:
                progress.update()
        return results

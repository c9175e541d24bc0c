"""Filters: points and objects by range (strict, ref §5), objects by class."""
from typing import Sequence

import numpy as np

from ...registry import TRANSFORMS
from ...structures.boxes import wrap_angle


def _check_range(point_cloud_range: Sequence[float]) -> np.ndarray:
    pcr = np.asarray(point_cloud_range, dtype=np.float64)
    if pcr.shape != (6,) or np.any(pcr[:3] >= pcr[3:]):
        raise ValueError(f"point_cloud_range must be [xmin, ymin, zmin, xmax, ymax, zmax] with min < max, "
                         f"got {list(point_cloud_range)}")
    return pcr


def _keep_objects(results: dict, keep: np.ndarray) -> None:
    for key in ("gt_bboxes_3d", "gt_labels_3d"):
        if key in results:
            results[key] = results[key][keep]


@TRANSFORMS.register_module()
class PointsRangeFilter:
    """Keeps points with xmin < x < xmax, ymin < y < ymax and zmin < z < zmax (all strict).

    Args:
        point_cloud_range: [xmin, ymin, zmin, xmax, ymax, zmax].
    """

    def __init__(self, point_cloud_range: Sequence[float]) -> None:
        self.pcr = _check_range(point_cloud_range)

    def __call__(self, results: dict) -> dict:
        xyz = results["points"][:, :3]
        keep = np.all((xyz > self.pcr[:3]) & (xyz < self.pcr[3:]), axis=1)
        results["points"] = results["points"][keep]
        return results

    def __repr__(self) -> str:
        return f"{type(self).__name__}(point_cloud_range={self.pcr.tolist()})"


@TRANSFORMS.register_module()
class ObjectRangeFilter:
    """Keeps boxes whose bottom centre has xmin < x < xmax and ymin < y < ymax (strict BEV test), then
    wraps their yaw to [-pi, pi).

    Args:
        point_cloud_range: [xmin, ymin, zmin, xmax, ymax, zmax] (z is not tested).
    """

    def __init__(self, point_cloud_range: Sequence[float]) -> None:
        self.pcr = _check_range(point_cloud_range)

    def __call__(self, results: dict) -> dict:
        boxes = results["gt_bboxes_3d"]
        keep = np.all((boxes[:, :2] > self.pcr[:2]) & (boxes[:, :2] < self.pcr[3:5]), axis=1)
        _keep_objects(results, keep)
        results["gt_bboxes_3d"] = results["gt_bboxes_3d"].copy()
        results["gt_bboxes_3d"][:, 6] = wrap_angle(results["gt_bboxes_3d"][:, 6])
        return results

    def __repr__(self) -> str:
        return f"{type(self).__name__}(point_cloud_range={self.pcr.tolist()})"


@TRANSFORMS.register_module()
class ObjectNameFilter:
    """Keeps boxes whose label is one of the classes' indices 0..len(classes)-1 (drops -1: other names).

    Args:
        classes: the class names of the task.
    """

    def __init__(self, classes: Sequence[str]) -> None:
        self.classes = list(classes)

    def __call__(self, results: dict) -> dict:
        labels = results["gt_labels_3d"]
        _keep_objects(results, (labels >= 0) & (labels < len(self.classes)))
        return results

    def __repr__(self) -> str:
        return f"{type(self).__name__}(classes={self.classes})"

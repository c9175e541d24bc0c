"""Filters: points by range (strict, ref §5) and by the camera's field of view (ref §2), objects by range and
class."""
import logging
from typing import Optional, Sequence

import numpy as np
from mmengine.logging import print_log

from ...registry import TRANSFORMS
from ...structures.boxes import wrap_angle
from ...structures.points import FOV_FAR_CLIP, FOV_NEAR_CLIP, camera_fov_mask, finite_rows, in_range_mask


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
        results["points"] = results["points"][in_range_mask(results["points"], self.pcr)]
        return results

    def __repr__(self) -> str:
        return f"{type(self).__name__}(point_cloud_range={self.pcr.tolist()})"


@TRANSFORMS.register_module()
class CameraFOVFilter:
    """Keeps the points inside the camera's view frustum: in front of it (near < depth < far) and projecting
    into the image, as `tools/create_data.py` crops the training data (ref §2); the count dropped is logged.

    Reads `results['calib']` (4x4 `P2`, `R0_rect`, `Tr_velo_to_cam`) and `results['image_shape']` (H, W)
    unless `image_shape` is given. Rows with a NaN or Inf in xyz are kept, so that a loader placed after
    this filter (a user's raw frame, `apis/`) drops and counts them as it does for dataset files.

    Args:
        image_shape: (H, W) of the camera image, or None to read `results['image_shape']`.
        near, far: depth limits of the frustum (metres; mmdet3d's, ref §2).
    """

    def __init__(self, image_shape: Optional[Sequence[int]] = None, near: float = FOV_NEAR_CLIP,
                 far: float = FOV_FAR_CLIP) -> None:
        if image_shape is not None and (len(image_shape) != 2 or min(image_shape) <= 0):
            raise ValueError(f"image_shape must be (H, W) with H, W > 0, got {image_shape}")
        if not 0 <= near < far:
            raise ValueError(f"need 0 <= near < far, got near={near}, far={far}")
        self.image_shape = None if image_shape is None else (int(image_shape[0]), int(image_shape[1]))
        self.near, self.far = float(near), float(far)

    def __call__(self, results: dict) -> dict:
        where = results.get("lidar_path", "points")
        for key in ("calib",) + (("image_shape",) if self.image_shape is None else ()):
            if results.get(key) is None:
                raise ValueError(f"{where}: CameraFOVFilter needs results['{key}']")
        image_shape = self.image_shape or tuple(results["image_shape"])
        points = results["points"]
        keep = camera_fov_mask(points, results["calib"], image_shape, self.near, self.far)
        keep |= ~finite_rows(points[:, :3])
        if not keep.all():
            print_log(f"{where}: dropped {int((~keep).sum())} of {len(points)} points outside the camera's field "
                      f"of view (image {image_shape[0]} x {image_shape[1]})", logger="current", level=logging.INFO)
        results["points"] = points[keep]
        return results

    def __repr__(self) -> str:
        return f"{type(self).__name__}(image_shape={self.image_shape}, near={self.near}, far={self.far})"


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

"""Loading: radar points (with the per-dataset normalisation) and the 3D annotations."""
import logging
from typing import Optional, Sequence, Union

import numpy as np
from mmengine.logging import print_log

from ...registry import TRANSFORMS
from ...structures.points import finite_rows, normalise_columns
from ..kitti_io import read_points


@TRANSFORMS.register_module()
class LoadPointsFromFile:
    """Reads `results['lidar_path']` into `results['points']` [N, len(use_dim)] float32.

    Points with a NaN or Inf in any column are dropped (the count is logged). Then every loaded
    column is normalised as (p - norm_mean) / norm_std (the authors' LoadPointsFromFileV2, ref §3;
    the per-dataset constants are set in configs/_base_/datasets/), and `use_dim` columns are kept.

    Args:
        coord_type: 'LIDAR' (the radar frame plays mmdet3d's LiDAR frame); kept for config vocabulary.
        load_dim: float32 columns per point in the file.
        use_dim: the number of leading columns to keep, or their indices.
        norm_mean: [load_dim] per-column means, or None for no normalisation.
        norm_std: [load_dim] per-column standard deviations (> 0), with norm_mean.
    """

    def __init__(self, coord_type: str = "LIDAR", load_dim: int = 4, use_dim: Union[int, Sequence[int]] = 4,
                 norm_mean: Optional[Sequence[float]] = None, norm_std: Optional[Sequence[float]] = None) -> None:
        if coord_type != "LIDAR":
            raise ValueError(f"coord_type must be 'LIDAR' (the radar frame), got '{coord_type}'")
        self.load_dim = int(load_dim)
        self.use_dim = list(range(use_dim)) if isinstance(use_dim, int) else list(use_dim)
        if not self.use_dim or max(self.use_dim) >= self.load_dim or min(self.use_dim) < 0:
            raise ValueError(f"use_dim {use_dim} must select columns of the {self.load_dim} loaded ones")
        if (norm_mean is None) != (norm_std is None):
            raise ValueError("norm_mean and norm_std must be given together")
        self.norm_mean = self.norm_std = None
        if norm_mean is not None:
            self.norm_mean = np.asarray(norm_mean, dtype=np.float32)
            self.norm_std = np.asarray(norm_std, dtype=np.float32)
            if self.norm_mean.shape != (self.load_dim,) or self.norm_std.shape != (self.load_dim,):
                raise ValueError(f"norm_mean and norm_std need {self.load_dim} values (load_dim), "
                                 f"got {self.norm_mean.shape[0]} and {self.norm_std.shape[0]}")
            if not np.all(self.norm_std > 0):
                raise ValueError(f"norm_std must be > 0, got {norm_std}")

    def __call__(self, results: dict) -> dict:
        path = results["lidar_path"]
        expected = results.get("num_pts_feats")
        if expected is not None and int(expected) != self.load_dim:
            raise ValueError(f"{path}: the info file says {expected} columns per point, "
                             f"but load_dim is {self.load_dim}")
        results["points"] = self.prepare_points(read_points(path, self.load_dim), path)
        results["num_pts_feats"] = len(self.use_dim)
        return results

    def prepare_points(self, points: np.ndarray, source: str) -> np.ndarray:
        """Raw [N, load_dim] columns -> [N', len(use_dim)] float32: non-finite rows dropped (and counted in
        a log line naming `source`), normalised, `use_dim` kept."""
        finite = finite_rows(points)
        if not finite.all():
            print_log(f"{source}: dropped {int((~finite).sum())} of {len(points)} points with NaN or Inf values",
                      logger="current", level=logging.WARNING)
            points = points[finite]
        points = normalise_columns(points, self.use_dim, self.norm_mean, self.norm_std)
        return np.ascontiguousarray(points, dtype=np.float32)

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(load_dim={self.load_dim}, use_dim={self.use_dim}, "
                f"normalised={self.norm_mean is not None})")


@TRANSFORMS.register_module()
class LoadPointsFromDict(LoadPointsFromFile):
    """`LoadPointsFromFile` for points already in memory (a user's frame, `apis/`): `results['points']` holds
    the raw [N, load_dim] columns; `results['lidar_path']` (a path or a label) names them in log lines.
    Takes LoadPointsFromFile's arguments."""

    def __call__(self, results: dict) -> dict:
        results["points"] = self.prepare_points(results["points"], results.get("lidar_path", "points"))
        results["num_pts_feats"] = len(self.use_dim)
        return results


@TRANSFORMS.register_module()
class LoadAnnotations3D:
    """Copies the data info's `ann_info` boxes and labels into `gt_bboxes_3d` [M, 7] float32 and
    `gt_labels_3d` [M] int64 (empty when the frame has no annotations).

    Args:
        with_bbox_3d: load the boxes.
        with_label_3d: load the labels.
    """

    def __init__(self, with_bbox_3d: bool = True, with_label_3d: bool = True) -> None:
        self.with_bbox_3d = with_bbox_3d
        self.with_label_3d = with_label_3d

    def __call__(self, results: dict) -> dict:
        ann = results.get("ann_info") or {}
        if self.with_bbox_3d:
            results["gt_bboxes_3d"] = np.array(ann.get("gt_bboxes_3d", np.zeros((0, 7))), dtype=np.float32)
        if self.with_label_3d:
            results["gt_labels_3d"] = np.array(ann.get("gt_labels_3d", np.zeros(0)), dtype=np.int64)
        return results

    def __repr__(self) -> str:
        return f"{type(self).__name__}(with_bbox_3d={self.with_bbox_3d}, with_label_3d={self.with_label_3d})"

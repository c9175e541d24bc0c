"""The config's test pipeline applied to a user's frame (a file or an array) instead of a dataset's info record.

The dataset's first transform, `LoadPointsFromFile`, is replaced by `LoadPointsFromDict`, which takes the raw
columns already read (any accepted file format, or an array) and applies the same non-finite drop,
normalisation and column selection; the other transforms (range filter, duplicate merging, packing) are the
config's own. With a calibration, the points outside the camera's field of view are dropped first, as
`tools/create_data.py` does for the training data (ref §2).
"""
import logging
import os
from typing import Dict, Optional, Sequence, Union

import numpy as np
from mmengine.config import Config
from mmengine.logging import print_log

from rgd3d_plugin.datasets.info_builder import DEFAULT_IMAGE_SHAPE, camera_fov_mask
from rgd3d_plugin.datasets.kitti_io import read_calib
from rgd3d_plugin.datasets.transforms import LoadPointsFromFile
from rgd3d_plugin.registry import TRANSFORMS

from .point_files import feature_names, points_from_array, read_point_file

_IMAGE_SHAPE_OF_DATASET = {"VoDDataset": DEFAULT_IMAGE_SHAPE["vod"], "TJ4DDataset": DEFAULT_IMAGE_SHAPE["tj4d"]}
Calib = Union[None, str, os.PathLike, Dict[str, np.ndarray]]


class LoadPointsFromDict(LoadPointsFromFile):
    """`LoadPointsFromFile` for points already in memory: `results['points']` holds the raw
    [N, load_dim] columns; `results['lidar_path']` (a path or a label) names them in log lines."""

    def __call__(self, results: dict) -> dict:
        results["points"] = self.prepare_points(results["points"], results.get("lidar_path", "points"))
        results["num_pts_feats"] = len(self.use_dim)
        return results


def config_test_pipeline(cfg: Config) -> list:
    """The transforms of `cfg.test_dataloader.dataset.pipeline` (or `cfg.test_pipeline`)."""
    dataset = (cfg.get("test_dataloader") or {}).get("dataset") or {}
    pipeline = dataset.get("pipeline", cfg.get("test_pipeline"))
    if not pipeline:
        raise ValueError(f"{cfg.filename}: no test pipeline (test_dataloader.dataset.pipeline or test_pipeline)")
    return [dict(t) for t in pipeline]


def dataset_type(cfg: Config) -> Optional[str]:
    return ((cfg.get("test_dataloader") or {}).get("dataset") or {}).get("type")


def load_points_cfg(cfg: Config) -> dict:
    """The arguments of the test pipeline's LoadPointsFromFile (its first transform)."""
    first = config_test_pipeline(cfg)[0]
    if first.get("type") != "LoadPointsFromFile":
        raise ValueError(f"{cfg.filename}: the test pipeline must start with LoadPointsFromFile to run on "
                         f"point files or arrays, but starts with {first.get('type')!r}")
    return {k: v for k, v in first.items() if k != "type"}


class FramePipeline:
    """One frame (path or array) -> the packed `dict(inputs=dict(points), data_samples)` of the test pipeline.

    Args:
        cfg: the detector's config.
        calib: a KITTI calibration (a file, a folder of `<frame id>.txt` files, or a dict of 4x4 `P2`,
            `R0_rect`, `Tr_velo_to_cam`); with it, points outside the camera's view are dropped and the
            sample's metainfo holds `calib` and `image_shape`. None: no crop (logged once).
        image_shape: (H, W) of the camera image for the crop; default: the dataset's camera.
        pcd_fields: the PCD field names of the config's point columns (default: the dataset's column names).
        note_no_calib: log, once, that frames without a calibration are not cropped.
    """

    def __init__(self, cfg: Config, calib: Calib = None, image_shape: Optional[Sequence[int]] = None,
                 pcd_fields: Optional[Sequence[str]] = None, note_no_calib: bool = True) -> None:
        transforms = config_test_pipeline(cfg)
        load_args = load_points_cfg(cfg)
        self.loader = LoadPointsFromDict(**load_args)
        self.rest = [TRANSFORMS.build(t) for t in transforms[1:]]
        self.load_dim = self.loader.load_dim
        self.names = tuple(feature_names(dataset_type(cfg), self.load_dim))
        self.pcd_fields = None if pcd_fields is None else list(pcd_fields)
        self.calib = calib
        if image_shape is None:
            image_shape = _IMAGE_SHAPE_OF_DATASET.get(dataset_type(cfg))
        if calib is not None and image_shape is None:
            raise ValueError(f"the camera field-of-view crop needs image_shape (H, W): {dataset_type(cfg)!r} "
                             f"has no default camera")
        self.image_shape = None if image_shape is None else (int(image_shape[0]), int(image_shape[1]))
        self._note_no_calib = note_no_calib

    def raw_points(self, frame, where: str) -> np.ndarray:
        """The frame's raw [N, load_dim] float32 columns."""
        if isinstance(frame, (str, os.PathLike)):
            return read_point_file(os.fspath(frame), self.load_dim, self.names, self.pcd_fields)
        return points_from_array(frame, self.load_dim, self.names, where)

    def frame_calib(self, frame_id: str) -> Optional[Dict[str, np.ndarray]]:
        if self.calib is None or isinstance(self.calib, dict):
            return self.calib
        path = os.fspath(self.calib)
        if os.path.isdir(path):
            path = os.path.join(path, f"{frame_id}.txt")
            if not os.path.isfile(path):
                raise FileNotFoundError(f"no calibration for frame {frame_id}: {path} does not exist")
        return read_calib(path)

    def _fov_crop(self, points: np.ndarray, calib: Dict[str, np.ndarray], where: str) -> np.ndarray:
        # Rows with NaN or Inf pass here so that the loader drops and counts them as for dataset files.
        keep = camera_fov_mask(points, calib, self.image_shape) | ~np.isfinite(points[:, :3]).all(axis=1)
        if not keep.all():
            print_log(f"{where}: dropped {int((~keep).sum())} of {len(points)} points outside the camera's field "
                      f"of view (image {self.image_shape[0]} x {self.image_shape[1]})", logger="current",
                      level=logging.INFO)
        return points[keep]

    def __call__(self, frame, frame_id: Optional[str] = None) -> dict:
        """Args: frame: a point file path, or a numpy array / torch tensor [N, load_dim]; frame_id: the
        sample's id (default: the file name without extension, or 'points' for an array)."""
        is_path = isinstance(frame, (str, os.PathLike))
        where = os.fspath(frame) if is_path else (f"points of frame {frame_id}" if frame_id else "points")
        if frame_id is None:
            frame_id = os.path.splitext(os.path.basename(os.fspath(frame)))[0] if is_path else "points"
        points = self.raw_points(frame, where)
        results = dict(sample_idx=frame_id, lidar_path=where, num_pts_feats=self.load_dim)
        calib = self.frame_calib(frame_id)
        if calib is not None:
            points = self._fov_crop(points, calib, where)
            results.update(calib=calib, image_shape=self.image_shape)
        elif self._note_no_calib:
            # The training data were cropped to the camera's view (ref §2).
            print_log("no calibration given: the camera field-of-view crop that the training data had is skipped, "
                      "so points outside the camera's view are kept; pass a calibration to crop them",
                      logger="current", level=logging.WARNING)
            self._note_no_calib = False
        results["points"] = points
        results = self.loader(results)
        for transform in self.rest:
            results = transform(results)
        return results

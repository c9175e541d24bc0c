"""The config's test pipeline applied to a user's frame (a file or an array) instead of a dataset's info record.

The dataset's first transform, `LoadPointsFromFile`, is replaced by `LoadPointsFromDict`, which takes the raw
columns already read (any accepted file format, or an array) and applies the same non-finite drop,
normalisation and column selection; the other transforms (range filter, duplicate merging, packing) are the
config's own. With a calibration, `CameraFOVFilter` first drops the points outside the camera's field of view,
as `tools/create_data.py` does for the training data (ref §2).
"""
import logging
import os
from typing import Dict, List, Optional, Sequence, Union

import numpy as np
from mmengine.config import Config
from mmengine.logging import print_log

from rgd3d_plugin.datasets.kitti_io import read_calib
from rgd3d_plugin.registry import TRANSFORMS, build_nested

from .point_files import dataset_fact, feature_names, points_from_array, read_point_file

Calib = Union[None, str, os.PathLike, Dict[str, np.ndarray]]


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


def frame_calibration(calib: Calib, frame_id: str) -> Optional[Dict[str, np.ndarray]]:
    """The calibration of one frame: `calib` itself (None or a dict), the file it names, or `<frame_id>.txt` in
    the folder it names."""
    if calib is None or isinstance(calib, dict):
        return calib
    path = os.fspath(calib)
    if os.path.isdir(path):
        path = os.path.join(path, f"{frame_id}.txt")
        if not os.path.isfile(path):
            raise FileNotFoundError(f"no calibration for frame {frame_id}: {path} does not exist")
    return read_calib(path)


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
        self.loader = build_nested(TRANSFORMS, dict(load_points_cfg(cfg), type="LoadPointsFromDict"))
        self.rest = [TRANSFORMS.build(t) for t in transforms[1:]]
        self.load_dim = self.loader.load_dim
        self.names = tuple(feature_names(dataset_type(cfg), self.load_dim))
        self.pcd_fields = None if pcd_fields is None else list(pcd_fields)
        self.calib = calib
        if image_shape is None:
            image_shape = dataset_fact(dataset_type(cfg), "IMAGE_SHAPE")
        if calib is not None and image_shape is None:
            raise ValueError(f"the camera field-of-view crop needs image_shape (H, W): {dataset_type(cfg)!r} "
                             f"has no default camera")
        self.image_shape = None if image_shape is None else (int(image_shape[0]), int(image_shape[1]))
        self.fov_filter = None if calib is None else build_nested(
            TRANSFORMS, dict(type="CameraFOVFilter", image_shape=self.image_shape))
        self._note_no_calib = note_no_calib

    def raw_points(self, frame, where: str) -> np.ndarray:
        """The frame's raw [N, load_dim] float32 columns."""
        if isinstance(frame, (str, os.PathLike)):
            return read_point_file(os.fspath(frame), self.load_dim, self.names, self.pcd_fields)
        return points_from_array(frame, self.load_dim, self.names, where)

    def frame_calib(self, frame_id: str) -> Optional[Dict[str, np.ndarray]]:
        return frame_calibration(self.calib, frame_id)

    @property
    def transforms(self) -> List:
        """The point transforms a frame goes through after reading (the camera crop not included):
        `LoadPointsFromDict`, then the config's own; `deploy.PointPreprocess.from_transforms` takes them."""
        return [self.loader] + self.rest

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
        results["points"] = points
        if calib is not None:
            results.update(calib=calib, image_shape=self.image_shape)
            results = self.fov_filter(results)
        elif self._note_no_calib:
            # The training data were cropped to the camera's view (ref §2).
            print_log("no calibration given: the camera field-of-view crop that the training data had is skipped, "
                      "so points outside the camera's view are kept; pass a calibration to crop them",
                      logger="current", level=logging.WARNING)
            self._note_no_calib = False
        for transform in self.transforms:
            results = transform(results)
        return results

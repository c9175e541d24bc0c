"""mmdet3d's inference entry points: `init_detector` and `inference_detector`, for a user's own frames."""
import logging
import os
from typing import List, Optional, Sequence, Union

import numpy as np
import torch
from mmengine.config import Config
from mmengine.dataset import pseudo_collate
from mmengine.logging import print_log

from rgd3d_plugin.apis.model_building import build_detector, load_config
from rgd3d_plugin.precision import check_precision, resolve_precision, to_bf16_convolutions

from .pipeline import Calib, FramePipeline

Frame = Union[str, os.PathLike, np.ndarray, torch.Tensor]


def class_names(cfg: Config, model: torch.nn.Module) -> List[str]:
    """The class names the labels index: the test dataset's, else the head's."""
    dataset = (cfg.get("test_dataloader") or {}).get("dataset") or {}
    classes = (dataset.get("metainfo") or {}).get("classes") or cfg.get("class_names")
    if classes is None:
        classes = getattr(model.pts_bbox_head, "class_names", None)
    if classes is None:
        raise ValueError(f"{cfg.filename}: no class names (test_dataloader.dataset.metainfo.classes)")
    return list(classes)


def init_detector(config: Union[str, os.PathLike, Config], checkpoint: Optional[str] = None,
                  device: Union[str, torch.device] = "cpu", cfg_options: Optional[dict] = None,
                  precision: str = "fp32") -> torch.nn.Module:
    """Builds a detector from its config and loads a checkpoint (mmdet3d's `init_detector`).

    Args:
        config: a config file or a loaded Config.
        checkpoint: weights (mmengine's `load_checkpoint`); None keeps the random initialisation (logged).
        device: 'cpu', 'cuda', 'cuda:1', ...
        cfg_options: overrides merged into the config.
        precision: 'fp32', or 'bf16' for the convolutional parts (bf16 channels_last convolutions, see
            `rgd3d_plugin.precision`); falls back to fp32, with a logged note, where the device lacks bf16.

    Returns:
        The detector in eval mode on `device`, with `cfg` and `dataset_meta` (classes) set
        (`rgd3d_plugin.precision.model_precision(model)` tells its precision).
    """
    check_precision(precision)
    cfg = load_config(config, cfg_options)
    if checkpoint is not None and not os.path.isfile(checkpoint):
        raise FileNotFoundError(f"checkpoint {checkpoint} does not exist")
    device = torch.device(device)
    model = build_detector(cfg, checkpoint, device)
    if checkpoint is None:
        print_log("init_detector: no checkpoint given, the detector keeps its random initialisation",
                  logger="current", level=logging.WARNING)
    effective, note = resolve_precision(precision, device)
    if note:
        print_log(note, logger="current", level=logging.WARNING)
    if effective == "bf16":
        to_bf16_convolutions(model)
    model.cfg = cfg
    model.dataset_meta = dict(classes=class_names(cfg, model))
    return model


@torch.no_grad()
def predict_frame(model: torch.nn.Module, data: dict):
    """`model.test_step` of one packed frame."""
    return model.test_step(pseudo_collate([data]))[0]


def inference_detector(model: torch.nn.Module, frames: Union[Frame, Sequence[Frame]], calib: Calib = None,
                       image_shape: Optional[Sequence[int]] = None, pcd_fields: Optional[Sequence[str]] = None):
    """Detects objects in one or several of a user's frames (mmdet3d's `inference_detector`).

    The config's test pipeline runs on each frame (normalisation, range filter, ...), then the model, as in
    `tools/test.py`.

    Args:
        model: from `init_detector`.
        frames: one frame or a list: a `.bin` (float32 rows of the config's point columns), `.npy` or `.pcd`
            file, or an array / tensor [N, D] of the raw columns (radar frame, not normalised).
        calib: a KITTI calibration file, a folder of `<frame id>.txt`, or a calibration dict: the points
            outside the camera's view are dropped first, as for the training data.
        image_shape: (H, W) of the camera image for that crop (default: the dataset's camera).
        pcd_fields: the PCD field names of the config's point columns, in order (default: the dataset's
            column names, e.g. x y z RCS v_r v_r_compensated time for VoD).

    Returns:
        What mmdet3d 1.4's `inference_detector` returns: for one frame `(result, data)`, for a list
        `(results, datas)`, two lists in the order of `frames`. A result is a `Det3DDataSample` whose
        `pred_instances_3d` holds `bboxes_3d` [K, 7] (radar frame, z at the box bottom, yaw in [-pi, pi)),
        `scores_3d` [K] and `labels_3d` [K] int64; its metainfo holds `sample_idx`, `lidar_path` and, with
        a calibration, `calib` and `image_shape`. A data is the test pipeline's packed frame
        (`inputs['points']` [M, D] after the pipeline, `data_samples`), what the model was given.
    """
    if not hasattr(model, "cfg"):
        raise ValueError("model has no cfg: build it with rgd3d_plugin.apis.init_detector")
    single = not isinstance(frames, (list, tuple))
    frames = [frames] if single else list(frames)
    pipeline = FramePipeline(model.cfg, calib=calib, image_shape=image_shape, pcd_fields=pcd_fields)
    datas = [pipeline(frame) for frame in frames]
    results = [predict_frame(model, data) for data in datas]
    return (results[0], datas[0]) if single else (results, datas)

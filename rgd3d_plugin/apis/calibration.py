"""Calibration frames for int8: frames of the config's train split through its test pipeline."""
from typing import List

import numpy as np
from mmengine.config import Config

from rgd3d_plugin.registry import DATASETS, build_nested

from .pipeline import config_test_pipeline


def _innermost_dataset(cfg: dict) -> dict:
    """The dataset config under wrappers such as RepeatDataset or CBGSDataset (which hold it as `dataset`)."""
    while isinstance(cfg.get("dataset"), dict):
        cfg = cfg["dataset"]
    return dict(cfg)


def calibration_frames(cfg: Config, count: int) -> List[np.ndarray]:
    """The detector's points [M_i, C] float32 of `count` frames of the train split, evenly spaced over it (the
    same frames every time), after the test pipeline (no augmentation).

    Raises:
        ValueError: without a train split in the config, or with fewer frames than `count`.
    """
    if count < 1:
        raise ValueError(f"the number of calibration frames must be >= 1, got {count}")
    train = (cfg.get("train_dataloader") or {}).get("dataset")
    if not isinstance(train, dict):
        raise ValueError(f"{cfg.filename}: no train_dataloader.dataset to calibrate with")
    dataset = build_nested(DATASETS, dict(_innermost_dataset(train), pipeline=config_test_pipeline(cfg),
                                          test_mode=True))
    if len(dataset) < count:
        raise ValueError(f"{cfg.filename}: the train split has {len(dataset)} frames, fewer than the {count} "
                         f"calibration frames asked for")
    indices = np.unique(np.linspace(0, len(dataset) - 1, count).round().astype(np.int64))
    return [dataset[int(i)]["inputs"]["points"].numpy().astype(np.float32) for i in indices]

"""The one config loader (the APIs, the tools, the benchmark) and building a trained detector and its test
frames from a config outside the Runner."""
import copy
import os
from typing import Optional, Union

import torch
from mmengine.config import Config
from mmengine.logging import MMLogger
from mmengine.registry import init_default_scope
from mmengine.runner import load_checkpoint


def load_config(config: Union[str, os.PathLike, Config], cfg_options: Optional[dict] = None,
                log_level: Optional[str] = "WARNING") -> Config:
    """The config with `cfg_options` merged, its custom imports done and its default scope set.

    Args:
        config: a config file, or a loaded Config (copied, never changed).
        cfg_options: overrides merged into the config (`--cfg-options`).
        log_level: makes a logger of this level mmengine's current one (model building logs every
            parameter's initialisation at INFO, which buries a tool's own output); None leaves the loggers
            alone (a Runner makes its own).

    Raises:
        FileNotFoundError: if the config file does not exist.
        TypeError: if `config` is neither a path nor a Config.
    """
    if isinstance(config, (str, os.PathLike)):
        if not os.path.isfile(config):
            raise FileNotFoundError(f"config {os.fspath(config)} does not exist")
        cfg = Config.fromfile(os.fspath(config))
    elif isinstance(config, Config):
        cfg = copy.deepcopy(config)
    else:
        raise TypeError(f"config must be a file path or a Config, got {type(config).__name__}")
    cfg.merge_from_dict(cfg_options or {})
    if log_level is not None and not MMLogger.check_instance_created("rgd3d_plugin_tools"):
        MMLogger.get_instance("rgd3d_plugin_tools", log_level=log_level)
    init_default_scope(cfg.get("default_scope", "rgd3d_plugin"))
    return cfg


def build_detector(cfg: Config, checkpoint: Optional[str], device: torch.device) -> torch.nn.Module:
    """`cfg.model` in eval mode on `device`, with the checkpoint's weights (or its own initialisation)."""
    from rgd3d_plugin.registry import MODELS

    model = MODELS.build(cfg.model)
    if checkpoint:
        load_checkpoint(model, checkpoint, map_location="cpu", logger="current")
    else:
        model.init_weights()
    return model.to(device).eval()


def build_test_dataset(cfg: Config):
    """The dataset of `cfg.test_dataloader`; ValueError if it is empty."""
    from rgd3d_plugin.registry import DATASETS

    dataset = DATASETS.build(cfg.test_dataloader.dataset)
    if len(dataset) == 0:
        raise ValueError(f"{cfg.filename}: the test set is empty")
    return dataset

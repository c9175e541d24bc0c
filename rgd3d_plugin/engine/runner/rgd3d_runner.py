"""The project's Runner: mmengine's, plus crash-safe checkpoints, a robust resume and CPU distributed training."""
import logging
import os
import os.path as osp
import sys
from typing import Dict, Optional

import torch
from mmengine.dist import is_distributed, master_only
from mmengine.fileio import LocalBackend, get_file_backend
from mmengine.logging import print_log
from mmengine.model import MMDistributedDataParallel
from mmengine.runner import Runner
from torch import nn

from rgd3d_plugin.engine.runner.checkpoint_files import find_resumable_checkpoint, partial_name
from rgd3d_plugin.engine.runner.cpu_distributed import init_cpu_process_group
from rgd3d_plugin.registry import RUNNERS
from rgd3d_plugin.runtime.atomic_write import publish
from rgd3d_plugin.runtime.output_record import is_storage_error


def _end_the_run_on_storage_errors(handler: logging.FileHandler) -> None:
    """Makes a full disk (or a refused write) of the log file end the run instead of being printed and skipped.

    `logging` reports a failed emit through `Handler.handleError`, which prints a traceback to stderr and goes
    on: on a full disk, one traceback per log line until a checkpoint fails. Ending the run at the first one
    gives the tool's one-line diagnosis (`cli.errors`) while the last checkpoint is still the newest.
    """
    report = handler.handleError

    def handle_error(record: logging.LogRecord) -> None:
        err = sys.exc_info()[1]
        if not is_storage_error(err):
            report(record)
            return
        if err.filename is None:
            err.filename = handler.baseFilename
        raise err

    handler.handleError = handle_error


@RUNNERS.register_module()
class RGD3DRunner(Runner):
    """mmengine's Runner with these changes, each a method override (no patching of mmengine).

    - Checkpoints are written to a hidden partial file and renamed into place, so a kill during saving
      never leaves a corrupt `epoch_N.pth` (local paths; other backends are written as mmengine does); a
      write that fails (a full disk) removes its partial file and names the checkpoint, and a log file that
      can no longer be written ends the run (instead of one printed traceback per log line).
    - `resume=True` without a path continues from the newest complete checkpoint even when
      `last_checkpoint` is missing or was truncated by a kill.
    - With a launcher but no CUDA, the process group uses gloo and the model is wrapped in CPU DDP
      (mmengine calls `torch.cuda.set_device` and passes GPU `device_ids`, which fail on CPU).

    It adds no hook of its own: the hooks a run gets are the config's (`configs/_base_/default_runtime.py`
    lists the project's `EpochSeedHook` and `AdaptiveThreadsHook`).
    """

    def setup_env(self, env_cfg: Dict) -> None:
        if self.distributed and not is_distributed() and not torch.cuda.is_available():
            init_cpu_process_group(self.launcher, env_cfg.get("dist_cfg", {}).get("timeout"))
        super().setup_env(env_cfg)

    def wrap_model(self, model_wrapper_cfg: Optional[Dict], model: nn.Module) -> nn.Module:
        if self.distributed and model_wrapper_cfg is None and not torch.cuda.is_available():
            return MMDistributedDataParallel(
                module=model.to("cpu"), device_ids=None, broadcast_buffers=False,
                find_unused_parameters=self.cfg.get("find_unused_parameters", False))
        return super().wrap_model(model_wrapper_cfg, model)

    def build_logger(self, log_level="INFO", log_file=None, **kwargs):
        logger = super().build_logger(log_level, log_file, **kwargs)
        for handler in logger.handlers:
            if isinstance(handler, logging.FileHandler):
                _end_the_run_on_storage_errors(handler)
        return logger

    @master_only
    def save_checkpoint(self, out_dir: str, filename: str, file_client_args=None, **kwargs) -> None:
        if file_client_args is not None or not isinstance(
                get_file_backend(out_dir, backend_args=kwargs.get("backend_args")), LocalBackend):
            super().save_checkpoint(out_dir, filename, file_client_args, **kwargs)
            return
        partial = osp.join(out_dir, partial_name(filename))
        try:
            super().save_checkpoint(out_dir, partial_name(filename), **kwargs)
            publish(partial, osp.join(out_dir, filename))
        except OSError as err:  # e.g. a full disk: leave no half-written file, and name the one that failed
            if osp.exists(partial):
                os.remove(partial)
            if err.filename is None:
                err.filename = osp.join(out_dir, filename)
            raise

    def load_or_resume(self) -> None:
        if not self._has_loaded and self._resume and self._load_from is None:
            self._load_from = find_resumable_checkpoint(self.work_dir)
            if self._load_from is None:
                self._resume = False
                print_log(f"resume: no checkpoint in {self.work_dir}, training from scratch",
                          logger="current", level=logging.WARNING)
        super().load_or_resume()

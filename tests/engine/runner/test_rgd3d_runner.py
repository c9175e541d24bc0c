"""RGD3DRunner builds the hooks its config names, and no other; a log file on a full disk ends the run."""
import contextlib
import errno
import logging
import os

import pytest
from mmengine.config import Config

from rgd3d_plugin.engine import RGD3DRunner
from tests.no_skip import skip_machine_lacks
from tests.toy import TOY_RUNTIME_CONFIG


def test_the_runner_adds_no_hook_the_config_does_not_name(tmp_path):
    cfg = Config.fromfile(TOY_RUNTIME_CONFIG)
    cfg.merge_from_dict(dict(work_dir=str(tmp_path), experiment_name=tmp_path.name))
    cfg.custom_hooks = []
    names = {type(hook).__name__ for hook in RGD3DRunner.from_cfg(cfg).hooks}
    assert names == {"RuntimeInfoHook"} | {h["type"] for h in cfg.default_hooks.values()}


def test_a_log_file_on_a_full_disk_ends_the_run_naming_the_file(tmp_path):
    if not os.path.exists("/dev/full"):
        skip_machine_lacks("/dev/full (the device whose writes fail with ENOSPC)")
    cfg = Config.fromfile(TOY_RUNTIME_CONFIG)
    cfg.merge_from_dict(dict(work_dir=str(tmp_path), experiment_name=tmp_path.name))
    runner = RGD3DRunner.from_cfg(cfg)
    logger = runner.build_logger(log_file="/dev/full", name=f"{tmp_path.name}_full")
    (handler,) = [h for h in logger.handlers if isinstance(h, logging.FileHandler)]
    try:
        # logging itself would print a traceback to stderr and go on; the run's log raises instead.
        with pytest.raises(OSError) as failed:
            logger.info("a line the disk has no room for")
        assert failed.value.errno == errno.ENOSPC and failed.value.filename == "/dev/full"
    finally:  # this logger is mmengine's current one now: the later tests' lines must not go to /dev/full
        logger.removeHandler(handler)
        with contextlib.suppress(OSError):
            handler.close()

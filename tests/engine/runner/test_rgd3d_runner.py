"""RGD3DRunner builds the hooks its config names, and no other."""
from mmengine.config import Config

from rgd3d_plugin.engine import RGD3DRunner
from tests.toy import TOY_RUNTIME_CONFIG


def test_the_runner_adds_no_hook_the_config_does_not_name(tmp_path):
    cfg = Config.fromfile(TOY_RUNTIME_CONFIG)
    cfg.merge_from_dict(dict(work_dir=str(tmp_path), experiment_name=tmp_path.name))
    cfg.custom_hooks = []
    names = {type(hook).__name__ for hook in RGD3DRunner.from_cfg(cfg).hooks}
    assert names == {"RuntimeInfoHook"} | {h["type"] for h in cfg.default_hooks.values()}

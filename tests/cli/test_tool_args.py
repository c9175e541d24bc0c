"""The arguments train and test share (rgd3d_plugin.cli.tool_args) and what each tool makes of them."""
import os

import pytest

from rgd3d_plugin.runtime.checkpoint_loading import UNSAFE_ENV
from rgd3d_plugin.testing.scripts import load_script
from tests import REPO_ROOT
from tests.toy import TOY_RUNTIME_CONFIG as TOY


def _tool(name):
    return load_script(REPO_ROOT / "tools" / f"{name}.py", f"{name}_tool")


def test_train_config_from_the_command_line(tmp_path, monkeypatch):
    train = _tool("train")
    cfg = train.build_config(train.parse_args([str(TOY), "--cfg-options", "train_cfg.max_epochs=5"]))
    assert cfg.work_dir == "./work_dirs/toy_runtime" and cfg.train_cfg.max_epochs == 5
    assert cfg.randomness == dict(seed=None) and cfg.launcher == "none"  # no seed: mmengine's default
    cfg = train.build_config(train.parse_args([str(TOY), "--work-dir", str(tmp_path), "--deterministic"]))
    assert cfg.work_dir == str(tmp_path) and cfg.randomness == dict(seed=0, deterministic=True)
    cfg = train.build_config(train.parse_args([str(TOY), "--seed", "7", "--resume"]))
    assert cfg.randomness == dict(seed=7) and cfg.resume is True and cfg.load_from is None
    demo = str(REPO_ROOT / "configs" / "demo" / "rgd3d_demo.py")  # a config with its own randomness
    assert train.build_config(train.parse_args([demo])).randomness == dict(seed=0, deterministic=False)
    assert train.build_config(train.parse_args([demo, "--seed", "5"])).randomness == dict(seed=5, deterministic=False)
    monkeypatch.setenv(UNSAFE_ENV, "0")  # restored after the test
    train.parse_args([str(TOY)])
    assert os.environ[UNSAFE_ENV] == "0"
    train.parse_args([str(TOY), "--allow-unsafe-checkpoints"])  # the loader reads the variable
    assert os.environ[UNSAFE_ENV] == "1"


def test_tools_name_missing_files(tmp_path):
    train, test = _tool("train"), _tool("test")
    with pytest.raises(FileNotFoundError, match="config .*nope.py does not exist"):
        train.build_config(train.parse_args([str(tmp_path / "nope.py")]))
    with pytest.raises(FileNotFoundError, match="--resume: checkpoint .*gone.pth does not exist"):
        train.build_config(train.parse_args([str(TOY), "--resume", str(tmp_path / "gone.pth")]))
    with pytest.raises(FileNotFoundError, match="checkpoint .*gone.pth does not exist"):
        test.build_config(test.parse_args([str(TOY), str(tmp_path / "gone.pth")]))


def test_test_config_loads_the_checkpoint_and_adds_the_picture_hook(tmp_path):
    test = _tool("test")
    ckpt = tmp_path / "epoch_1.pth"
    ckpt.write_bytes(b"")
    cfg = test.build_config(test.parse_args([str(TOY), str(ckpt), "--show-dir", str(tmp_path / "bev"),
                                             "--work-dir", str(tmp_path / "w")]))
    assert cfg.load_from == str(ckpt) and cfg.resume is False and cfg.work_dir == str(tmp_path / "w")
    assert cfg.custom_hooks[-1] == dict(type="PredictionPictureHook", show_dir=str(tmp_path / "bev"),
                                        point_cloud_range=None, score_thr=0.1)

"""mmdet3d 1.4's own `tools/train.py` (shipped in its wheel as `mmdet3d/.mim/tools/train.py`) trains a user config
that inherits `rgd3d_plugin::rgd3d/rgd3d_vod.py`, on the three real VoD frames.

mmdet3d's tool reads the config before anything imports this plugin, so the base resolves only through the
interpreter start-up hook of the installed package (`rgd3d_plugin_startup.pth`); with the hook switched off
the same command fails with mmengine's own message. The run: one epoch, its validation with VoDMetric, and a
checkpoint, all written by mmdet3d's tool and our Runner (the config's `runner_type`).
"""
import json
import os
import pathlib
import subprocess
import sys
import textwrap

import pytest

from rgd3d_plugin.datasets.info_builder import create_infos, vod_layout

pytestmark = pytest.mark.slow

USER_CONFIG = textwrap.dedent("""
    _base_ = ['rgd3d_plugin::rgd3d/rgd3d_vod.py']
    custom_imports = dict(imports=['rgd3d_plugin'], allow_failed_imports=False)
    data_root = {data_root!r}
    train_dataloader = dict(batch_size=1, dataset=dict(data_root=data_root, ann_file='vod_radar_infos_full.pkl'))
    val_dataloader = dict(dataset=dict(data_root=data_root, ann_file='vod_radar_infos_val.pkl'))
    test_dataloader = val_dataloader
    train_cfg = dict(max_epochs=1)
""")


def _mmdet3d_train_tool(mmdet3d) -> pathlib.Path:
    tool = pathlib.Path(mmdet3d.__file__).parent / ".mim" / "tools" / "train.py"
    assert tool.is_file(), f"mmdet3d's wheel ships no tools/train.py at {tool}"
    return tool


def _train(tool: pathlib.Path, config: pathlib.Path, work_dir: pathlib.Path, **env: str):
    clean = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "RGD3D_NO_STARTUP_HOOK")}
    return subprocess.run([sys.executable, str(tool), str(config), "--work-dir", str(work_dir)], cwd=config.parent,
                          env={**clean, "OMP_NUM_THREADS": "1", **env}, capture_output=True, text=True, timeout=900)


@pytest.fixture(scope="module")
def user_config(tmp_path_factory, vod_example) -> pathlib.Path:
    """A user's experiment outside the repository, on the prepared real VoD frames."""
    root = tmp_path_factory.mktemp("user")
    data = root / "vod"
    create_infos(vod_layout(str(vod_example), 1), str(data), progress=False)
    config = root / "my_experiment.py"
    config.write_text(USER_CONFIG.format(data_root=str(data)))
    return config


def test_mmdet3d_train_tool_trains_a_config_that_inherits_ours(mmdet3d, user_config, tmp_path):
    proc = _train(_mmdet3d_train_tool(mmdet3d), user_config, tmp_path / "work")
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    checkpoints = sorted(p.name for p in (tmp_path / "work").glob("epoch_*.pth"))
    assert checkpoints == ["epoch_1.pth"], checkpoints
    scalars = [json.loads(line) for line in next((tmp_path / "work").rglob("scalars.json")).read_text().splitlines()]
    validation = [row for row in scalars if "vod/entire_area/mAP_3d" in row]
    assert len(validation) == 1 and 0.0 <= validation[0]["vod/entire_area/mAP_3d"] <= 100.0, validation
    dumped = next((tmp_path / "work").rglob("*.py"))  # the config the tool wrote: our model, the user's loader
    text = dumped.read_text()
    assert "RadarGaussianDet3D" in text and "vod_radar_infos_full.pkl" in text and "RGD3DRunner" in text


def test_without_the_start_up_hook_mmengine_cannot_read_the_base(mmdet3d, user_config, tmp_path):
    proc = _train(_mmdet3d_train_tool(mmdet3d), user_config, tmp_path / "work", RGD3D_NO_STARTUP_HOOK="1")
    assert proc.returncode != 0
    assert "mmengine does not support to load rgd3d_plugin config" in proc.stderr, proc.stderr[-3000:]

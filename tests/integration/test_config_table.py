"""The entry of mmengine's config-package table, and its switch RGD3D_NO_CONFIG_TABLE.

Each test works on an empty copy of `mmengine.config.utils.MODULE2PACKAGE`, which mmengine reads when it resolves a
`package::` base; the base is read by mmengine itself, in this process (tests/packaging reads them from outside
the repository, in fresh interpreters and installs).
"""
import pytest
from mmengine.config import Config
from mmengine.config import utils as config_utils

from rgd3d_plugin.integration import config_table
from tests import REPO_ROOT
from tests.packaging.config_results import without_scope

USER_CONFIG = ("_base_ = ['rgd3d_plugin::_base_/models/rgd3d_vod.py']\n"
               "model = dict(pts_bbox_head=dict(loss_gaussian=dict(loss_weight=0.5)))\n")


@pytest.fixture
def table(monkeypatch):
    """mmengine's table, empty, for this test only."""
    monkeypatch.setattr(config_utils, "MODULE2PACKAGE", {})
    return config_utils


@pytest.fixture
def user_config(tmp_path):
    path = tmp_path / "my_experiment.py"
    path.write_text(USER_CONFIG)
    return path


def test_the_entry_names_the_module_whose_folder_holds_the_configs(monkeypatch, table, user_config):
    monkeypatch.delenv(config_table.SWITCH, raising=False)
    config_table.install()  # mmengine's config utilities are imported already: the entry is made at once
    assert table.MODULE2PACKAGE == {"rgd3d_plugin": "rgd3d_plugin.config_provider"}
    user = Config.fromfile(user_config).to_dict()
    ours = Config.fromfile(REPO_ROOT / "configs" / "_base_" / "models" / "rgd3d_vod.py").to_dict()
    assert user["model"]["_scope_"] == "rgd3d_plugin"  # read as the package's base
    loss = user["model"]["pts_bbox_head"]["loss_gaussian"]
    assert loss["loss_weight"] == 0.5 != ours["model"]["pts_bbox_head"]["loss_gaussian"]["loss_weight"]
    loss["loss_weight"] = ours["model"]["pts_bbox_head"]["loss_gaussian"]["loss_weight"]
    assert without_scope(user) == ours  # everything else is the repository's base, read by path


def test_switched_off_mmengine_refuses_the_prefix(monkeypatch, table, user_config):
    monkeypatch.setenv(config_table.SWITCH, "1")
    config_table.install()
    assert table.MODULE2PACKAGE == {}
    with pytest.raises(AssertionError, match="mmengine does not support to load rgd3d_plugin config"):
        Config.fromfile(user_config)


def test_an_entry_already_in_the_table_is_kept(table):
    table.MODULE2PACKAGE["rgd3d_plugin"] = "somebody_else"
    config_table.add_entry(table, "rgd3d_plugin.config_provider")
    assert table.MODULE2PACKAGE == {"rgd3d_plugin": "somebody_else"}

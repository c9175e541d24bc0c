"""The safe checkpoint loader's installation into mmengine, and its switch RGD3D_NO_CHECKPOINT_LOADER.

`install()` runs the installation at once when mmengine's checkpoint module is imported already, as it is in this
process; each test works on a copy of mmengine's table of loaders, which starts with mmengine's own local loader.
(tests/runtime/test_checkpoint_loading.py checks `import rgd3d_plugin` in a fresh process, and the loader itself.)
"""
import pytest
from mmengine.runner import checkpoint as mmengine_checkpoint
from mmengine.runner.checkpoint import CheckpointLoader

from rgd3d_plugin.integration import checkpoint_loader
from rgd3d_plugin.runtime.checkpoint_loading import load_from_local_safe


@pytest.fixture
def mmengine_loaders(monkeypatch):
    """mmengine's table of loaders for this test only, its local-path entry set back to mmengine's own."""
    monkeypatch.setattr(CheckpointLoader, "_schemes", {**CheckpointLoader._schemes,
                                                      "": mmengine_checkpoint.load_from_local})
    return CheckpointLoader._schemes


def test_install_makes_the_safe_loader_mmengines_local_loader(monkeypatch, mmengine_loaders):
    monkeypatch.delenv(checkpoint_loader.SWITCH, raising=False)
    others = {prefix: loader for prefix, loader in mmengine_loaders.items() if prefix}
    checkpoint_loader.install()
    assert CheckpointLoader._get_checkpoint_loader("/any/local/file.pth") is load_from_local_safe
    # URLs and the other prefixes keep mmengine's loaders.
    assert {prefix: loader for prefix, loader in CheckpointLoader._schemes.items() if prefix} == others


def test_switched_off_it_leaves_mmengines_loader(monkeypatch, mmengine_loaders):
    monkeypatch.setenv(checkpoint_loader.SWITCH, "1")
    checkpoint_loader.install()
    assert CheckpointLoader._get_checkpoint_loader("/any/local/file.pth") is mmengine_checkpoint.load_from_local


def test_a_failed_installation_warns_and_names_the_switch(monkeypatch):
    class NoLoaderTable:  # a module without CheckpointLoader
        pass

    with pytest.warns(RuntimeWarning, match=r"could not install its safe checkpoint loader .*"
                                            r"RGD3D_NO_CHECKPOINT_LOADER=1 skips it"):
        checkpoint_loader.register_safe_loader(NoLoaderTable())

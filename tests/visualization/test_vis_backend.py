"""OptionalTensorboardVisBackend: without tensorboard, one logged note and nothing written."""
import logging
import sys

import pytest
from mmengine.visualization import TensorboardVisBackend

from rgd3d_plugin.visualization.vis_backend import OptionalTensorboardVisBackend


@pytest.fixture
def no_tensorboard(monkeypatch):
    """Hides tensorboard (installed or not): importing it, or torch's wrapper of it, raises ImportError."""
    for name in [m for m in sys.modules if m.split(".")[0] in ("tensorboard", "tensorboardX")
                 or m.startswith("torch.utils.tensorboard")]:
        monkeypatch.delitem(sys.modules, name)
    for name in ("tensorboard", "tensorboardX", "torch.utils.tensorboard"):
        monkeypatch.setitem(sys.modules, name, None)  # None in sys.modules makes `import name` fail


def test_tensorboard_backend_is_optional(tmp_path, monkeypatch, no_tensorboard):
    with pytest.raises(ImportError):  # the blocker works: mmengine's own backend fails at the first scalar
        TensorboardVisBackend(save_dir=str(tmp_path / "mmengine")).add_scalars(dict(loss=1.0), step=1)
    logged = []
    module = sys.modules[OptionalTensorboardVisBackend.__module__]
    monkeypatch.setattr(module, "print_log", lambda msg, **kw: logged.append((msg, kw.get("level"))))
    save_dir = tmp_path / "ours"
    backend = OptionalTensorboardVisBackend(save_dir=str(save_dir))
    backend.add_scalars(dict(loss=1.0), step=1)
    backend.add_scalar("lr", 0.1, step=2)
    backend.close()
    assert len(logged) == 1 and logged[0][1] == logging.WARNING, logged
    assert "tensorboard is not installed" in logged[0][0] and "pip install tensorboard" in logged[0][0]
    assert not any(save_dir.rglob("*")), list(save_dir.rglob("*"))  # no event file, nothing else either

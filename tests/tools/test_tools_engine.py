"""Unit tests of the engine glue: checkpoint loading and publishing, resume resolution, seeding, logging."""
import logging
import os
import sys

import numpy as np
import pytest
import torch
from mmengine.logging import HistoryBuffer
from mmengine.runner.checkpoint import CheckpointLoader
from mmengine.visualization import TensorboardVisBackend

from rgd3d_plugin.engine.hooks.epoch_seed_hook import derive_seed, seed_everything
from rgd3d_plugin.engine.runner.checkpoint_files import find_resumable_checkpoint, partial_name
from rgd3d_plugin.runtime.atomic_write import publish
from rgd3d_plugin.engine.runner.cpu_distributed import init_cpu_process_group
from rgd3d_plugin.visualization.vis_backend import OptionalTensorboardVisBackend


def _mmengine_style_checkpoint():
    # What mmengine writes: a HistoryBuffer and numpy objects, which weights_only=True alone rejects.
    return dict(meta=dict(epoch=1, seed=np.int64(3)), state_dict=dict(w=torch.arange(3.0)),
                message_hub=dict(log_scalars=dict(loss=HistoryBuffer([1.0, 2.0], [1, 1]))))


def test_mmengine_loader_reads_mmengine_checkpoints(tmp_path):
    path = tmp_path / "epoch_1.pth"
    torch.save(_mmengine_style_checkpoint(), path)
    with pytest.raises(Exception, match="(?i)weights_only"):
        torch.load(path)  # the failure the allow-list exists for
    ckpt = CheckpointLoader.load_checkpoint(str(path), map_location="cpu")
    assert ckpt["meta"]["seed"] == 3
    assert isinstance(ckpt["message_hub"]["log_scalars"]["loss"], HistoryBuffer)
    torch.testing.assert_close(ckpt["state_dict"]["w"], torch.arange(3.0))


def test_publish_replaces_atomically(tmp_path):
    final = tmp_path / "epoch_2.pth"
    final.write_bytes(b"old")
    partial = tmp_path / partial_name("epoch_2.pth")
    partial.write_bytes(b"new")
    assert not partial.name.endswith(".pth")  # never mistaken for a checkpoint
    publish(str(partial), str(final))
    assert final.read_bytes() == b"new" and not partial.exists()


def test_resumable_checkpoint_prefers_record_then_newest(tmp_path):
    assert find_resumable_checkpoint(str(tmp_path)) is None
    for i, name in enumerate(["epoch_1.pth", "epoch_2.pth", ".epoch_3.pth.partial", "best_x.pth"]):
        (tmp_path / name).write_bytes(b"x")
        os.utime(tmp_path / name, (1000 + i, 1000 + i))
    (tmp_path / "last_checkpoint").write_text(str(tmp_path / "epoch_1.pth"))
    assert find_resumable_checkpoint(str(tmp_path)) == str(tmp_path / "epoch_1.pth")
    # A record truncated by a kill, or naming a file that is gone: newest epoch_/iter_ file wins.
    (tmp_path / "last_checkpoint").write_text(str(tmp_path / "epo"))
    assert find_resumable_checkpoint(str(tmp_path)) == str(tmp_path / "epoch_2.pth")
    (tmp_path / "last_checkpoint").write_text("")
    assert find_resumable_checkpoint(str(tmp_path)) == str(tmp_path / "epoch_2.pth")


def test_derive_seed_and_seed_everything():
    # A function of its arguments only: neither reads nor advances the global generators.
    np.random.seed(1)
    torch.manual_seed(1)
    seed = derive_seed(0, 1)
    after = (np.random.rand(), torch.rand(1).item())
    np.random.seed(1)
    torch.manual_seed(1)
    assert (np.random.rand(), torch.rand(1).item()) == after
    np.random.seed(2)
    assert derive_seed(0, 1) == seed and isinstance(seed, int) and 0 <= seed < 2 ** 32
    assert derive_seed(-1) == derive_seed(2 ** 32 - 1)  # entropy is taken modulo 2^32
    assert len({derive_seed(0, e) for e in range(50)}) == 50
    assert derive_seed(0, 1) != derive_seed(1, 0)
    seed_everything(7)
    first = (np.random.rand(), torch.rand(1).item())
    seed_everything(7)
    assert (np.random.rand(), torch.rand(1).item()) == first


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


def test_cpu_process_group_errors(monkeypatch):
    with pytest.raises(ValueError, match="launcher must be 'pytorch' or 'slurm'"):
        init_cpu_process_group("mpi")
    for key in ("RANK", "WORLD_SIZE", "MASTER_ADDR", "MASTER_PORT", "SLURM_PROCID"):
        monkeypatch.delenv(key, raising=False)
    with pytest.raises(RuntimeError, match=r"\['RANK', 'WORLD_SIZE', 'MASTER_ADDR', 'MASTER_PORT'\]"):
        init_cpu_process_group("pytorch")
    with pytest.raises(RuntimeError, match="SLURM_PROCID is not set"):
        init_cpu_process_group("slurm")


def _fake_runner(**kw):
    from types import SimpleNamespace

    loader = SimpleNamespace(num_workers=kw.pop("num_workers", 0), persistent_workers=kw.pop("persistent", False),
                             worker_init_fn=None)
    return SimpleNamespace(seed=kw.pop("seed", 11), epoch=kw.pop("epoch", 0), rank=kw.pop("rank", 0),
                           max_epochs=kw.pop("max_epochs", 10), train_dataloader=loader,
                           train_loop=SimpleNamespace(stop_training=False))


def test_epoch_seed_hook_state_depends_only_on_seed_epoch_rank():
    from rgd3d_plugin.engine.hooks.epoch_seed_hook import EpochSeedHook

    hook = EpochSeedHook()
    runner = _fake_runner(epoch=3, num_workers=2)
    np.random.seed(123)  # whatever came before must not matter
    hook.before_train_epoch(runner)
    drawn = np.random.rand(3)
    seed_everything(derive_seed(derive_seed(11, 3), 0))
    np.testing.assert_array_equal(drawn, np.random.rand(3))
    # Workers: a stream per (epoch, rank, worker), set afresh each epoch.
    runner.train_dataloader.worker_init_fn(1)
    w1 = torch.rand(2)
    seed_everything(derive_seed(derive_seed(11, 3), 0, 1))
    assert torch.equal(w1, torch.rand(2))
    hook.before_train_epoch(_fake_runner(epoch=4))
    assert not np.array_equal(np.random.rand(3), drawn)



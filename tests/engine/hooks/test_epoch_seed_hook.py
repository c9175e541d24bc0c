"""EpochSeedHook and its seeds: a function of (seed, epoch, rank, worker) only, never of what ran before."""
from types import SimpleNamespace

import numpy as np
import torch

from rgd3d_plugin.engine.hooks.epoch_seed_hook import EpochSeedHook, derive_seed, seed_everything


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


def _fake_runner(**kw):
    loader = SimpleNamespace(num_workers=kw.pop("num_workers", 0), persistent_workers=kw.pop("persistent", False),
                             worker_init_fn=None)
    return SimpleNamespace(seed=kw.pop("seed", 11), epoch=kw.pop("epoch", 0), rank=kw.pop("rank", 0),
                           max_epochs=kw.pop("max_epochs", 10), train_dataloader=loader,
                           train_loop=SimpleNamespace(stop_training=False))


def test_epoch_seed_hook_state_depends_only_on_seed_epoch_rank():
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

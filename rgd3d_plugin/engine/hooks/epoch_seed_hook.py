"""Per-epoch seeding: the random state of epoch e depends only on (seed, e), so a resumed run repeats."""
import random
from functools import partial

import numpy as np
import torch
from mmengine.hooks import Hook
from mmengine.logging import print_log

from rgd3d_plugin.registry import HOOKS


def derive_seed(*entropy: int) -> int:
    """A 32-bit seed mixed from integers (numpy's SeedSequence: nearby inputs give unrelated seeds)."""
    return int(np.random.SeedSequence([int(e) & 0xFFFFFFFF for e in entropy]).generate_state(1)[0])


def seed_everything(seed: int) -> None:
    """Seeds Python's, numpy's and torch's global generators."""
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def _seed_worker(worker_id: int, epoch_seed: int, rank: int) -> None:
    seed_everything(derive_seed(epoch_seed, rank, worker_id))


@HOOKS.register_module()
class EpochSeedHook(Hook):
    """Reseeds every random generator at the start of each training epoch from (seed, epoch).

    mmengine seeds once, at start-up; a run resumed at epoch e would then draw other augmentations than
    the uninterrupted run, which had consumed e epochs of random numbers. Making the state a function of
    (seed, epoch) makes `--resume` reproduce the uninterrupted losses, and gives each epoch and each
    data-loader worker its own stream (mmengine's `worker_init_fn` repeats the same one every epoch).
    Named in `configs/_base_/default_runtime.py`, so every run of the project's configs has it.
    """

    priority = "VERY_HIGH"

    def __init__(self) -> None:
        self._warned = False

    def before_train_epoch(self, runner) -> None:
        epoch_seed = derive_seed(runner.seed, runner.epoch)
        seed_everything(derive_seed(epoch_seed, runner.rank))
        loader = runner.train_dataloader
        if loader.num_workers == 0:
            return
        if loader.persistent_workers:
            if not self._warned:
                print_log("EpochSeedHook: persistent workers keep their first seed; set "
                          "persistent_workers=False for a resumable, per-epoch random stream",
                          logger="current", level=30)
                self._warned = True
            return
        loader.worker_init_fn = partial(_seed_worker, epoch_seed=epoch_seed, rank=runner.rank)

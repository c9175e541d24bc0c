"""Fitting a training run to a wall-clock budget: plan the epochs, fit the learning-rate schedule to them."""
import logging
import math
import time
from typing import Iterable, List, Optional

from mmengine.hooks import Hook
from mmengine.logging import print_log
from mmengine.optim.scheduler.param_scheduler import INF
from mmengine.runner import EpochBasedTrainLoop

from rgd3d_plugin.registry import HOOKS


def _schedulers(param_schedulers) -> List:
    """mmengine's `runner.param_schedulers`: a list, or a dict of lists (one per optimizer), or None."""
    if param_schedulers is None:
        return []
    if isinstance(param_schedulers, dict):
        return [s for group in param_schedulers.values() for s in group]
    return list(param_schedulers)


def fit_schedules(schedulers: Iterable, planned_epochs: int, iters_per_epoch: int) -> List[str]:
    """Makes every cosine schedule end in the last planned step, whatever step it is at now.

    A scheduler with `T_max` (CosineAnnealingLR and its momentum / parameter siblings) gets
    `end = planned end` and `T_max = end - begin - 1`, in its own unit (epochs when `by_epoch`, else
    iterations), so that its last step, at `eta_min`, is the last step of training. mmengine computes
    the cosine in its chainable form, lr_t - eta_min = (lr_t-1 - eta_min) (1 + cos(pi t / T)) /
    (1 + cos(pi (t - 1) / T)): after a change of T at step t0 the product telescopes to
    (lr_t0 - eta_min) (1 + cos(pi t / T)) / (1 + cos(pi t0 / T)), which still reaches eta_min at t = T.

    Args:
        schedulers: mmengine parameter schedulers (each with `begin`, `end`, `by_epoch`).
        planned_epochs: the epoch training will stop after.
        iters_per_epoch: iterations per epoch.

    Returns:
        One line per scheduler that ends after the plan but has no `T_max` to fit (e.g. MultiStepLR):
        its later steps will not happen.
    """
    cut = []
    for scheduler in schedulers:
        end = planned_epochs if scheduler.by_epoch else planned_epochs * iters_per_epoch
        unit = "epoch" if scheduler.by_epoch else "iteration"
        if hasattr(scheduler, "T_max"):
            if scheduler.begin < end:
                scheduler.end = end
                scheduler.T_max = max(1, end - scheduler.begin - 1)
        elif scheduler.begin < end < scheduler.end < INF:
            cut.append(f"{type(scheduler).__name__} ends at {unit} {scheduler.end}, after the planned end ({end})")
    return cut


@HOOKS.register_module()
class TrainTimeBudgetHook(Hook):
    """Plans the run to a wall-clock budget, so that the whole learning-rate schedule fits in it.

    At the start it fits the cosine schedule to the configured epochs (`fit_schedules`). After every
    epoch it plans again: how many epochs fit in what is left of the budget at the time per iteration
    measured so far (the mean over this process's epochs, or the last epoch's when that was slower: a
    machine that slows down shortens the plan), never more than the config's `max_epochs` and never
    fewer than one more epoch. The cosine is fitted to every new plan, so the learning rate reaches its
    final value in the planned last iteration, and training stops after the planned epoch. Each plan is
    logged: "N iterations planned at X s each". A run that fits keeps the configured epochs.

    A resumed run plans from its own start (its budget counts from the resume). Planning depends on
    time, so a budget-limited run is not bit-reproducible; one whose plan is the config's is.

    Args:
        max_seconds: training budget in seconds, from the start of training in this process.
    """

    priority = "BELOW_NORMAL"  # before ParamSchedulerHook ('LOW') steps the epoch's schedules

    def __init__(self, max_seconds: float) -> None:
        if not max_seconds > 0:
            raise ValueError(f"max_seconds must be positive, got {max_seconds}")
        self.max_seconds = float(max_seconds)
        self.planned_epochs: Optional[int] = None
        self._start = 0.0
        self._epoch_start = 0.0
        self._epochs_here = 0
        self._last_epoch_s = 0.0

    def before_train(self, runner) -> None:
        if not isinstance(runner.train_loop, EpochBasedTrainLoop):
            raise TypeError(f"TrainTimeBudgetHook plans epochs: it needs an EpochBasedTrainLoop, "
                            f"got {type(runner.train_loop).__name__}")
        self._start = time.perf_counter()
        self._plan(runner, runner.max_epochs, f"(the config's {runner.max_epochs} epochs; planned again after "
                                              f"each epoch within the {self.max_seconds:.0f} s budget)")

    def before_train_epoch(self, runner) -> None:
        self._epoch_start = time.perf_counter()

    def after_train_epoch(self, runner) -> None:
        now = time.perf_counter()
        done = runner.epoch + 1
        self._epochs_here += 1
        self._last_epoch_s = now - self._epoch_start
        if done >= self.planned_epochs:
            if done < runner.max_epochs:
                runner.train_loop.stop_training = True
                print_log(f"TrainTimeBudgetHook: stopping after epoch {done} of {runner.max_epochs}, as planned "
                          f"({now - self._start:.0f} s of the {self.max_seconds:.0f} s budget used)",
                          logger="current", level=logging.WARNING)
            return
        iters_per_epoch = len(runner.train_dataloader)
        per_iter = max((now - self._start) / self._epochs_here, self._last_epoch_s) / iters_per_epoch
        left = self.max_seconds - (now - self._start)
        fit = math.floor(left / (per_iter * iters_per_epoch)) if left > 0 else 0
        planned = min(runner.max_epochs, max(done + 1, done + fit))
        if planned != self.planned_epochs:
            self._plan(runner, planned, f"at {per_iter:.3f} s each ({planned} of {runner.max_epochs} epochs; "
                                        f"{now - self._start:.0f} s used of the {self.max_seconds:.0f} s budget)")

    def _plan(self, runner, planned_epochs: int, detail: str) -> None:
        iters_per_epoch = len(runner.train_dataloader)
        self.planned_epochs = planned_epochs
        schedulers = _schedulers(runner.param_schedulers)
        for line in fit_schedules(schedulers, planned_epochs, iters_per_epoch):
            print_log(f"TrainTimeBudgetHook: {line}: its later steps will not happen", logger="current",
                      level=logging.WARNING)
        fitted = "; the cosine schedule now ends with them" if any(hasattr(s, "T_max") for s in schedulers) else ""
        print_log(f"TrainTimeBudgetHook: {planned_epochs * iters_per_epoch} iterations planned {detail}{fitted}",
                  logger="current")

"""TrainTimeBudgetHook: the run is planned to the budget and the learning rate always reaches eta_min.

The schedules are mmengine's own (their chainable formulas); the reference is the closed-form cosine,
evaluated in float64 from the definition.
"""
import math
from types import SimpleNamespace
from unittest import mock

import pytest
import torch
from mmengine.optim.scheduler import CosineAnnealingLR, LinearLR, MultiStepLR
from mmengine.runner import EpochBasedTrainLoop, IterBasedTrainLoop

from rgd3d_plugin.engine.hooks import train_time_budget_hook as budget_plan
from rgd3d_plugin.engine.hooks.train_time_budget_hook import TrainTimeBudgetHook, fit_schedules

BASE_LR, ETA_MIN = 2e-3, 2e-6


def _optimizer():
    return torch.optim.SGD([torch.nn.Parameter(torch.zeros(1))], lr=BASE_LR)


def _lr(optimizer):
    return optimizer.param_groups[0]["lr"]


def _step(optimizer, schedulers):
    optimizer.step()
    for scheduler in schedulers:
        scheduler.step()


def test_fitted_cosine_continues_from_its_value_and_ends_at_eta_min():
    optimizer = _optimizer()
    cosine = CosineAnnealingLR(optimizer, T_max=1440, eta_min=ETA_MIN, begin=0, end=1440, by_epoch=False)
    t0 = 200
    lrs = []
    for _ in range(t0):
        lrs.append(_lr(optimizer))
        _step(optimizer, [cosine])
    v0 = _lr(optimizer)
    assert fit_schedules([cosine], planned_epochs=5, iters_per_epoch=100) == []
    assert (cosine.end, cosine.T_max) == (500, 499)
    while len(lrs) < 500:
        lrs.append(_lr(optimizer))
        _step(optimizer, [cosine])
    # From t0 on: eta + (v0 - eta) (1 + cos(pi t / T)) / (1 + cos(pi t0 / T)), T = 499 (float64 closed form).
    for t in range(t0, 500):
        want = ETA_MIN + (v0 - ETA_MIN) * (1 + math.cos(math.pi * t / 499)) / (1 + math.cos(math.pi * t0 / 499))
        assert lrs[t] == pytest.approx(want, rel=1e-9, abs=1e-15), t
    assert lrs[-1] == pytest.approx(ETA_MIN, abs=1e-15)  # the last planned iteration trains at eta_min
    assert all(a >= b for a, b in zip(lrs, lrs[1:]))


def test_fitting_epoch_schedules_warmups_and_cut_schedules():
    optimizer = _optimizer()
    warmup = LinearLR(optimizer, start_factor=1 / 3, begin=0, end=50, by_epoch=False)
    cosine = CosineAnnealingLR(optimizer, T_max=12, eta_min=ETA_MIN, begin=0, end=12, by_epoch=True)
    steps = MultiStepLR(optimizer, milestones=[8, 11], begin=0, end=12, by_epoch=True)
    cut = fit_schedules([warmup, cosine, steps], planned_epochs=10, iters_per_epoch=120)
    assert (warmup.begin, warmup.end) == (0, 50)  # ends before the plan: left alone
    assert (cosine.end, cosine.T_max) == (10, 9)  # in epochs: the 10th epoch trains at eta_min
    assert cut == ["MultiStepLR ends at epoch 12, after the planned end (10)"]
    assert fit_schedules([cosine], planned_epochs=1, iters_per_epoch=120) == [] and cosine.T_max == 1


class _Loop(EpochBasedTrainLoop):
    """An EpochBasedTrainLoop without a runner: only `stop_training` is used."""

    def __init__(self):  # noqa: D107 (the real one needs a runner and a data loader)
        self.stop_training = False


def _run(epoch_seconds, max_epochs=10, iters_per_epoch=20, budget=100.0):
    """Simulates training: each epoch takes `epoch_seconds[e]` on a fake clock; the schedules step per iteration
    as mmengine's ParamSchedulerHook does. Returns (epochs trained, seconds used, lr of each iteration, hook)."""
    optimizer = _optimizer()
    schedulers = [LinearLR(optimizer, start_factor=1 / 3, begin=0, end=10, by_epoch=False),
                  CosineAnnealingLR(optimizer, T_max=12 * iters_per_epoch, eta_min=ETA_MIN, begin=0,
                                    end=12 * iters_per_epoch, by_epoch=False)]
    clock = [0.0]
    runner = SimpleNamespace(epoch=0, max_epochs=max_epochs, train_loop=_Loop(), train_dataloader=[0] * iters_per_epoch,
                             param_schedulers=schedulers)
    hook = TrainTimeBudgetHook(max_seconds=budget)
    lrs = []
    with mock.patch.object(budget_plan.time, "perf_counter", lambda: clock[0]), \
            mock.patch.object(budget_plan, "print_log"):
        hook.before_train(runner)
        while runner.epoch < max_epochs and not runner.train_loop.stop_training:
            hook.before_train_epoch(runner)
            for _ in range(iters_per_epoch):
                lrs.append(_lr(optimizer))
                _step(optimizer, schedulers)
            clock[0] += epoch_seconds[runner.epoch]
            hook.after_train_epoch(runner)
            runner.epoch += 1
    return runner.epoch, clock[0], lrs, hook


def test_a_run_that_fits_keeps_its_epochs_and_anneals_to_the_end():
    epochs, used, lrs, hook = _run([5.0] * 10)
    assert epochs == 10 and hook.planned_epochs == 10 and used == 50
    assert lrs[-1] == pytest.approx(ETA_MIN, abs=1e-15)  # the config's 12-epoch cosine ends with the 10 trained


def test_a_slow_machine_gets_fewer_epochs_with_the_whole_schedule():
    epochs, used, lrs, _ = _run([15.0] * 10)  # 150 s for 10 epochs do not fit in 100 s
    # After epoch 1: 85 s left at 15 s an epoch -> 5 more: 6 epochs, 90 s.
    assert epochs == 6 and used == 90 <= 100
    assert len(lrs) == 6 * 20 and lrs[-1] == pytest.approx(ETA_MIN, abs=1e-15)
    assert max(lrs) <= BASE_LR and all(a >= b for a, b in zip(lrs[10:], lrs[11:]))


def test_a_machine_that_slows_down_shortens_the_plan_and_still_anneals():
    epochs, used, lrs, _ = _run([5.0, 5.0, 30.0, 30.0, 30.0, 30.0, 30.0, 30.0, 30.0, 30.0])
    # Plans: after epoch 1, 10 (the config's); after epoch 3 (40 s, 30 s per epoch now), 3 + 2 = 5.
    assert epochs == 5 and used == 100
    assert lrs[-1] == pytest.approx(ETA_MIN, abs=1e-15)


def test_never_fewer_than_one_more_epoch_so_the_schedule_can_end():
    epochs, used, lrs, _ = _run([150.0] * 10)  # the first epoch alone exceeds the budget
    assert epochs == 2 and lrs[-1] == pytest.approx(ETA_MIN, abs=1e-15)


def test_budget_hook_errors():
    with pytest.raises(ValueError, match="max_seconds must be positive"):
        TrainTimeBudgetHook(0)
    runner = SimpleNamespace(train_loop=IterBasedTrainLoop.__new__(IterBasedTrainLoop))
    with pytest.raises(TypeError, match="needs an EpochBasedTrainLoop, got IterBasedTrainLoop"):
        TrainTimeBudgetHook(10).before_train(runner)
    with pytest.raises(TypeError, match="unexpected keyword argument 'seconds'"):
        TrainTimeBudgetHook(seconds=10)

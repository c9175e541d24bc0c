"""AdaptiveThreadsHook and its search: the thread count tuned per iteration, where the count is free."""
from types import SimpleNamespace
from unittest import mock

import pytest
import torch
from mmengine.config import Config

from rgd3d_plugin.engine import RGD3DRunner
from rgd3d_plugin.engine.hooks import adaptive_threads_hook as thread_tuning
from rgd3d_plugin.engine.hooks.adaptive_threads_hook import AdaptiveThreadsHook, ThreadCountSearch, thread_candidates
from rgd3d_plugin.runtime.threads import THREADS_ENV
from tests.toy import TOY_RUNTIME_CONFIG

_POLICY_VARS = ("OMP_NUM_THREADS", "OMP_WAIT_POLICY", "GOMP_SPINCOUNT", THREADS_ENV)


def test_thread_candidates():
    assert thread_candidates(2) == [2, 1]
    assert thread_candidates(16) == [16, 8, 4, 2, 1]
    assert thread_candidates(6) == [6, 3, 1]
    assert thread_candidates(1) == [1]


def _drive(search, seconds_at, iterations):
    """Runs `iterations` iterations; `seconds_at(threads, i)` is the time of iteration i at that count."""
    used, lines = [], []
    for i in range(iterations):
        threads = search.threads()
        used.append(threads)
        line = search.record(seconds_at(threads, i))
        if line:
            lines.append((i, line))
    return used, lines


def test_search_probes_each_count_and_keeps_the_fastest():
    search = ThreadCountSearch([2, 1], probe_iters=2, interval=5, warmup_iters=1)
    idle = {2: 0.15, 1: 0.25}
    used, lines = _drive(search, lambda t, i: idle[t], 1 + 4)
    assert used == [2, 2, 2, 1, 1]  # warm-up, then 2 iterations at 2 threads, 2 at 1
    assert search.chosen == 2 and lines == [(4, "2 thread(s) (median iteration time at 2: 0.150 s, 1: 0.250 s)")]
    used, _ = _drive(search, lambda t, i: idle[t], 5)
    assert used == [2] * 5  # the interval at the choice


def test_search_follows_a_change_of_load():
    search = ThreadCountSearch([2, 1], probe_iters=3, interval=10, warmup_iters=0)
    # Idle for 30 iterations, then another job takes a core: two threads become slower than one.
    def seconds(threads, i):
        return {2: 0.15, 1: 0.25}[threads] if i < 30 else {2: 0.62, 1: 0.25}[threads]

    used, lines = _drive(search, seconds, 80)
    assert search.chosen == 1
    assert lines[0][1].startswith("2 thread(s)") and lines[-1][1].startswith("1 thread(s)")
    assert lines[-1][0] < 30 + 10 + 2 * 3 + 1  # decided within one interval and one round of the change
    assert used[-10:] == [1] * 10


def test_search_keeps_its_choice_within_min_gain():
    search = ThreadCountSearch([2, 1], probe_iters=2, interval=3, warmup_iters=0, min_gain=0.1)
    _drive(search, lambda t, i: {2: 1.0, 1: 0.95}[t], 20)  # 5 % faster: not worth a change
    assert search.chosen == 2


def test_search_rejects_bad_settings():
    with pytest.raises(ValueError, match=r"at least two distinct thread counts, got \[2\]"):
        ThreadCountSearch([2])
    with pytest.raises(ValueError, match="probe_iters must be an integer >= 1, got 0"):
        ThreadCountSearch([2, 1], probe_iters=0)
    with pytest.raises(ValueError, match=r"min_gain must lie in \[0, 1\), got 1.5"):
        ThreadCountSearch([2, 1], min_gain=1.5)
    with pytest.raises(ValueError, match="interval must be an integer >= 1"):
        AdaptiveThreadsHook(interval=0)
    with pytest.raises(TypeError, match="unexpected keyword argument 'threads'"):
        AdaptiveThreadsHook(threads=2)


def test_hook_sets_threads_per_iteration_and_restores_them(monkeypatch):
    for name in _POLICY_VARS:  # a free thread count, whatever this test process was started with
        monkeypatch.delenv(name, raising=False)
    calls, clock = [], [0.0]
    costs = {2: 0.6, 1: 0.25}  # a loaded machine
    runner = SimpleNamespace(iter=0, cfg={})
    with mock.patch.object(thread_tuning.torch, "get_num_threads", lambda: 2), \
            mock.patch.object(thread_tuning.torch, "set_num_threads", calls.append), \
            mock.patch.object(thread_tuning.time, "perf_counter", lambda: clock[0]), \
            mock.patch.object(thread_tuning, "print_log") as log:
        hook = AdaptiveThreadsHook(probe_iters=2, interval=4, warmup_iters=1)
        hook.before_train(runner)
        for i in range(10):
            runner.iter = i
            hook.before_train_iter(runner, i)
            clock[0] += costs[calls[-1]]
            hook.after_train_iter(runner, i)
        hook.after_train(runner)
    assert calls == [2, 2, 2, 1, 1, 1, 1, 1, 1, 1, 2]  # probe 2, probe 1, then 1; restored to 2 at the end
    assert "from iteration 6, 1 thread(s)" in log.call_args.args[0]


@pytest.mark.parametrize("env, deterministic, tuned", [
    ({}, False, True),
    ({"OMP_NUM_THREADS": "2"}, False, False),  # the user fixed the count
    ({THREADS_ENV: "1"}, False, False),
    ({}, True, False),  # results may depend on the thread count
])
def test_the_thread_hook_tunes_only_where_the_count_is_free(tmp_path, monkeypatch, env, deterministic, tuned):
    for name in _POLICY_VARS:
        monkeypatch.delenv(name, raising=False)
    for name, value in env.items():
        monkeypatch.setenv(name, value)
    cfg = Config.fromfile(TOY_RUNTIME_CONFIG)
    cfg.merge_from_dict(dict(work_dir=str(tmp_path), experiment_name=tmp_path.name,
                             randomness=dict(seed=0, deterministic=deterministic)))
    try:
        runner = RGD3DRunner.from_cfg(cfg)
    finally:
        torch.use_deterministic_algorithms(False)  # set_randomness changes it for the whole process
    # The config names both hooks (RGD3DRunner adds none); the thread hook decides at the start of training.
    hooks = {type(hook).__name__: hook for hook in runner.hooks}
    assert {"AdaptiveThreadsHook", "EpochSeedHook"} <= set(hooks)
    with mock.patch.object(thread_tuning.torch, "get_num_threads", lambda: 2):
        hooks["AdaptiveThreadsHook"].before_train(runner)
    assert hooks["AdaptiveThreadsHook"].tuning == tuned

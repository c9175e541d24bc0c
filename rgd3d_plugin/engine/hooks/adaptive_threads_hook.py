"""CPU training at the thread count that is fastest now, measured at the start and again every so often.

On an idle machine one thread per core is fastest; when another job holds a core, every OpenMP region
waits for the thread that lost its core, and one thread fewer is faster (docs/benchmarks.md: a demo
step takes 0.15 s at two threads idle, 0.25 s at one thread idle or loaded, 0.6 s at two threads
loaded). Neither count is right on every machine at every moment, so training measures them.
"""
import logging
import statistics
import time
from typing import Dict, List, Optional, Sequence

import torch
from mmengine.hooks import Hook
from mmengine.logging import print_log

from rgd3d_plugin.registry import HOOKS
from rgd3d_plugin.runtime.threads import thread_count_is_adaptive


def thread_candidates(max_threads: int) -> List[int]:
    """`max_threads`, then halved down to 1: [2, 1] on two cores, [16, 8, 4, 2, 1] on sixteen."""
    candidates = [max_threads]
    while candidates[-1] > 1:
        candidates.append(candidates[-1] // 2)
    return candidates


class ThreadCountSearch:
    """Chooses a thread count from measured iteration times (no torch and no clock inside: testable).

    Rounds of probes: each candidate runs `probe_iters` iterations, the current choice first; the
    candidate with the smallest median time becomes the choice if it beats the current one by more
    than `min_gain`. Then `interval` iterations run at the choice and the next round starts, so a change
    of load is followed. The first `warmup_iters` iterations (one-time start-up costs) are not measured.

    Usage: before each iteration `threads()`; after it `record(seconds)`, which returns a line to log
    when a round changed the choice (or ended the first round).
    """

    def __init__(self, candidates: Sequence[int], probe_iters: int = 4, interval: int = 100,
                 warmup_iters: int = 3, min_gain: float = 0.05) -> None:
        if len(candidates) < 2 or len(set(candidates)) != len(candidates):
            raise ValueError(f"candidates must be at least two distinct thread counts, got {list(candidates)}")
        for name, value, low in (("probe_iters", probe_iters, 1), ("interval", interval, 1),
                                 ("warmup_iters", warmup_iters, 0)):
            if not (isinstance(value, int) and value >= low):
                raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
        if not 0 <= min_gain < 1:
            raise ValueError(f"min_gain must lie in [0, 1), got {min_gain}")
        self.candidates = list(candidates)
        self.chosen = self.candidates[0]
        self.probe_iters, self.interval, self.min_gain = probe_iters, interval, min_gain
        self.rounds = 0
        self._phase = "warmup"
        self._left = warmup_iters
        self._probing = self.chosen
        self._queue: List[int] = []
        self._times: Dict[int, List[float]] = {}
        if warmup_iters == 0:
            self._start_round()

    def threads(self) -> int:
        """The thread count for the next iteration."""
        return self._probing if self._phase == "probe" else self.chosen

    def record(self, seconds: float) -> Optional[str]:
        """Takes the duration of the iteration that ran at `threads()`; a line to log, or None."""
        if self._phase == "probe":
            self._times.setdefault(self._probing, []).append(seconds)
        self._left -= 1
        if self._left > 0:
            return None
        if self._phase != "probe":
            self._start_round()
            return None
        if self._queue:
            self._probing, self._left = self._queue.pop(0), self.probe_iters
            return None
        return self._decide()

    def _start_round(self) -> None:
        order = [self.chosen] + [c for c in self.candidates if c != self.chosen]
        self._phase, self._probing, self._queue = "probe", order[0], order[1:]
        self._left, self._times = self.probe_iters, {}

    def _decide(self) -> Optional[str]:
        medians = {c: statistics.median(t) for c, t in self._times.items()}
        best = min(medians, key=medians.get)
        previous = self.chosen
        if medians[best] < medians[previous] * (1 - self.min_gain):
            self.chosen = best
        self._phase, self._left = "run", self.interval
        self.rounds += 1
        if self.chosen == previous and self.rounds > 1:
            return None
        timings = ", ".join(f"{c}: {medians[c]:.3f} s" for c in self.candidates)
        return f"{self.chosen} thread(s) (median iteration time at {timings})"


@HOOKS.register_module()
class AdaptiveThreadsHook(Hook):
    """Sets `torch.set_num_threads` for each training iteration from `ThreadCountSearch`.

    The candidates are torch's thread count at the start of training, halved down to one. Named in
    `configs/_base_/default_runtime.py`, so every run has it; it tunes only CPU training whose thread count
    is free: it stays idle where the count is fixed (`OMP_NUM_THREADS` or `RGD3D_THREADS=N`), where the run
    is deterministic (results may depend on the thread count) and where CUDA trains. The thread count in
    force before training is restored after it.

    Args:
        probe_iters: iterations per candidate in a round of probes.
        interval: iterations at the chosen count between two rounds.
        warmup_iters: first iterations left out of the measurements.
        min_gain: a candidate replaces the current choice when faster by more than this fraction.
    """

    priority = "NORMAL"

    def __init__(self, probe_iters: int = 4, interval: int = 100, warmup_iters: int = 3,
                 min_gain: float = 0.05) -> None:
        self._settings = dict(probe_iters=probe_iters, interval=interval, warmup_iters=warmup_iters,
                              min_gain=min_gain)
        ThreadCountSearch([2, 1], **self._settings)  # checks the settings now, not at the first iteration
        self._search: Optional[ThreadCountSearch] = None
        self._initial_threads = 1
        self._start = 0.0

    def before_train(self, runner) -> None:
        self._initial_threads = torch.get_num_threads()
        self._search = None
        reason = self._reason_to_stay_idle(runner)
        if reason:
            print_log(f"AdaptiveThreadsHook: not tuning the thread count ({reason})", logger="current",
                      level=logging.INFO)
            return
        candidates = thread_candidates(self._initial_threads)
        if len(candidates) > 1:
            self._search = ThreadCountSearch(candidates, **self._settings)

    @property
    def tuning(self) -> bool:
        """Whether this training run tunes the thread count (known from `before_train` on)."""
        return self._search is not None

    @staticmethod
    def _reason_to_stay_idle(runner) -> Optional[str]:
        if not thread_count_is_adaptive():
            return "fixed by OMP_NUM_THREADS or RGD3D_THREADS"
        if ((runner.cfg.get("randomness") or {}).get("deterministic")):
            return "the run is deterministic"
        if torch.cuda.is_available():
            return "CUDA trains"
        return None

    def before_train_iter(self, runner, batch_idx: int, data_batch=None) -> None:
        if self._search is not None:
            torch.set_num_threads(self._search.threads())
            self._start = time.perf_counter()

    def after_train_iter(self, runner, batch_idx: int, data_batch=None, outputs=None) -> None:
        if self._search is None:
            return
        line = self._search.record(time.perf_counter() - self._start)
        if line:
            print_log(f"AdaptiveThreadsHook: from iteration {runner.iter + 2}, {line}", logger="current",
                      level=logging.INFO)

    def after_train(self, runner) -> None:
        torch.set_num_threads(self._initial_threads)

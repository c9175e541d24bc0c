"""Device-synchronised timing of a detector: frames per second and time per stage (the authors' timing,
ref §29, without its bugs).

The authors' `timing.py` (ref §29) times `model(...)` per frame between two `cuda.synchronize` calls after
5 warm-up frames; it double-counts the last frame and cannot take `--samples` on the command line. Here:
every timed frame counts once, stage times come from a second, separate pass (the extra synchronisations
at stage boundaries never touch the fps figure), and CPU and CUDA share the code.
"""
import statistics
import time
from typing import Callable, Dict, List, Sequence

import torch
from torch import nn

# (stage, module attribute of RadarGaussianDet3D). 'backbone + neck' runs from the backbone's start to the
# head's start, so it includes the neck and the 1x1 projection; 'decoding + NMS' from the head's end to the
# end of the call.
STAGES = ("preprocess", "encoder", "splat", "backbone + neck", "head", "decoding + NMS")
_MODULES = (("preprocess", "data_preprocessor"), ("encoder", "pts_voxel_encoder"),
            ("splat", "pts_middle_encoder"), ("backbone", "pts_backbone"), ("head", "pts_bbox_head"))


def synchronize(device: torch.device) -> None:
    """Waits for the device's queued work (a no-op on CPU, whose ops run synchronously)."""
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def time_calls(fn: Callable[[object], object], inputs: Sequence, device: torch.device, warmup: int) -> List[float]:
    """Seconds per call of `fn(x)` for each x in `inputs`, after `warmup` untimed calls on inputs[0...].

    Each call is bracketed by device synchronisations, so queued kernels are counted in the call that
    launched them.
    """
    if not inputs:
        raise ValueError("time_calls needs at least one input")
    for i in range(warmup):
        fn(inputs[i % len(inputs)])
    times = []
    for x in inputs:
        synchronize(device)
        start = time.perf_counter()
        fn(x)
        synchronize(device)
        times.append(time.perf_counter() - start)
    return times


def fastest(fn: Callable[[], object], reps: int, device="cpu", warmup: bool = True) -> float:
    """The best wall time of `fn()` over `reps` calls, in seconds, each bracketed by device synchronisations.

    On a shared machine the fastest call is the least disturbed one. `warmup` makes one untimed call first.
    """
    if reps < 1:
        raise ValueError(f"reps must be >= 1, got {reps}")
    device = torch.device(device)
    if warmup:
        fn()
        synchronize(device)
    times = []
    for _ in range(reps):
        synchronize(device)
        start = time.perf_counter()
        fn()
        synchronize(device)
        times.append(time.perf_counter() - start)
    return min(times)


def median_cuda_seconds(fn: Callable[[], object], reps: int = 20) -> float:
    """The median of CUDA-event timings of `fn()` over `reps` calls after one warm-up call, in seconds."""
    fn()
    torch.cuda.synchronize()
    times = []
    for _ in range(reps):
        start, end = torch.cuda.Event(enable_timing=True), torch.cuda.Event(enable_timing=True)
        start.record()
        fn()
        end.record()
        end.synchronize()
        times.append(start.elapsed_time(end) / 1e3)
    return statistics.median(times)


def time_interleaved(fns: Sequence[Callable[[object], object]], inputs: Sequence[Sequence], device: torch.device,
                     warmup: int) -> List[List[float]]:
    """`time_calls` for several (function, inputs) pairs at once, alternating frame by frame.

    On a shared machine the load drifts; alternating makes every function meet the same drift, so their
    ratio stays fair. Returns one list of seconds per function.
    """
    if len(fns) != len(inputs) or any(not x for x in inputs):
        raise ValueError("time_interleaved needs one non-empty input list per function")
    for fn, xs in zip(fns, inputs):
        for i in range(warmup):
            fn(xs[i % len(xs)])
    times: List[List[float]] = [[] for _ in fns]
    for i in range(max(len(xs) for xs in inputs)):
        for k, (fn, xs) in enumerate(zip(fns, inputs)):
            if i < len(xs):
                synchronize(device)
                start = time.perf_counter()
                fn(xs[i])
                synchronize(device)
                times[k].append(time.perf_counter() - start)
    return times


class StageTimer:
    """Records synchronised timestamps at the boundaries of a detector's stages through forward hooks.

    Usage: `with StageTimer(model, device) as timer: for x in frames: timer.run(lambda: model.test_step(x))`,
    then `timer.mean_ms()`. Stages whose module is missing (e.g. no neck) are reported as 0.
    """

    def __init__(self, model: nn.Module, device: torch.device) -> None:
        self.model, self.device = model, device
        self._handles: list = []
        self._stamps: Dict[str, float] = {}
        self._sums = dict.fromkeys(STAGES, 0.0)
        self.frames = 0

    def _stamp(self, key: str) -> None:
        synchronize(self.device)
        self._stamps[key] = time.perf_counter()

    def __enter__(self) -> "StageTimer":
        for name, attr in _MODULES:
            module = getattr(self.model, attr, None)
            if module is None:
                continue
            self._handles.append(module.register_forward_pre_hook(
                lambda *_, n=name: self._stamp(n + ".start")))
            self._handles.append(module.register_forward_hook(lambda *_, n=name: self._stamp(n + ".end")))
        return self

    def __exit__(self, *exc) -> None:
        for handle in self._handles:
            handle.remove()
        self._handles.clear()

    def run(self, call: Callable[[], object]) -> None:
        """Runs one frame's call and adds its stage durations."""
        self._stamps.clear()
        self._stamp("call.start")
        call()
        self._stamp("call.end")
        s = self._stamps

        def span(a: str, b: str) -> float:
            return s[b] - s[a] if a in s and b in s else 0.0

        for stage, (a, b) in {"preprocess": ("preprocess.start", "preprocess.end"),
                              "encoder": ("encoder.start", "encoder.end"),
                              "splat": ("splat.start", "splat.end"),
                              "backbone + neck": ("backbone.start", "head.start"),
                              "head": ("head.start", "head.end"),
                              "decoding + NMS": ("head.end", "call.end")}.items():
            self._sums[stage] += span(a, b)
        self.frames += 1

    def mean_ms(self) -> Dict[str, float]:
        """Mean milliseconds per frame of every stage."""
        return {k: 1e3 * v / max(self.frames, 1) for k, v in self._sums.items()}

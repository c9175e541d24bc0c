"""How fast a detector's convolutions run: their FLOPs per frame and the time spent inside them.

At the paper's VoD size the detector is convolution-bound, so whether a faster mode (bf16, an exported
package) can reach a speed goal depends on the rate at which this machine computes convolutions. The FLOPs
come from `torch.utils.flop_counter` on an eager call (an exported package computes the same convolutions,
and its compiled code is opaque to the counter); the time from `torch.profiler`, which records the
convolution calls of eager models and AOTInductor packages alike.
"""
import time
from typing import Callable, Dict, Sequence

import torch
from torch.utils.flop_counter import FlopCounterMode


def is_convolution_event(name: str) -> bool:
    """Whether a profiler event is a convolution op (conv2d, conv_transpose2d, their aten and oneDNN layers)."""
    return name.startswith("aten::") and ("convolution" in name or name.startswith("aten::conv"))


def convolution_flops(fn: Callable[[object], object], x) -> int:
    """Floating-point operations (a multiply-add counts 2) in the convolutions of one call `fn(x)`."""
    counter = FlopCounterMode(display=False)
    with torch.no_grad(), counter:
        fn(x)
    return sum(count for op, count in counter.get_flop_counts()["Global"].items() if "convolution" in str(op))


def convolution_time(fn: Callable[[object], object], inputs: Sequence) -> Dict[str, float]:
    """Milliseconds per call inside convolutions and in all, profiling `fn(x)` for each x in `inputs` (CPU).

    Returns:
        dict(conv_ms, total_ms): means over the calls. conv_ms sums the profiler's self time of convolution
        events, so nested aten layers count once; total_ms is the wall time of the same profiled calls
        (compiled kernels of a package are not profiler events, so the share must come from wall time).
    """
    if not inputs:
        raise ValueError("convolution_time needs at least one input")
    with torch.no_grad(), torch.profiler.profile(activities=[torch.profiler.ProfilerActivity.CPU]) as prof:
        start = time.perf_counter()
        for x in inputs:
            fn(x)
        wall_s = time.perf_counter() - start
    conv_us = sum(e.self_cpu_time_total for e in prof.key_averages() if is_convolution_event(e.key))
    return dict(conv_ms=conv_us / 1e3 / len(inputs), total_ms=wall_s * 1e3 / len(inputs))


def convolution_rates(calls: Dict[str, tuple], flops_call: tuple) -> Dict[str, Dict[str, float]]:
    """Per mode: time in convolutions, their share of the frame and the rate they run at.

    Args:
        calls: {mode: (fn, inputs)}, each fn computing the same detector on its inputs.
        flops_call: (fn, x), an eager call whose convolutions are counted.

    Returns:
        {mode: dict(conv_ms, conv_share, conv_gflop, conv_gflops_per_s)} with conv_gflop per frame.
    """
    gflop = convolution_flops(*flops_call) / 1e9
    rates = {}
    for name, (fn, inputs) in calls.items():
        t = convolution_time(fn, inputs)
        rates[name] = dict(conv_ms=t["conv_ms"], conv_share=t["conv_ms"] / t["total_ms"], conv_gflop=gflop,
                           conv_gflops_per_s=gflop / (t["conv_ms"] / 1e3))
    return rates

"""Times the compiled CPU splat against the torch reference and the memory floor (zero-filling the output).

Frames: VoD-sized (320 x 320, N = 300 and 1,500 Gaussians per frame) and TJ4D-sized (496 x 432, N = 1,000),
C = 64, batch sizes 1 and 8. Everything is measured in this run, on this machine, so the ratios compare like
with like; each compiled figure is the best of several calls, the torch reference's of one. Usage:

    python dev/benchmark_splat.py [--json] [--device cpu|cuda] [--repeat-ref] [--batch-sizes 1,8] [--threads T]

With --json the last line is one JSON object: speedup_vs_torch_fwd, speedup_vs_torch_fwd_bwd (the worst
case over frames and batch sizes, i.e. the smallest), over_floor_fwd (the worst, i.e. the largest) and every row.
"""
import argparse
import json

import torch
from benchlib import CHANNELS, SPLAT_FRAMES, make_gaussians

from rgd3d_plugin.ops import bev_gaussian_splat
from rgd3d_plugin.profiling.timing import fastest


def bench_case(bev_range, shape, per_frame, batch_size, device, repeat_ref):
    means, scales, rotations, opacities, features, batch_idx = make_gaussians(bev_range, per_frame, batch_size,
                                                                              device=device)
    leaves = [t.clone().requires_grad_() for t in (means, scales, rotations, opacities, features)]
    cotangent = torch.randn(batch_size, CHANNELS, *shape, device=device)
    compiled = device  # the compiled backend of this device

    def forward(backend):
        with torch.no_grad():
            return bev_gaussian_splat(means, scales, rotations, opacities, features, batch_idx, batch_size,
                                      bev_range, shape, backend=backend, check_values=False)

    def forward_backward(backend):
        out = bev_gaussian_splat(*leaves, batch_idx, batch_size, bev_range, shape, backend=backend,
                                 check_values=False)
        return torch.autograd.grad(out, leaves, cotangent)

    # The reference has nothing to warm up and takes seconds at B = 8: one call each (two with --repeat-ref).
    ref_reps = 2 if repeat_ref else 1
    row = dict(
        floor_s=fastest(lambda: torch.zeros(batch_size, CHANNELS, *shape, device=device), 7, device),
        fwd_s=fastest(lambda: forward(compiled), 7, device),
        fwd_bwd_s=fastest(lambda: forward_backward(compiled), 5, device),
        torch_fwd_s=fastest(lambda: forward("torch"), ref_reps, device, warmup=False),
        torch_fwd_bwd_s=fastest(lambda: forward_backward("torch"), ref_reps, device, warmup=False),
    )
    # Floor and forward once more, interleaved, so that both see the same allocator and machine state.
    row["floor_s"] = min(row["floor_s"], fastest(lambda: torch.zeros(batch_size, CHANNELS, *shape, device=device),
                                                 7, device, warmup=False))
    row["fwd_s"] = min(row["fwd_s"], fastest(lambda: forward(compiled), 7, device, warmup=False))
    row.update(speedup_fwd=row["torch_fwd_s"] / row["fwd_s"], speedup_fwd_bwd=row["torch_fwd_bwd_s"] / row["fwd_bwd_s"],
               over_floor_fwd=row["fwd_s"] / row["floor_s"])
    return row


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    parser.add_argument("--device", default="cpu", choices=["cpu", "cuda"])
    parser.add_argument("--repeat-ref", action="store_true", help="time the torch reference twice (best of 2)")
    parser.add_argument("--batch-sizes", default="1,8", help="comma-separated batch sizes")
    parser.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's choice)")
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    rows = []
    header = (f"{'frame':<6} {'H x W':>9} {'N':>5} {'B':>2} | {'floor ms':>9} {'fwd ms':>8} {'fwd+bwd ms':>10} "
              f"{'torch fwd ms':>12} {'torch f+b ms':>12} | {'x fwd':>6} {'x f+b':>6} {'fwd/floor':>9}")
    print(f"device: {args.device}, torch {torch.__version__}, threads {torch.get_num_threads()}, C = {CHANNELS}")
    print(header)
    for name, bev_range, shape, per_frame in SPLAT_FRAMES:
        for batch_size in (int(b) for b in args.batch_sizes.split(",")):
            row = bench_case(bev_range, shape, per_frame, batch_size, args.device, args.repeat_ref)
            row.update(frame=name, height=shape[0], width=shape[1], n_per_frame=per_frame, batch_size=batch_size)
            rows.append(row)
            print(f"{name:<6} {shape[0]:>4}x{shape[1]:<4} {per_frame:>5} {batch_size:>2} | "
                  f"{row['floor_s'] * 1e3:9.2f} {row['fwd_s'] * 1e3:8.2f} {row['fwd_bwd_s'] * 1e3:10.2f} "
                  f"{row['torch_fwd_s'] * 1e3:12.1f} {row['torch_fwd_bwd_s'] * 1e3:12.1f} | "
                  f"{row['speedup_fwd']:6.1f} {row['speedup_fwd_bwd']:6.1f} {row['over_floor_fwd']:9.2f}", flush=True)
    summary = dict(device=args.device, torch=torch.__version__, threads=torch.get_num_threads(),
                   speedup_vs_torch_fwd=min(r["speedup_fwd"] for r in rows),
                   speedup_vs_torch_fwd_bwd=min(r["speedup_fwd_bwd"] for r in rows),
                   over_floor_fwd=max(r["over_floor_fwd"] for r in rows), rows=rows)
    print(f"worst case: forward {summary['speedup_vs_torch_fwd']:.1f}x the torch reference, forward+backward "
          f"{summary['speedup_vs_torch_fwd_bwd']:.1f}x, forward {summary['over_floor_fwd']:.2f}x the zero-fill floor")
    if args.json:
        print(json.dumps(summary))


if __name__ == "__main__":
    main()

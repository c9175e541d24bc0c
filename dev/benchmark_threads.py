"""Times one training step of the demo model (batch 4) under OpenMP thread settings, idle and with a busy core.

    python dev/benchmark_threads.py --data work_dirs/demo/data/synthetic_vod [--steps 10] [--no-load] [--json]

Each setting runs in a fresh process (OpenMP reads its variables when torch is imported), on the same
preloaded batches of the demo's training set. "loaded" starts one busy Python loop in its own session
(like another user's job) for the duration of the row. The "policy" rows use the project's policy
(rgd3d_plugin.runtime.threads): GOMP_SPINCOUNT=10000 with torch's thread count, and that plus the
thread count that `ThreadCountSearch` chooses step by step (what AdaptiveThreadsHook does in training;
the median leaves out its warm-up and probe steps). The table of docs/benchmarks.md comes from here.
"""
import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import time

REPO = pathlib.Path(__file__).resolve().parents[1]
CONFIG = REPO / "configs" / "demo" / "rgd3d_demo.py"
_OPENMP = ("OMP_NUM_THREADS", "OMP_WAIT_POLICY", "GOMP_SPINCOUNT", "RGD3D_THREADS")
SETTINGS = (  # name, environment, tune the thread count per step
    ("2 threads, default GNU OpenMP wait", dict(OMP_NUM_THREADS="2"), False),
    ("2 threads, GOMP_SPINCOUNT=10000", dict(OMP_NUM_THREADS="2", GOMP_SPINCOUNT="10000"), False),
    ("2 threads, OMP_WAIT_POLICY=PASSIVE", dict(OMP_NUM_THREADS="2", OMP_WAIT_POLICY="PASSIVE"), False),
    ("1 thread", dict(OMP_NUM_THREADS="1"), False),
    ("policy: GOMP_SPINCOUNT=10000 + adaptive thread count", dict(GOMP_SPINCOUNT="10000"), True),
)


def worker(data: str, steps: int, adaptive: bool) -> None:
    """One setting: prints one JSON line {threads: [...], seconds: [...]} for `steps` timed training steps."""
    import torch
    from mmengine.config import Config
    from mmengine.dataset import pseudo_collate
    from mmengine.optim import build_optim_wrapper
    from mmengine.registry import init_default_scope

    from rgd3d_plugin.engine.hooks.adaptive_threads_hook import ThreadCountSearch, thread_candidates
    from rgd3d_plugin.registry import DATASETS, MODELS

    cfg = Config.fromfile(str(CONFIG))
    init_default_scope("rgd3d_plugin")
    torch.manual_seed(0)
    model = MODELS.build(cfg.model)
    model.init_weights()
    model.train()
    optim_wrapper = build_optim_wrapper(model, cfg.optim_wrapper)
    dataset = DATASETS.build(dict(cfg.train_dataloader.dataset, data_root=data))
    batch_size = cfg.train_dataloader.batch_size
    batches = [pseudo_collate([dataset[(i * batch_size + j) % len(dataset)] for j in range(batch_size)])
               for i in range(min(steps, 8))]
    search = ThreadCountSearch(thread_candidates(torch.get_num_threads()), probe_iters=2, interval=steps,
                               warmup_iters=1) if adaptive and torch.get_num_threads() > 1 else None
    model.train_step(batches[0], optim_wrapper)  # one-time start-up costs
    threads, seconds = [], []
    for i in range(steps):
        if search is not None:
            torch.set_num_threads(search.threads())
        start = time.perf_counter()
        model.train_step(batches[i % len(batches)], optim_wrapper)
        seconds.append(time.perf_counter() - start)
        threads.append(torch.get_num_threads())
        if search is not None:
            search.record(seconds[-1])
    print(json.dumps(dict(threads=threads, seconds=seconds, probe_steps=0 if search is None else
                          1 + 2 * len(search.candidates))))


def run_setting(data: str, steps: int, env: dict, adaptive: bool, loaded: bool) -> dict:
    clean = {k: v for k, v in os.environ.items() if k not in _OPENMP}
    cmd = [sys.executable, __file__, "--worker", "--data", data, "--steps", str(steps)] + (["--adaptive"] * adaptive)
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"], start_new_session=True) if loaded else None
    try:
        out = subprocess.run(cmd, env=dict(clean, **env), capture_output=True, text=True, check=True)
    finally:
        if busy is not None:
            busy.kill()
            busy.wait()
    result = json.loads(out.stdout.strip().splitlines()[-1])
    kept = result["seconds"][result["probe_steps"]:] or result["seconds"]
    return dict(median_ms=1e3 * statistics.median(kept), threads=result["threads"][-1], seconds=result["seconds"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", required=True, help="a prepared synthetic VoD set (the demo's data/synthetic_vod)")
    parser.add_argument("--steps", type=int, default=10, help="timed training steps per setting")
    parser.add_argument("--no-load", action="store_true", help="only the idle column")
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--adaptive", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args.data, args.steps, args.adaptive)
        return
    rows = []
    print(f"{'setting':<55} {'idle ms':>9} {'loaded ms':>10}  (median of {args.steps} steps, batch 4)", flush=True)
    for name, env, adaptive in SETTINGS:
        row = dict(setting=name, idle=run_setting(args.data, args.steps, env, adaptive, loaded=False))
        if not args.no_load:
            row["loaded"] = run_setting(args.data, args.steps, env, adaptive, loaded=True)
        rows.append(row)
        loaded = f"{row['loaded']['median_ms']:10.0f}" if "loaded" in row else f"{'-':>10}"
        print(f"{name:<55} {row['idle']['median_ms']:9.0f} {loaded}", flush=True)
    if args.json:
        print(json.dumps(rows))


if __name__ == "__main__":
    main()

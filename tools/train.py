"""Train a detector from a config (mmdet3d's command line).

    python tools/train.py CONFIG [--work-dir DIR] [--resume [CKPT]] [--amp] [--cfg-options k=v ...]
                          [--launcher none|pytorch|slurm] [--seed S] [--deterministic]
                          [--allow-unsafe-checkpoints]

`--resume` (or `--resume auto`) continues from the newest complete checkpoint in the work dir; `--resume CKPT`
from that file. A run holds its work dir while it lives: a second run on the same dir ends at once with one
line naming the run that holds it; a full disk ends the run with one line naming the last complete checkpoint
(docs/reliability.md). Distributed: tools/dist_train.sh (torchrun) or tools/slurm_train.sh. The OpenMP thread
policy of rgd3d_plugin.runtime.threads applies (docs/benchmarks.md).
"""
import argparse
import os.path as osp

import torch
from mmengine.config import Config

from rgd3d_plugin.cli.errors import run_tool
from rgd3d_plugin.cli.tool_args import (
    add_run_arguments,
    build_runner,
    hold_run_work_dir,
    load_run_config,
    parse_run_arguments,
)
from rgd3d_plugin.engine.runner.checkpoint_files import find_resumable_checkpoint
from rgd3d_plugin.engine.runner.cpu_distributed import shutdown_process_group
from rgd3d_plugin.runtime.output_record import declare_outputs
from rgd3d_plugin.runtime.threads import apply_thread_policy


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description="Train a 3D detector (rgd3d_plugin)")
    parser.add_argument("config", help="train config file path")
    parser.add_argument("--resume", nargs="?", const="auto", default=None, metavar="CKPT",
                        help="resume from CKPT, or from the newest checkpoint in the work dir if no path")
    parser.add_argument("--amp", action="store_true", help="mixed-precision training (needs a GPU)")
    parser.add_argument("--seed", type=int, default=None, help="random seed (overrides randomness.seed)")
    parser.add_argument("--deterministic", action="store_true",
                        help="deterministic algorithms (with a seed: bit-identical CPU runs)")
    add_run_arguments(parser, "train_cfg.max_epochs=2")
    return parse_run_arguments(parser, argv)


def build_config(args: argparse.Namespace) -> Config:
    """The config file with the command line applied (mmdet3d's precedence: CLI > file > defaults)."""
    cfg = load_run_config(args)
    if args.amp:
        if not torch.cuda.is_available():
            raise RuntimeError("--amp needs a CUDA GPU (mmengine's AmpOptimWrapper); train without --amp on CPU")
        cfg.optim_wrapper.type = "AmpOptimWrapper"
        cfg.optim_wrapper.setdefault("loss_scale", "dynamic")
    if args.resume == "auto":
        cfg.resume, cfg.load_from = True, None
    elif args.resume is not None:
        if not osp.isfile(args.resume):
            raise FileNotFoundError(f"--resume: checkpoint {args.resume} does not exist")
        cfg.resume, cfg.load_from = True, args.resume
    randomness = {"seed": None, **(cfg.get("randomness") or {})}
    if args.seed is not None:
        randomness["seed"] = args.seed
    if args.deterministic:
        randomness["deterministic"] = True
        if randomness.get("seed") is None:
            randomness["seed"] = 0  # determinism without a fixed seed would mean nothing
    cfg.randomness = randomness
    return cfg


def last_complete_checkpoint(work_dir: str):
    """What `--resume auto` would continue from, as a sentence (None when the work dir holds no checkpoint)."""
    found = find_resumable_checkpoint(work_dir)
    return f"the last complete checkpoint is {found}" if found else None


def main(argv=None) -> None:
    cfg = build_config(parse_args(argv))
    declare_outputs(cfg.work_dir, "rerun the same command with --resume auto",
                    saved_last=lambda: last_complete_checkpoint(cfg.work_dir))
    with hold_run_work_dir(cfg):
        build_runner(cfg).train()
        shutdown_process_group()  # every rank done, then an orderly teardown (no abort at exit)


if __name__ == "__main__":
    apply_thread_policy()
    run_tool(main)

"""Evaluate a checkpoint on a config's test set (mmdet3d's command line).

    python tools/test.py CONFIG CHECKPOINT [--work-dir DIR] [--out DIR] [--show-dir DIR] [--score-thr T]
                         [--cfg-options k=v ...] [--launcher none|pytorch|slurm] [--allow-unsafe-checkpoints]
                         [--allow-partial-checkpoint]

`--out DIR` writes DIR/metrics.json (the evaluator's output dict) and DIR/kitti/<frame>.txt (the KITTI
result files the evaluator scored); `--show-dir DIR` writes DIR/<frame>_bev.png. With a launcher, every
rank evaluates its share and the metric collects the results on rank 0. The checkpoint is loaded with
`weights_only=True` and mmengine's and numpy's types only (docs/reliability.md, "Security"), and strictly: its
weights must fill the model exactly, or nothing is evaluated (`--allow-partial-checkpoint` accepts a partial
fit, with a warning). The run holds its work dir while it lives, as training does.
"""
import argparse
import json
import logging
import numbers
import os
import os.path as osp

from mmengine.config import Config
from mmengine.dist import is_main_process
from mmengine.logging import print_log

from rgd3d_plugin.cli.errors import run_tool
from rgd3d_plugin.cli.tool_args import (
    add_partial_checkpoint_argument,
    add_run_arguments,
    build_runner,
    hold_run_work_dir,
    load_run_config,
    parse_run_arguments,
)
from rgd3d_plugin.engine.runner.cpu_distributed import shutdown_process_group
from rgd3d_plugin.evaluation.metrics_table import format_metric_tables
from rgd3d_plugin.runtime.atomic_write import atomic_write
from rgd3d_plugin.runtime.checkpoint_fit import check_checkpoint_fits
from rgd3d_plugin.runtime.output_record import declare_outputs
from rgd3d_plugin.runtime.threads import apply_thread_policy


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description="Test (evaluate) a 3D detector (rgd3d_plugin)")
    parser.add_argument("config", help="test config file path")
    parser.add_argument("checkpoint", help="checkpoint file")
    parser.add_argument("--out", help="folder for metrics.json and KITTI result files (kitti/<frame>.txt)")
    parser.add_argument("--show-dir", help="folder for BEV pictures of every test frame")
    parser.add_argument("--score-thr", type=float, default=0.1, help="lowest score drawn in pictures")
    add_run_arguments(parser, "test_dataloader.dataset.data_root=DIR")
    add_partial_checkpoint_argument(parser)
    return parse_run_arguments(parser, argv)


def route_kitti_results(cfg: Config, result_dir: str) -> None:
    """Asks the test evaluator (VoDMetric / TJ4DMetric: `result_dir`) to write the KITTI files it scores."""
    from rgd3d_plugin.registry import METRICS

    evaluator = cfg.get("test_evaluator")
    metric_cls = METRICS.get(evaluator.get("type")) if isinstance(evaluator, dict) else None
    if not getattr(metric_cls, "WRITES_KITTI_RESULT_FILES", False):
        print_log(f"--out: test_evaluator {evaluator} writes no KITTI result files (no result_dir); only "
                  "metrics.json is written", logger="current", level=logging.WARNING)
        return
    evaluator["result_dir"] = result_dir


def build_config(args: argparse.Namespace) -> Config:
    cfg = load_run_config(args)
    if not osp.isfile(args.checkpoint):
        raise FileNotFoundError(f"checkpoint {args.checkpoint} does not exist")
    cfg.load_from = args.checkpoint
    cfg.resume = False
    if args.out:
        route_kitti_results(cfg, osp.join(args.out, "kitti"))
    if args.show_dir:
        hook = dict(type="PredictionPictureHook", show_dir=args.show_dir,
                    point_cloud_range=cfg.get("point_cloud_range"), score_thr=args.score_thr)
        cfg.custom_hooks = list(cfg.get("custom_hooks") or []) + [hook]
    return cfg


def write_metrics(out_dir: str, metrics: dict) -> None:
    """`out_dir/metrics.json`, written whole or not at all."""
    os.makedirs(out_dir, exist_ok=True)
    values = {k: float(v) if isinstance(v, numbers.Real) else v for k, v in metrics.items()}
    atomic_write(osp.join(out_dir, "metrics.json"), json.dumps(values, indent=1, sort_keys=True))


def main(argv=None) -> dict:
    args = parse_args(argv)
    cfg = build_config(args)
    declare_outputs(args.out or cfg.work_dir)
    with hold_run_work_dir(cfg):
        runner = build_runner(cfg)
        check_checkpoint_fits(runner.model, args.checkpoint, args.allow_partial_checkpoint)  # before any result
        metrics = runner.test()
        if is_main_process():
            print(format_metric_tables(metrics))
            if args.out:
                write_metrics(args.out, metrics)
        shutdown_process_group()  # every rank done, then an orderly teardown (no abort at exit)
    return metrics


if __name__ == "__main__":
    apply_thread_policy()
    run_tool(main)

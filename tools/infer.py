"""Detect objects in your own radar frames with a trained checkpoint (mmdet3d's demo/pcd_demo.py), or with an
exported model.

    python tools/infer.py CONFIG CHECKPOINT INPUT [INPUT ...] --out-dir DIR [--calib FILE|DIR]
                          [--image-shape H W] [--score-thr S] [--device cpu|cuda] [--show]
                          [--precision fp32|bf16] [--pcd-fields NAME ...] [--batch-size B] [--cfg-options k=v ...]
                          [--allow-unsafe-checkpoints] [--allow-partial-checkpoint]
    python tools/infer.py MODEL INPUT [INPUT ...] --out-dir DIR [--calib FILE|DIR] [--image-shape H W]
                          [--score-thr S] [--device cpu|cuda] [--show] [--pcd-fields NAME ...]

MODEL: an exported model of tools/export.py (a `.pt2` package or an OpenVINO folder), with no config or
checkpoint; it writes the same files.

INPUT: point files (`.bin` float32 rows of the config's point columns, `.npy` [N, D] arrays, `.pcd` ASCII or
binary) or folders of them. Writes per frame DIR/<id>.json (boxes in the radar frame, scores, labels, class
names, config and checkpoint), with --calib DIR/kitti/<id>.txt (KITTI label lines in the camera frame, with
scores; --calib is one file for every frame or a folder of <id>.txt), with --show DIR/<id>_bev.png.
docs/inference.md describes the formats.
"""
import argparse
import os

from mmengine.config import DictAction

from rgd3d_plugin.apis import RadarDet3DInferencer
from rgd3d_plugin.apis.exported_inferencer import ExportedInferencer
from rgd3d_plugin.cli.errors import run_tool
from rgd3d_plugin.cli.tool_args import (
    add_partial_checkpoint_argument,
    add_unsafe_checkpoint_argument,
    apply_unsafe_checkpoint_argument,
)
from rgd3d_plugin.precision import PRECISIONS, model_precision
from rgd3d_plugin.runtime.checkpoint_fit import check_checkpoint_fits
from rgd3d_plugin.runtime.threads import apply_thread_policy


def is_exported_model(path: str) -> bool:
    """A `.pt2` package or a folder (an exported OpenVINO model; its loader says what a wrong folder lacks)."""
    return path.endswith(".pt2") or os.path.isdir(path)


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description="Detect objects in radar point files with a trained checkpoint "
                                                 "(CONFIG CHECKPOINT INPUT...) or an exported model (MODEL INPUT...)")
    parser.add_argument("items", nargs="+", metavar="CONFIG CHECKPOINT | MODEL, INPUT",
                        help="a config and its checkpoint, or an exported model (.pt2 or OpenVINO folder); then the "
                             "point files (.bin, .npy, .pcd) or folders")
    parser.add_argument("--out-dir", required=True, help="where <id>.json, kitti/<id>.txt and pictures go")
    parser.add_argument("--calib", help="a KITTI calibration file, or a folder of <id>.txt: crops the points to the "
                                        "camera's view and writes KITTI label files")
    parser.add_argument("--image-shape", nargs=2, type=int, metavar=("H", "W"),
                        help="camera image size for the crop (default: the dataset's camera)")
    parser.add_argument("--score-thr", type=float, default=0.0, help="lowest score written and drawn")
    parser.add_argument("--device", default="cpu", help="cpu, cuda or cuda:N")
    parser.add_argument("--show", action="store_true", help="also draw <id>_bev.png")
    parser.add_argument("--precision", choices=PRECISIONS, default=None,
                        help="bf16: the convolutions in bf16 (fp32 where the device lacks it); default fp32")
    parser.add_argument("--pcd-fields", nargs="+", metavar="NAME",
                        help="PCD field names of the config's point columns, in order")
    parser.add_argument("--batch-size", type=int, default=None, help="frames per forward pass (default 1)")
    parser.add_argument("--cfg-options", nargs="+", action=DictAction, default=None, help="override config entries")
    add_unsafe_checkpoint_argument(parser)
    add_partial_checkpoint_argument(parser)
    args = parser.parse_args(argv)
    apply_unsafe_checkpoint_argument(args)
    args.model = args.config = args.checkpoint = None
    if is_exported_model(args.items[0]):
        args.model, args.inputs = args.items[0], args.items[1:]
        given = [flag for flag, value in (("--precision", args.precision), ("--batch-size", args.batch_size),
                                          ("--cfg-options", args.cfg_options)) if value is not None]
        if given:
            parser.error(f"{', '.join(given)}: an exported model is run as it was exported (no config)")
    else:
        if len(args.items) < 2:
            parser.error("give CONFIG CHECKPOINT INPUT... or MODEL INPUT... (MODEL: a .pt2 package or an exported "
                         "OpenVINO folder)")
        args.config, args.checkpoint, args.inputs = args.items[0], args.items[1], args.items[2:]
        for path, what in ((args.config, "config"), (args.checkpoint, "checkpoint")):
            if not os.path.isfile(path):
                parser.error(f"{what} {path} does not exist")
    if not args.inputs:
        parser.error("no INPUT given (point files or folders)")
    args.precision = args.precision or "fp32"
    args.batch_size = 1 if args.batch_size is None else args.batch_size
    args.cfg_options = args.cfg_options or {}
    if args.batch_size < 1:
        parser.error(f"--batch-size must be >= 1, got {args.batch_size}")
    return args


def infer_exported(args) -> dict:
    """MODEL INPUT...: the exported model on every input."""
    inferencer = ExportedInferencer(args.model, device=args.device, calib=args.calib, image_shape=args.image_shape,
                                    pcd_fields=args.pcd_fields)
    results = inferencer(args.inputs, out_dir=args.out_dir, score_thr=args.score_thr, draw_bev=args.show)
    frames = results["predictions"]
    boxes = sum(len(frame["bboxes_3d"]) for frame in frames)
    print(f"\n{len(frames)} frame(s), {boxes} box(es) with score >= {args.score_thr} "
          f"({inferencer.facts['precision']}, {args.model}): {os.path.abspath(args.out_dir)}")
    return results


def main(argv=None) -> dict:
    args = parse_args(argv)
    if args.model is not None:
        return infer_exported(args)
    inferencer = RadarDet3DInferencer(args.config, args.checkpoint, device=args.device, precision=args.precision,
                                      calib=args.calib, image_shape=args.image_shape, pcd_fields=args.pcd_fields,
                                      cfg_options=args.cfg_options)
    check_checkpoint_fits(inferencer.model, args.checkpoint, args.allow_partial_checkpoint)  # before any result
    results = inferencer(args.inputs, batch_size=args.batch_size, out_dir=args.out_dir, score_thr=args.score_thr,
                         draw_bev=args.show)
    frames = results["predictions"]
    boxes = sum(len(frame["bboxes_3d"]) for frame in frames)
    print(f"\n{len(frames)} frame(s), {boxes} box(es) with score >= {args.score_thr} "
          f"({model_precision(inferencer.model)}): {os.path.abspath(args.out_dir)}")
    return results


if __name__ == "__main__":
    apply_thread_policy()
    run_tool(main)

"""Detect objects in your own radar frames with a trained checkpoint (mmdet3d's demo/pcd_demo.py).

    python tools/infer.py CONFIG CHECKPOINT INPUT [INPUT ...] --out-dir DIR [--calib FILE|DIR]
                          [--image-shape H W] [--score-thr S] [--device cpu|cuda] [--show]
                          [--precision fp32|bf16] [--pcd-fields NAME ...] [--batch-size B] [--cfg-options k=v ...]
                          [--allow-unsafe-checkpoints]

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
from rgd3d_plugin.cli.errors import run_tool
from rgd3d_plugin.cli.tool_args import add_unsafe_checkpoint_argument, apply_unsafe_checkpoint_argument
from rgd3d_plugin.precision import PRECISIONS, model_precision
from rgd3d_plugin.runtime.threads import apply_thread_policy


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description="Detect objects in radar point files with a trained checkpoint")
    parser.add_argument("config")
    parser.add_argument("checkpoint")
    parser.add_argument("inputs", nargs="+", metavar="INPUT", help="point files (.bin, .npy, .pcd) or folders")
    parser.add_argument("--out-dir", required=True, help="where <id>.json, kitti/<id>.txt and pictures go")
    parser.add_argument("--calib", help="a KITTI calibration file, or a folder of <id>.txt: crops the points to the "
                                        "camera's view and writes KITTI label files")
    parser.add_argument("--image-shape", nargs=2, type=int, metavar=("H", "W"),
                        help="camera image size for the crop (default: the dataset's camera)")
    parser.add_argument("--score-thr", type=float, default=0.0, help="lowest score written and drawn")
    parser.add_argument("--device", default="cpu", help="cpu, cuda or cuda:N")
    parser.add_argument("--show", action="store_true", help="also draw <id>_bev.png")
    parser.add_argument("--precision", choices=PRECISIONS, default="fp32",
                        help="bf16: the convolutions in bf16 (fp32 where the device lacks it)")
    parser.add_argument("--pcd-fields", nargs="+", metavar="NAME",
                        help="PCD field names of the config's point columns, in order")
    parser.add_argument("--batch-size", type=int, default=1, help="frames per forward pass")
    parser.add_argument("--cfg-options", nargs="+", action=DictAction, default={}, help="override config entries")
    add_unsafe_checkpoint_argument(parser)
    args = parser.parse_args(argv)
    apply_unsafe_checkpoint_argument(args)
    for path, what in ((args.config, "config"), (args.checkpoint, "checkpoint")):
        if not os.path.isfile(path):
            parser.error(f"{what} {path} does not exist")
    if args.batch_size < 1:
        parser.error(f"--batch-size must be >= 1, got {args.batch_size}")
    return args


def main(argv=None) -> dict:
    args = parse_args(argv)
    inferencer = RadarDet3DInferencer(args.config, args.checkpoint, device=args.device, precision=args.precision,
                                      calib=args.calib, image_shape=args.image_shape, pcd_fields=args.pcd_fields,
                                      cfg_options=args.cfg_options)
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

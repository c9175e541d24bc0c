"""Export a trained detector as a deployable AOTInductor package (`.pt2`) or OpenVINO folder, then check it
against eager.

    python tools/export.py CONFIG [CHECKPOINT] --out model.pt2 [--precision fp32|bf16] [--device cpu|cuda]
                           [--example FRAME] [--cfg-options k=v ...] [--allow-unsafe-checkpoints]
                           [--allow-partial-checkpoint]
    python tools/export.py CONFIG [CHECKPOINT] --backend openvino --out DIR [--precision fp32|bf16|int8]
                           [--calib-frames N] [--example FRAME] [--cfg-options k=v ...]

The package maps one frame's raw points (float32 [N, D]: the config's point columns, radar frame, as in the
dataset's .bin files; not normalised, not range-filtered) to boxes [K, 7], scores [K] and labels [K]; it
runs the config's test pipeline itself (non-finite rows dropped, normalisation, duplicate merging where the
config has it, the range filter) but no camera field-of-view crop. Load it with `rgd3d_plugin.deploy.load`
(torch and the op library only) or from C++ (examples/cpp_inference). After compiling, the package runs on
the example frame (FRAME: a point file; default: synthetic points) and its boxes are compared with eager
`inference_detector`. Without CHECKPOINT the weights are random (for timing).

`--backend openvino` writes DIR: the whole detector as OpenVINO models with the compiled ops as extension ops
(the same contract; `rgd3d_plugin.deploy.load(DIR)` runs it with numpy and `openvino` only, no torch). int8
quantizes the dense network with NNCF on N frames of the config's train split (default 64), keeping in float
the convolutions whose quantization costs accuracy (measured; written in DIR/rgd3d_model.json). bf16 there is
the CPU plugin's, where the CPU has it. docs/inference.md has the details.
"""
import argparse
import json
import os
import time

import numpy as np
import torch
from mmengine.config import DictAction

from rgd3d_plugin.apis import init_detector
from rgd3d_plugin.apis.calibration import calibration_frames
from rgd3d_plugin.apis.inference import predict_frame
from rgd3d_plugin.apis.pipeline import FramePipeline, dataset_type
from rgd3d_plugin.apis.results import kitti_limit_range
from rgd3d_plugin.cli.errors import run_tool
from rgd3d_plugin.cli.tool_args import (
    add_partial_checkpoint_argument,
    add_unsafe_checkpoint_argument,
    apply_unsafe_checkpoint_argument,
)
from rgd3d_plugin.deploy import load
from rgd3d_plugin.deploy.export import example_points, export_detector
from rgd3d_plugin.deploy.int8 import import_nncf
from rgd3d_plugin.deploy.openvino.runner import import_openvino
from rgd3d_plugin.deploy.openvino_export import OPENVINO_PRECISIONS, export_openvino
from rgd3d_plugin.deploy.preprocess import PointPreprocess
from rgd3d_plugin.precision import PRECISIONS, model_precision
from rgd3d_plugin.runtime.checkpoint_fit import check_checkpoint_fits
from rgd3d_plugin.runtime.threads import apply_thread_policy

BACKENDS = ("pt2", "openvino")


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description="Export a 3D detector as an AOTInductor package or an OpenVINO "
                                                 "folder")
    parser.add_argument("config")
    parser.add_argument("checkpoint", nargs="?", help="weights (random initialisation if omitted: for timing)")
    parser.add_argument("--out", required=True, help="the package file, ending in .pt2 (openvino: a folder)")
    parser.add_argument("--backend", choices=BACKENDS, default="pt2", help="pt2 (AOTInductor) or openvino")
    parser.add_argument("--precision", choices=OPENVINO_PRECISIONS, default="fp32",
                        help="bf16: the convolutions in bf16 (fp32 where the device lacks it); int8: openvino only")
    parser.add_argument("--calib-frames", type=int, default=64,
                        help="int8: the number of train-split frames to calibrate with (default 64)")
    parser.add_argument("--device", default="cpu", help="the device the package runs on (cpu, cuda)")
    parser.add_argument("--example", help="a point file to trace with and to check the package on")
    parser.add_argument("--cfg-options", nargs="+", action=DictAction, default={}, help="override config entries")
    add_unsafe_checkpoint_argument(parser)
    add_partial_checkpoint_argument(parser)
    args = parser.parse_args(argv)
    apply_unsafe_checkpoint_argument(args)
    for path, what in ((args.config, "config"), (args.checkpoint, "checkpoint")):
        if path is not None and not os.path.isfile(path):
            parser.error(f"{what} {path} does not exist")
    if args.backend == "pt2":
        if not args.out.endswith(".pt2"):
            parser.error(f"--out must end in .pt2, got {args.out}")
        if args.precision not in PRECISIONS:
            parser.error(f"--precision {args.precision} needs --backend openvino (a .pt2 package is one of "
                         f"{', '.join(PRECISIONS)})")
    else:
        if args.out.endswith(".pt2") or os.path.isfile(args.out):
            parser.error(f"--backend openvino writes a folder; --out {args.out} is a file name")
        if args.device != "cpu":
            parser.error(f"--backend openvino runs on the CPU, not on --device {args.device}")
        if args.calib_frames < 1:
            parser.error(f"--calib-frames must be >= 1, got {args.calib_frames}")
        try:  # fails now, with the install command, rather than after loading the model
            import_openvino()
            if args.precision == "int8":
                import_nncf()
        except ImportError as err:
            parser.error(str(err))
    return args


def canonical_order(boxes: torch.Tensor, scores: torch.Tensor, labels: torch.Tensor):
    """The predictions sorted by (label, score descending, x, y): candidates of equal score (frequent in bf16)
    come out of top-k in an order that depends on the kernels, not on the model."""
    order = np.lexsort((boxes[:, 1].numpy(), boxes[:, 0].numpy(), -scores.numpy(), labels.numpy()))
    return boxes[order], scores[order], labels[order]


def compare(package_out, eager_sample) -> dict:
    """Box count and the largest differences between the package's and eager's predictions."""
    inst = eager_sample.pred_instances_3d
    boxes, scores, labels = canonical_order(*(t.detach().cpu() for t in package_out))
    ref_boxes, ref_scores, ref_labels = canonical_order(inst.bboxes_3d.cpu(), inst.scores_3d.cpu(),
                                                        inst.labels_3d.cpu())
    result = dict(package_boxes=len(boxes), eager_boxes=len(ref_boxes))
    if len(boxes) == len(ref_boxes) and len(boxes):
        result.update(max_centre_m=float((boxes[:, :3] - ref_boxes[:, :3]).abs().max()),
                      max_size_m=float((boxes[:, 3:6] - ref_boxes[:, 3:6]).abs().max()),
                      max_yaw_rad=float((boxes[:, 6] - ref_boxes[:, 6]).abs().max()),
                      max_score=float((scores - ref_scores).abs().max()),
                      labels_equal=bool(torch.equal(labels, ref_labels)))
    return result


def export_to_openvino(args) -> dict:
    """`--backend openvino`: the folder, then the check of its boxes against eager on the example frame."""
    model = init_detector(args.config, args.checkpoint, "cpu", args.cfg_options, "fp32")
    if args.checkpoint:
        check_checkpoint_fits(model, args.checkpoint, args.allow_partial_checkpoint)
    pipeline = FramePipeline(model.cfg, note_no_calib=False)
    preprocess = PointPreprocess.from_transforms(pipeline.transforms)
    example = torch.from_numpy(pipeline.raw_points(args.example, args.example)) if args.example \
        else example_points(preprocess)
    start = time.perf_counter()
    frames = calibration_frames(model.cfg, args.calib_frames) if args.precision == "int8" else None
    extra = dict(config=os.path.abspath(args.config),
                 checkpoint=os.path.abspath(args.checkpoint) if args.checkpoint else "none",
                 dataset_type=dataset_type(model.cfg), kitti_limit_range=kitti_limit_range(model.cfg))
    manifest = export_openvino(model, preprocess, args.out, model.dataset_meta["classes"], args.precision, frames,
                               example, pipeline.names, extra)
    seconds = time.perf_counter() - start
    runner = load(args.out)
    with torch.no_grad():
        got = tuple(torch.from_numpy(t) for t in runner(example.numpy()))
        check = compare(got, predict_frame(model, pipeline(example)))
    print(f"wrote {args.out} (OpenVINO {manifest['openvino_version']}, {args.precision}) in {seconds:.0f} s: raw "
          f"points [N, {runner.point_dim}] ({', '.join(pipeline.names)}) -> boxes, scores, labels; in-graph "
          f"preprocessing: {preprocess.describe()}")
    if args.precision == "int8":
        report = manifest["int8"]
        print(f"int8: {report['calibration_frames']} calibration frames; kept in float: "
              f"{report['float_convolutions'] or 'none'} ({report['rule']})")
    if runner.note:
        print(runner.note)
    print(f"check on the example frame ({len(example)} points): {check}")
    if args.precision == "int8":
        print("(int8 changes the scores a little, so the example frame's candidates can come out in another order "
              "or swap with a neighbour; its accuracy check is the AP route of docs/inference.md)")
    return dict(check, seconds=seconds, path=args.out)


def main(argv=None) -> dict:
    args = parse_args(argv)
    if args.backend == "openvino":
        return export_to_openvino(args)
    model = init_detector(args.config, args.checkpoint, args.device, args.cfg_options, args.precision)
    if args.checkpoint:
        check_checkpoint_fits(model, args.checkpoint, args.allow_partial_checkpoint)  # before writing the package
    pipeline = FramePipeline(model.cfg, note_no_calib=False)  # the package does not crop either
    preprocess = PointPreprocess.from_transforms(pipeline.transforms)
    example = torch.from_numpy(pipeline.raw_points(args.example, args.example)) if args.example \
        else example_points(preprocess)
    start = time.perf_counter()
    export_detector(model, preprocess, args.out, model.dataset_meta["classes"], example=example,
                    feature_names=pipeline.names,
                    extra_metadata=dict(config=os.path.abspath(args.config),
                                        checkpoint=os.path.abspath(args.checkpoint) if args.checkpoint else "none",
                                        dataset_type=dataset_type(model.cfg) or "",
                                        kitti_limit_range=json.dumps(kitti_limit_range(model.cfg))))
    seconds = time.perf_counter() - start
    runner = load(args.out, torch.device(args.device))
    with torch.no_grad():
        check = compare(runner(example.to(args.device)), predict_frame(model, pipeline(example)))
    print(f"wrote {args.out} ({os.path.getsize(args.out) / 2**20:.1f} MiB, {model_precision(model)}) "
          f"in {seconds:.0f} s: raw points [N, {runner.point_dim}] ({', '.join(pipeline.names)}) -> boxes, "
          f"scores, labels; in-graph preprocessing: {preprocess.describe()}")
    print(f"check on the example frame ({len(example)} points): {check}")
    if args.checkpoint is None:
        print("(random weights: their scores are nearly equal everywhere, so float rounding changes which candidates "
              "are kept; compare with a trained checkpoint)")
    return dict(check, seconds=seconds, path=args.out)


if __name__ == "__main__":
    apply_thread_policy()
    run_tool(main)

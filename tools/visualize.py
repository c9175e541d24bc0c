"""Pictures of a trained detector on a config's test frames.

    python tools/visualize.py CONFIG CHECKPOINT --out-dir DIR [--frames ID ...] [--max-frames 3]
                              [--score-thr 0.3] [--image-dir DIR] [--pillar-config CFG [--pillar-checkpoint CKPT]]
                              [--cfg-options k=v ...] [--device cpu|cuda] [--allow-unsafe-checkpoints]
                              [--allow-partial-checkpoint]

Writes, per frame: DIR/<id>_bev.png (points, ground truth in green, predictions in red, the ego position:
the paper's Fig. 4); with --image-dir, DIR/<id>_camera.png (the boxes projected on <image-dir>/<id>.jpg or
.png); with --pillar-config, DIR/<id>_features.png (the BEV map of the pillar encoder beside the splatted
PGE map for the same frame: the paper's Fig. 5). A checkpoint whose weights do not fill its model exactly is
an error before any picture is drawn (`--allow-partial-checkpoint` accepts it, with a warning).
"""
import argparse
import os
import os.path as osp

import torch
from mmengine.config import DictAction
from mmengine.dataset import pseudo_collate

from rgd3d_plugin.apis.model_building import build_detector, build_test_dataset, load_config
from rgd3d_plugin.cli.errors import run_tool
from rgd3d_plugin.cli.tool_args import (
    add_partial_checkpoint_argument,
    add_unsafe_checkpoint_argument,
    apply_unsafe_checkpoint_argument,
)
from rgd3d_plugin.engine.hooks.prediction_picture_hook import gt_boxes_of
from rgd3d_plugin.runtime.checkpoint_fit import check_checkpoint_fits
from rgd3d_plugin.runtime.output_record import declare_outputs
from rgd3d_plugin.runtime.threads import apply_thread_policy
from rgd3d_plugin.visualization import save_bev, save_camera_boxes, save_feature_maps


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description="BEV, camera and feature-map pictures of a 3D detector")
    parser.add_argument("config")
    parser.add_argument("checkpoint")
    parser.add_argument("--out-dir", required=True)
    parser.add_argument("--frames", nargs="+", help="frame ids (default: the first --max-frames)")
    parser.add_argument("--max-frames", type=int, default=3)
    parser.add_argument("--score-thr", type=float, default=0.3)
    parser.add_argument("--image-dir", help="camera images <id>.jpg / <id>.png for the projected boxes")
    parser.add_argument("--pillar-config", help="a pillar-encoder config for the feature-map comparison")
    parser.add_argument("--pillar-checkpoint", help="its weights (random initialisation if omitted)")
    parser.add_argument("--cfg-options", nargs="+", action=DictAction, default={},
                        help="override entries of both configs, e.g. test_dataloader.dataset.data_root=DIR")
    parser.add_argument("--device", default="cpu")
    add_unsafe_checkpoint_argument(parser)
    add_partial_checkpoint_argument(parser)
    args = parser.parse_args(argv)
    apply_unsafe_checkpoint_argument(args)
    return args


def select_frames(dataset, frames, max_frames: int):
    """Dataset indices of the requested frame ids (ValueError naming the missing ones), or the first ones."""
    ids = [str(dataset.get_data_info(i)["sample_idx"]) for i in range(len(dataset))]
    if not frames:
        return list(range(min(max_frames, len(ids))))
    missing = [f for f in frames if f not in ids]
    if missing:
        raise ValueError(f"--frames: {missing} are not in the test set ({len(ids)} frames, e.g. {ids[:3]})")
    return [ids.index(f) for f in frames]


class BEVMapCatcher:
    """Keeps the output of a detector's BEV scatter (`pts_middle_encoder`) during a forward pass."""

    def __init__(self, model) -> None:
        self.map = None
        self._handle = model.pts_middle_encoder.register_forward_hook(self._keep)

    def _keep(self, module, args, output) -> None:
        self.map = output.detach()

    def remove(self) -> None:
        self._handle.remove()


def find_image(image_dir, frame: str):
    for ext in (".jpg", ".png", ".jpeg"):
        path = osp.join(image_dir, frame + ext)
        if osp.isfile(path):
            return path
    return None


@torch.no_grad()
def main(argv=None) -> list:
    args = parse_args(argv)
    device = torch.device(args.device)
    cfg = load_config(args.config, args.cfg_options)
    model = build_detector(cfg, args.checkpoint, device)
    check_checkpoint_fits(model, args.checkpoint, args.allow_partial_checkpoint)
    dataset = build_test_dataset(cfg)
    catcher = BEVMapCatcher(model)
    pillar = None
    if args.pillar_config:
        pillar = build_detector(load_config(args.pillar_config, args.cfg_options), args.pillar_checkpoint, device)
        if args.pillar_checkpoint:
            check_checkpoint_fits(pillar, args.pillar_checkpoint, args.allow_partial_checkpoint)
        pillar_catcher = BEVMapCatcher(pillar)
    declare_outputs(args.out_dir)
    os.makedirs(args.out_dir, exist_ok=True)
    pc_range = cfg.get("point_cloud_range")
    written = []
    for index in select_frames(dataset, args.frames, args.max_frames):
        batch = pseudo_collate([dataset[index]])
        sample = model.test_step(batch)[0]
        frame, pred = str(sample.metainfo["sample_idx"]), sample.pred_instances_3d
        keep = pred.scores_3d >= args.score_thr
        gt = gt_boxes_of(sample)
        written.append(save_bev(osp.join(args.out_dir, f"{frame}_bev.png"), batch["inputs"]["points"][0], gt,
                                pred.bboxes_3d, pred.scores_3d, pc_range, args.score_thr, title=f"frame {frame}"))
        image = find_image(args.image_dir, frame) if args.image_dir else None
        if image:
            import matplotlib.image as mpimg

            written.append(save_camera_boxes(osp.join(args.out_dir, f"{frame}_camera.png"), mpimg.imread(image),
                                             sample.metainfo["calib"], gt, pred.bboxes_3d[keep]))
        if pillar is not None:
            pillar.test_step(batch)
            tag = "" if args.pillar_checkpoint else " (untrained)"
            written.append(save_feature_maps(osp.join(args.out_dir, f"{frame}_features.png"),
                                             {f"pillar encoder{tag}": pillar_catcher.map[0],
                                              "PGE (Gaussian splat)": catcher.map[0]}, pc_range))
    catcher.remove()
    for path in written:
        print(path)
    return written


if __name__ == "__main__":
    apply_thread_policy()
    run_tool(main)

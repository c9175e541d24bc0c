"""Convert the authors' or an mmdet3d 1.x CenterPoint-Pillar checkpoint into this plugin's model (ref §31).

    python tools/convert_checkpoint.py --from authors|mmdet3d CONFIG INPUT OUTPUT [--overwrite]
                                       [--cfg-options k=v ...] [--allow-unsafe-checkpoints]

CONFIG is the plugin config of the model the checkpoint holds (configs/rgd3d/rgd3d_vod.py for the authors'
View-of-Delft checkpoint; for an mmdet3d checkpoint, its own config with the types prefixed `rgd3d_plugin.`
and `type='rgd3d_plugin.RadarGaussianDet3D'`). INPUT is a raw state dict or an mmengine / mmcv checkpoint
(its `state_dict`), loaded safely: `torch.load(weights_only=True)` with the allow-list of what mmengine
and numpy put into checkpoints (docs/reliability.md, "Security"). Every tensor must find its place, every
weight of the model must be filled and every shape must match, or the first problem is named and nothing is
written. OUTPUT is an mmengine checkpoint (`state_dict` and `meta`), e.g. for
`python tools/test.py CONFIG OUTPUT`.
"""
import argparse
import os
import os.path as osp
import pickle

import torch
from mmengine.config import DictAction
from mmengine.logging import print_log

from rgd3d_plugin.apis.model_building import load_config
from rgd3d_plugin.cli.errors import run_tool
from rgd3d_plugin.cli.tool_args import add_unsafe_checkpoint_argument, apply_unsafe_checkpoint_argument
from rgd3d_plugin.models.checkpoint_layouts import (
    LAYOUTS,
    CheckpointLayoutError,
    convert_state_dict,
    extract_state_dict,
)
from rgd3d_plugin.registry import MODELS
from rgd3d_plugin.runtime.atomic_write import atomic_write
from rgd3d_plugin.runtime.checkpoint_loading import load_from_local_safe


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description="Convert a checkpoint of another layout (rgd3d_plugin)")
    parser.add_argument("--from", dest="layout", choices=LAYOUTS, required=True,
                        help="the input's layout: the authors' code or mmdet3d 1.x")
    parser.add_argument("config", help="plugin config of the model the checkpoint holds")
    parser.add_argument("input", help="the checkpoint to convert")
    parser.add_argument("output", help="where the converted mmengine checkpoint goes")
    parser.add_argument("--overwrite", action="store_true", help="replace OUTPUT if it exists")
    parser.add_argument("--cfg-options", nargs="+", action=DictAction, default={},
                        help="override config entries, e.g. model.pts_voxel_encoder.in_channels=7")
    add_unsafe_checkpoint_argument(parser)
    return parser.parse_args(argv)


def convert(layout: str, config: str, input_path: str, output_path: str, overwrite: bool = False,
            cfg_options: dict = None) -> None:
    """Converts INPUT for CONFIG's model and writes OUTPUT (atomically; the input is never touched)."""
    if osp.abspath(input_path) == osp.abspath(output_path):
        raise ValueError("OUTPUT must not be INPUT: the input checkpoint is never overwritten")
    if osp.exists(output_path) and not overwrite:
        raise FileExistsError(f"{output_path} exists; pass --overwrite to replace it")
    cfg = load_config(config, cfg_options, log_level=None)
    model = MODELS.build(cfg.model)
    state = convert_state_dict(extract_state_dict(load_from_local_safe(input_path, map_location="cpu")), layout,
                               model.state_dict())
    model.load_state_dict(state, strict=True)
    out_dir = osp.dirname(osp.abspath(output_path))
    os.makedirs(out_dir, exist_ok=True)
    checkpoint = dict(state_dict=state, meta=dict(converted_from=layout, source=osp.basename(input_path),
                                                  config=osp.basename(config)))
    atomic_write(output_path, lambda f: torch.save(checkpoint, f))
    print_log(f"converted {input_path} ({layout} layout, {len(state)} tensors) to {output_path}", logger="current")


def main(argv=None) -> None:
    args = parse_args(argv)
    apply_unsafe_checkpoint_argument(args)
    try:
        convert(args.layout, args.config, args.input, args.output, args.overwrite, args.cfg_options)
    except (CheckpointLayoutError, FileNotFoundError, FileExistsError, pickle.UnpicklingError, RuntimeError,
            ValueError) as err:
        raise SystemExit(f"convert_checkpoint: {err}") from err


if __name__ == "__main__":
    run_tool(main)

"""Checkpoints of other layouts mapped onto this plugin's models, strictly (ref §31).

Two layouts are known:
- 'authors': the authors' RadarGaussianDet3D (an mmdet3d 1.0 plugin). Its Point Gaussian Encoder lives
  under `pts_encoder.` with its own names (table below); the backbone, neck, `pts_bev_proj` and head use
  mmdet3d's names, which are this plugin's too.
- 'mmdet3d': mmdet3d 1.x's CenterPoint-Pillar (`pts_voxel_encoder.pfn_layers...`, `pts_backbone...`,
  `pts_neck...`, `pts_bbox_head...`): the same names as this plugin's, so the mapping is the identity and
  the check is what matters.

The weight layouts agree too: the authors' LFA Linear takes [features, offset] columns as ours, and their
attribute Linear takes [range, azimuth, elevation, features, LFA, GFA] and gives [3 offset, 3 scale,
4 rotation, 1 opacity, features] rows as ours, so every tensor is copied unchanged.
"""
from collections import OrderedDict
from typing import Dict, Mapping, Tuple

import torch

LAYOUTS = ("authors", "mmdet3d")

AUTHORS_ENCODER_PREFIX = "pts_encoder."
ENCODER_PREFIX = "pts_voxel_encoder."
# The authors' PGE module names -> this plugin's (LocalFeatureAggregation, GlobalFeatureAggregation,
# GaussianAttributes inside PointGaussianEncoder).
AUTHORS_ENCODER_MODULES = {
    "pts_proj": "lfa.linear",
    "pts_proj2": "gfa.input_proj",
    "global_feature_aggragate.norm1": "gfa.norm1",
    "global_feature_aggragate.q_mlp": "gfa.q_proj",
    "global_feature_aggragate.k_mlp": "gfa.k_proj",
    "global_feature_aggragate.v_mlp": "gfa.v_proj",
    "global_feature_aggragate.norm2": "gfa.norm2",
    "global_feature_aggragate.ffn.0": "gfa.ffn.0",
    "global_feature_aggragate.ffn.2": "gfa.ffn.2",
    "gaussian_net": "attributes.linear",
}


class CheckpointLayoutError(ValueError):
    """A checkpoint that does not map onto the target model; the message names the first problem."""


def extract_state_dict(checkpoint: Mapping) -> Dict[str, torch.Tensor]:
    """The state dict of a loaded checkpoint: its `state_dict` entry (mmengine / mmcv) or the mapping itself.

    Raises:
        CheckpointLayoutError: neither form, or an entry that is not a tensor (named).
    """
    if not isinstance(checkpoint, Mapping):
        raise CheckpointLayoutError(f"a checkpoint must be a dict, got {type(checkpoint).__name__}")
    state = checkpoint.get("state_dict", checkpoint)
    if not isinstance(state, Mapping) or not state:
        raise CheckpointLayoutError("the checkpoint has no state dict (neither a 'state_dict' entry nor tensors)")
    for key, value in state.items():
        if not isinstance(value, torch.Tensor):
            raise CheckpointLayoutError(f"state dict entry {key!r} is a {type(value).__name__}, not a tensor"
                                        + ("" if "state_dict" in checkpoint else
                                           "; a full checkpoint keeps its weights under 'state_dict'"))
    return dict(state)


def _target_key(key: str, layout: str) -> str:
    if layout == "mmdet3d" or not key.startswith(AUTHORS_ENCODER_PREFIX):
        return key
    rest = key[len(AUTHORS_ENCODER_PREFIX):]
    module, _, param = rest.rpartition(".")
    if module not in AUTHORS_ENCODER_MODULES:
        raise CheckpointLayoutError(f"{key!r}: {module!r} is not a module of the authors' encoder "
                                    f"(known: {sorted(AUTHORS_ENCODER_MODULES)})")
    return f"{ENCODER_PREFIX}{AUTHORS_ENCODER_MODULES[module]}.{param}"


def convert_state_dict(state_dict: Mapping[str, torch.Tensor], layout: str,
                       target: Mapping[str, torch.Tensor]) -> "OrderedDict[str, torch.Tensor]":
    """Maps a state dict of `layout` onto a model's state dict, strictly.

    Args:
        state_dict: the source weights.
        layout: 'authors' or 'mmdet3d'.
        target: the target model's `state_dict()` (only its keys, shapes and dtypes are read).

    Returns:
        The weights under the target's names, in the target's order, each with the target's dtype.

    Raises:
        CheckpointLayoutError: naming the first source key that maps nowhere or twice, the first shape or
            dtype-kind mismatch, or the first target key left unfilled.
    """
    if layout not in LAYOUTS:
        raise CheckpointLayoutError(f"layout must be one of {LAYOUTS}, got {layout!r}")
    mapped: Dict[str, Tuple[str, torch.Tensor]] = {}
    for key, value in state_dict.items():
        name = _target_key(key, layout)
        if name not in target:
            raise CheckpointLayoutError(f"{key!r} (as {name!r}) has no place in the target model")
        if name in mapped:
            raise CheckpointLayoutError(f"{key!r} and {mapped[name][0]!r} both map to {name!r}")
        want = target[name]
        if tuple(value.shape) != tuple(want.shape):
            raise CheckpointLayoutError(f"{key!r} has shape {tuple(value.shape)} but the model's {name!r} has "
                                        f"{tuple(want.shape)}; is the config the checkpoint's?")
        if value.is_floating_point() != want.is_floating_point():
            raise CheckpointLayoutError(f"{key!r} is {value.dtype} but the model's {name!r} is {want.dtype}")
        mapped[name] = (key, value)
    missing = [name for name in target if name not in mapped]
    if missing:
        raise CheckpointLayoutError(f"the checkpoint fills no {missing[0]!r} ({len(missing)} target key(s) "
                                    f"unfilled); is it a {layout} checkpoint of this model?")
    return OrderedDict((name, mapped[name][1].to(target[name].dtype)) for name in target)

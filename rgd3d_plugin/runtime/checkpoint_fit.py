"""Whether a checkpoint's weights fit a model exactly: what a tool that makes results from it requires.

mmengine's `load_checkpoint` (and mmdet3d's tools) load with `strict=False`: a checkpoint of another model, or
one weight of another shape, is logged and the rest of the model keeps its random initialisation, and the
results look like results. The tools that make results from a checkpoint (test, infer, export, benchmark,
visualize) call `check_checkpoint_fits` on their model and refuse a checkpoint that does not fill it exactly,
before anything is written; `allow_partial` (their `--allow-partial-checkpoint`) turns the refusal into a
logged warning. Training's `load_from` (fine-tuning) stays lenient, as in mmengine, which logs what it skipped.
"""
import logging
import re
from typing import Dict, List, Mapping, NamedTuple, Tuple

import torch
from mmengine.logging import print_log
from torch import nn

from rgd3d_plugin.runtime.checkpoint_loading import UnreadableCheckpointError, load_from_local_safe

_SHOWN = 3  # names listed per kind of mismatch
_WRAPPER_PREFIX = re.compile(r"^module\.")  # what DDP adds to every key (mmengine strips it too)
_BN_COUNTER = "num_batches_tracked"


class CheckpointMismatchError(ValueError):
    """A checkpoint whose weights do not all fit the model (nothing was made from it)."""


class WeightsFit(NamedTuple):
    """How a state dict fits a model: `missing` model keys it lacks, `unexpected` keys the model lacks,
    `reshaped` (key, checkpoint shape, model shape) of the common keys whose shapes differ (a value that is
    no tensor has shape None), and `fitting`: how many of the model's weights it fills."""
    missing: List[str]
    unexpected: List[str]
    reshaped: List[Tuple[str, object, Tuple[int, ...]]]
    fitting: int

    @property
    def exact(self) -> bool:
        return not (self.missing or self.unexpected or self.reshaped)

    def describe(self) -> str:
        """E.g. `2 missing (a.weight, a.bias), 1 of another shape (b.weight: [3, 4] in the checkpoint, [5, 4] in
        the model)`; the first few names of each kind."""
        def listed(items: List[str]) -> str:
            return ", ".join(items[:_SHOWN]) + (", ..." if len(items) > _SHOWN else "")

        parts = []
        if self.missing:
            parts.append(f"{len(self.missing)} of the model's weights missing ({listed(self.missing)})")
        if self.unexpected:
            parts.append(f"{len(self.unexpected)} unexpected ({listed(self.unexpected)})")
        if self.reshaped:
            shown = [f"{key}: {_shape(theirs)} in the checkpoint, {_shape(ours)} in the model"
                     for key, theirs, ours in self.reshaped]
            parts.append(f"{len(self.reshaped)} of another shape ({listed(shown)})")
        return "; ".join(parts)


def _shape(shape) -> str:
    return "not a tensor" if shape is None else str(list(shape))


def checkpoint_state_dict(checkpoint, filename: str) -> Dict[str, object]:
    """The weights of a loaded checkpoint, as mmengine reads them: its `state_dict` (or the checkpoint itself
    when it is one), DDP's `module.` prefix stripped.

    Raises:
        UnreadableCheckpointError: if it holds no such dict of names.
    """
    state = checkpoint.get("state_dict", checkpoint) if isinstance(checkpoint, Mapping) else checkpoint
    if not isinstance(state, Mapping) or not all(isinstance(k, str) for k in state):
        raise UnreadableCheckpointError(f"checkpoint {filename} holds no state dict (a dict of weight names), but "
                                        f"a {type(state).__name__}")
    return {_WRAPPER_PREFIX.sub("", key): value for key, value in state.items()}


def weights_fit(model: nn.Module, state_dict: Mapping[str, object]) -> WeightsFit:
    """How `state_dict` fits `model.state_dict()` (parameters and persistent buffers). A BatchNorm's missing
    `num_batches_tracked` counter is no gap (older checkpoints lack it; mmengine ignores it too)."""
    expected = model.state_dict()
    missing = [key for key in expected if key not in state_dict and not key.endswith(_BN_COUNTER)]
    unexpected = [key for key in state_dict if key not in expected]
    reshaped = []
    for key, ours in expected.items():
        if key in state_dict:
            theirs = state_dict[key]
            shape = tuple(theirs.shape) if isinstance(theirs, torch.Tensor) else None
            if shape != tuple(ours.shape):
                reshaped.append((key, shape, tuple(ours.shape)))
    fitting = sum(1 for key in expected if key in state_dict) - len(reshaped)
    return WeightsFit(missing, unexpected, reshaped, fitting)


def check_checkpoint_fits(model: nn.Module, filename: str, allow_partial: bool = False) -> WeightsFit:
    """Reads the checkpoint `filename` and checks that its weights fill `model` exactly.

    Args:
        model: the model the checkpoint is (or will be) loaded into; a DDP wrapper's `module` is used.
        filename: the checkpoint file.
        allow_partial: log a warning instead of raising when the weights do not fit.

    Returns:
        The fit.

    Raises:
        CheckpointMismatchError: if a weight is missing, unexpected or of another shape and `allow_partial` is
            False; the message names the file, how many of each kind and the first few names.
        UnreadableCheckpointError, UnsafeCheckpointError, FileNotFoundError: from `load_from_local_safe`.
    """
    model = getattr(model, "module", model)
    fit = weights_fit(model, checkpoint_state_dict(load_from_local_safe(filename, map_location="cpu"), filename))
    if fit.exact:
        return fit
    summary = f"checkpoint {filename} does not fit the model ({type(model).__name__}): {fit.describe()}"
    if not allow_partial:
        remedy = (f"To use the {fit.fitting} weights that fit anyway (the rest keep their random initialisation), "
                  f"pass --allow-partial-checkpoint") if fit.fitting else "None of its weights fits this model"
        raise CheckpointMismatchError(f"{summary}. It is not this model's checkpoint, so nothing was made from it. "
                                      f"{remedy}")
    print_log(f"{summary}; using the {fit.fitting} weights that fit, as allowed (--allow-partial-checkpoint): "
              f"the rest keep their random initialisation", logger="current", level=logging.WARNING)
    return fit

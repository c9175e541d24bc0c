"""A checkpoint must fill its model exactly (rgd3d_plugin.runtime.checkpoint_fit): missing, unexpected and
other-shaped weights are counted and named; a partial fit is allowed only when asked for, with a warning."""
from unittest import mock

import pytest
import torch
from torch import nn

from rgd3d_plugin.runtime.checkpoint_fit import (
    CheckpointMismatchError,
    check_checkpoint_fits,
    checkpoint_state_dict,
    weights_fit,
)
from rgd3d_plugin.runtime.checkpoint_loading import UnreadableCheckpointError


def _model() -> nn.Module:
    # Keys: 0.weight [4, 3], 0.bias [4], 1.weight, 1.bias, 1.running_mean, 1.running_var,
    # 1.num_batches_tracked [4 each], 2.weight [2, 4], 2.bias [2].
    return nn.Sequential(nn.Linear(3, 4), nn.BatchNorm1d(4), nn.Linear(4, 2))


def _save(tmp_path, state, name="ckpt.pth", wrap=True):
    path = tmp_path / name
    torch.save(dict(state_dict=state, meta=dict(epoch=1)) if wrap else state, path)
    return str(path)


def test_an_exact_checkpoint_fits(tmp_path):
    model = _model()
    fit = check_checkpoint_fits(model, _save(tmp_path, model.state_dict()))
    assert fit.exact and fit.fitting == 9 and (fit.missing, fit.unexpected, fit.reshaped) == ([], [], [])
    # DDP's `module.` prefix, a raw state dict, a missing BatchNorm counter and a wrapped model fit too.
    state = {f"module.{k}": v for k, v in model.state_dict().items() if not k.endswith("num_batches_tracked")}
    assert check_checkpoint_fits(nn.parallel.DataParallel(model), _save(tmp_path, state, wrap=False)).exact


def test_every_kind_of_mismatch_is_counted_and_named(tmp_path):
    model = _model()
    state = dict(model.state_dict())
    for key in ("0.bias", "1.weight", "1.bias", "1.running_mean"):
        del state[key]
    state["head.weight"] = torch.zeros(1)
    state["2.weight"] = torch.zeros(5, 4)
    state["2.bias"] = [0.0, 0.0]  # not a tensor
    fit = weights_fit(model, checkpoint_state_dict(dict(state_dict=state), "x.pth"))
    assert fit.missing == ["0.bias", "1.weight", "1.bias", "1.running_mean"]
    assert fit.unexpected == ["head.weight"]
    assert fit.reshaped == [("2.weight", (5, 4), (2, 4)), ("2.bias", None, (2,))]
    assert fit.fitting == 9 - 4 - 2
    assert fit.describe() == ("4 of the model's weights missing (0.bias, 1.weight, 1.bias, ...); 1 unexpected "
                              "(head.weight); 2 of another shape (2.weight: [5, 4] in the checkpoint, [2, 4] in the "
                              "model, 2.bias: not a tensor in the checkpoint, [2] in the model)")
    path = _save(tmp_path, state, "other_model.pth")
    with pytest.raises(CheckpointMismatchError) as refused:
        check_checkpoint_fits(model, path)
    message = str(refused.value)
    assert message.startswith(f"checkpoint {path} does not fit the model (Sequential): 4 of the model's weights "
                              f"missing (0.bias, 1.weight, 1.bias, ...); 1 unexpected (head.weight); 2 of another ")
    assert message.endswith("To use the 3 weights that fit anyway (the rest keep their random initialisation), "
                            "pass --allow-partial-checkpoint")
    assert isinstance(refused.value, ValueError)  # a diagnosed bad input for the tools


def test_a_partial_fit_is_allowed_only_when_asked_for(tmp_path):
    model = _model()
    state = dict(model.state_dict())
    del state["2.bias"]
    path = _save(tmp_path, state)
    with mock.patch("rgd3d_plugin.runtime.checkpoint_fit.print_log") as log:
        fit = check_checkpoint_fits(model, path, allow_partial=True)
    assert fit.missing == ["2.bias"]
    assert log.call_args.args[0] == (f"checkpoint {path} does not fit the model (Sequential): 1 of the model's "
                                     f"weights missing (2.bias); using the 8 weights that fit, as allowed "
                                     f"(--allow-partial-checkpoint): the rest keep their random initialisation")


@pytest.mark.parametrize("content, named", [
    ([1, 2], "holds a list, not the dict a checkpoint is"),  # refused by the loader itself
    (torch.zeros(3), "holds a Tensor, not the dict a checkpoint is"),
    (dict(state_dict=[1, 2]), r"holds no state dict \(a dict of weight names\), but a list"),
    ({1: torch.zeros(1)}, r"holds no state dict \(a dict of weight names\), but a dict"),
])
def test_a_checkpoint_without_a_state_dict_is_named(tmp_path, content, named):
    path = _save(tmp_path, content, wrap=False)
    with pytest.raises(UnreadableCheckpointError, match=rf"checkpoint {path} {named}"):
        check_checkpoint_fits(_model(), path)

"""bf16 convolutions: exactly what torch.autocast computes on the convolutional parts; the encoder, splat,
BatchNorm statistics and decoding stay fp32; the CPU check and the fallback."""
import copy

import pytest
import torch

from rgd3d_plugin.deploy import precision
from rgd3d_plugin.deploy.precision import conv_parts, model_precision, resolve_precision, to_bf16_convolutions

from deploy_helpers import DEMO_CONFIG, PILLAR_CONFIG


@pytest.fixture(scope="module", params=[DEMO_CONFIG, PILLAR_CONFIG], ids=["rgd3d", "pillar"])
def model(request):
    from rgd3d_plugin.apis import init_detector

    torch.manual_seed(0)
    return init_detector(str(request.param))


def _conv_forward(detector, bev):
    feats = detector.pts_neck(detector.pts_backbone(bev))
    return detector.pts_bbox_head(detector.pts_bev_proj(feats[0] if isinstance(feats, (list, tuple)) else feats))


@torch.no_grad()
def test_bf16_convolutions_equal_autocast(model):
    reference = copy.deepcopy(model)
    for part in conv_parts(reference):
        part.to(memory_format=torch.channels_last)
    converted = to_bf16_convolutions(copy.deepcopy(model))
    height, width = model.cfg.model.pts_middle_encoder.output_shape
    bev = torch.randn(1, model.cfg.model.pts_backbone.in_channels, height, width)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        want = _conv_forward(reference, bev.contiguous(memory_format=torch.channels_last))
    got = _conv_forward(converted, bev)
    for task_want, task_got in zip(want, got):
        for key, value in task_want.items():
            assert value.dtype == torch.bfloat16 and task_got[key].dtype == torch.float32
            assert torch.equal(task_got[key], value.float()), key


def test_only_the_convolutions_change(model):
    converted = to_bf16_convolutions(copy.deepcopy(model))
    assert model_precision(converted) == "bf16" and model_precision(model) == "fp32"
    conv_ids = {id(p) for part in conv_parts(converted) for m in part.modules()
                if isinstance(m, (torch.nn.Conv2d, torch.nn.ConvTranspose2d)) for p in m.parameters()}
    assert conv_ids
    for name, param in converted.named_parameters():
        assert param.dtype == (torch.bfloat16 if id(param) in conv_ids else torch.float32), name
    for name, buffer in converted.named_buffers():
        assert not buffer.is_floating_point() or buffer.dtype == torch.float32, name  # BatchNorm statistics
    weight = next(m.weight for m in converted.pts_backbone.modules() if isinstance(m, torch.nn.Conv2d))
    assert weight.is_contiguous(memory_format=torch.channels_last)
    assert to_bf16_convolutions(converted) is converted  # idempotent: no second set of hooks
    assert len(converted.pts_backbone._forward_pre_hooks) == 1 and len(converted.pts_bbox_head._forward_hooks) == 1


@torch.no_grad()
def test_a_bf16_detector_predicts_fp32_boxes_close_to_fp32(model):
    from rgd3d_plugin.apis import inference_detector

    gen = torch.Generator().manual_seed(3)
    xyz = torch.rand(300, 3, generator=gen) * torch.tensor([45.0, 40.0, 3.0]) + torch.tensor([1.0, -20, -2])
    points = torch.cat([xyz, torch.randn(300, 4, generator=gen)], 1)
    fp32 = inference_detector(model, points).pred_instances_3d
    converted = to_bf16_convolutions(copy.deepcopy(model))
    converted.cfg = model.cfg
    bf16 = inference_detector(converted, points).pred_instances_3d
    assert bf16.bboxes_3d.dtype == torch.float32 and bf16.scores_3d.dtype == torch.float32
    assert len(bf16) > 0
    # bf16 keeps about 3 significant digits: the best box of each class stays where it was.
    for label in fp32.labels_3d.unique():
        a, b = fp32.scores_3d[fp32.labels_3d == label], bf16.scores_3d[bf16.labels_3d == label]
        assert abs(float(a.max()) - float(b.max())) < 0.01


def test_support_check_and_fallback(monkeypatch):
    assert resolve_precision("fp32", torch.device("cpu")) == ("fp32", None)
    if precision.bf16_supported(torch.device("cpu")):
        assert resolve_precision("bf16", torch.device("cpu")) == ("bf16", None)
    monkeypatch.setattr(precision, "bf16_supported", lambda device: False)
    effective, note = resolve_precision("bf16", torch.device("cpu"))
    assert effective == "fp32" and note.startswith("precision bf16: cpu has no native bf16 support (a CPU needs AMX")
    with pytest.raises(ValueError, match=r"precision must be one of \('fp32', 'bf16'\), got 'int8'"):
        resolve_precision("int8", torch.device("cpu"))


def test_a_module_without_the_detector_parts_is_refused():
    with pytest.raises(ValueError, match=r"Linear has no pts_backbone and pts_bbox_head: bf16 needs a detector"):
        to_bf16_convolutions(torch.nn.Linear(2, 2))

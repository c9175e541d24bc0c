"""bf16 convolutions: exactly what torch.autocast computes on the convolutional parts; the encoder, splat,
BatchNorm statistics and decoding stay fp32; the trained demo detector's head maps and boxes stay within
bf16's error bounds of fp32; the CPU check and the fallback."""
import copy

import numpy as np
import pytest
import torch

from rgd3d_plugin import precision
from rgd3d_plugin.precision import conv_parts, model_precision, resolve_precision, to_bf16_convolutions
from tests.deploy.helpers import DEMO_CONFIG, PILLAR_CONFIG, eager, matched, raw_frame, real_frames, synthetic_frames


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


@pytest.fixture(scope="module")
def demo_models(demo_checkpoint):
    """The trained demo checkpoint in fp32, and a copy with bf16 convolutions. The bf16 is forced:
    `to_bf16_convolutions` converts whatever the CPU supports (the fallback to fp32 is `resolve_precision`'s,
    not used here), so the copy computes in bf16 on any CPU, natively with AMX or AVX512-BF16, else on
    torch's slower path; either way the convolutions' inputs, weights and outputs are bf16 tensors (the test
    checks the neck's output dtype)."""
    from rgd3d_plugin.apis import init_detector

    fp32 = init_detector(str(DEMO_CONFIG), str(demo_checkpoint))
    bf16 = to_bf16_convolutions(copy.deepcopy(fp32))
    bf16.cfg = fp32.cfg
    return fp32, bf16


# bf16 keeps 8 significant bits: each convolution rounds its input, weights and output by up to 2^-9 = 2e-3
# relative. On the quick demo's checkpoint (3 real and 20 synthetic frames) the head's maps moved by at most
# 2.8e-3 (reg, height, dim, rot) and 1.4e-2 (heatmap logits, of magnitude 2 to 5); the bounds are 3.5x those.
# The boxes' errors, propagated from MAP_BOUND through the decoding, used at most 22 % of their bounds.
MAP_BOUND = 1e-2
HEATMAP_LOGIT_BOUND = 5e-2


def _frame_maps(fp32, bf16, points):
    """The head's per-task maps of both detectors on one frame, from the whole eager pipeline, and the bf16
    one's end-to-end predictions and the dtype its neck computed in."""
    seen = {}
    hooks = [fp32.pts_bbox_head.register_forward_hook(lambda m, a, out: seen.__setitem__("fp32", out)),
             bf16.pts_bbox_head.register_forward_hook(lambda m, a, out: seen.__setitem__("bf16", out)),
             bf16.pts_neck.register_forward_hook(lambda m, a, out: seen.__setitem__("neck", out[0].dtype))]
    try:
        eager(fp32, points)
        predicted = eager(bf16, points)
    finally:
        for hook in hooks:
            hook.remove()
    return seen["fp32"], seen["bf16"], predicted, seen["neck"]


@torch.no_grad()
def test_a_bf16_detector_predicts_fp32_boxes_close_to_fp32(demo_models, demo_dir, vod_example):
    fp32, bf16 = demo_models
    head = fp32.pts_bbox_head
    cell = head.bbox_coder.out_size_factor * head.bbox_coder.voxel_size[0]
    boxes = 0
    for path in real_frames(vod_example) + synthetic_frames(demo_dir):
        maps32, maps16, (pred_boxes, pred_scores, _), neck_dtype = _frame_maps(fp32, bf16, raw_frame(path))
        assert neck_dtype == torch.bfloat16, path.name  # bf16 arithmetic really ran
        assert pred_boxes.dtype == pred_scores.dtype == torch.float32 and len(pred_scores) > 0, path.name
        for task32, task16 in zip(maps32, maps16, strict=True):
            for name, value in task32.items():
                bound = HEATMAP_LOGIT_BOUND if name == "heatmap" else MAP_BOUND
                assert float((task16[name] - value).abs().max()) <= bound, (path.name, name)
        # The boxes at fp32's selection: the same cells (fp32's heatmap picks them for both), decoded from each
        # detector's regression maps. The quick demo's checkpoint can be barely trained (scores 0.10 to 0.16
        # on a loaded machine), where the top-K and the NMS choose among near-equal neighbours and bf16's
        # score changes (measured up to 1.3e-3) swap a box for the next cell's: the selection's
        # discontinuity, not an error of the boxes; the heatmap check above bounds the scores.
        cand32 = head.decode_by_feat(maps32)
        cand16 = head.decode_by_feat([dict(t16, heatmap=t32["heatmap"]) for t32, t16 in zip(maps32, maps16)])
        keep = cand32[3][0]
        # |(sin, cos)| of the rot map at the same cells: decode_by_feat gathers every map at the candidate
        # cells, so log |rot| in place of the size map comes back as the box's dx.
        norms = head.decode_by_feat([dict(t32, dim=t32["rot"].norm(dim=1, keepdim=True).log().expand(-1, 3, -1, -1))
                                     for t32 in maps32])[0][0][keep][:, 3]
        # The norms ride along as an 8th box column, so that they stay with their box through the pairing.
        want = (torch.cat([cand32[0][0][keep], norms[:, None]], 1), cand32[1][0][keep], cand32[2][0][keep])
        got = (torch.cat([cand16[0][0][keep], norms[:, None]], 1), cand16[1][0][keep], cand16[2][0][keep])
        (b, _, _), (wb, _, _) = matched(got, want)
        norms, b, wb = wb[:, 7], b[:, :7], wb[:, :7]
        err = np.abs(b - wb)
        # Propagated through the decoding: x, y = (cell + reg) * cell size; z = height - dz / 2; sizes =
        # exp(dim), so |d size| <= size * (e^MAP_BOUND - 1); the yaw turns by at most asin(|d rot| / |rot|).
        size_bound = wb[:, 3:6] * (np.exp(MAP_BOUND) - 1)
        assert (err[:, :2] <= MAP_BOUND * cell).all(), path.name
        assert (err[:, 2] <= MAP_BOUND + size_bound[:, 2] / 2).all(), path.name
        assert (err[:, 3:6] <= size_bound + 1e-6).all(), path.name
        yaw = np.abs((b[:, 6] - wb[:, 6] + np.pi) % (2 * np.pi) - np.pi)
        yaw_bound = np.arcsin(np.minimum(1.0, np.sqrt(2) * MAP_BOUND / norms))
        assert (yaw <= yaw_bound + 1e-6).all(), path.name
        boxes += len(b)
    assert boxes > 10 * 23  # the comparison covers many boxes
    # The centre bound can fail: decoding in bf16 (which the head's fp32 output hook prevents) would round
    # centres 10 m to 51 m from the origin by up to 0.125 m, far beyond MAP_BOUND * cell = 8 mm.
    rounded = torch.from_numpy(wb[:, :2]).to(torch.bfloat16).double().numpy()
    assert (np.abs(rounded - wb[:, :2]) > MAP_BOUND * cell).any()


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
    with pytest.raises(ValueError, match=r"Linear has no dense_network\(\): bf16 needs a detector that exposes its "
                                         r"convolutional part"):
        to_bf16_convolutions(torch.nn.Linear(2, 2))

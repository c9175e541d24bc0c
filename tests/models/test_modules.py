"""SECOND, SECONDFPN, SeparateHead and CenterHead structure, initialisation and input errors; SECOND and
SECONDFPN values against a float64 conv / BatchNorm / ReLU oracle written from the definitions."""
import pytest
import torch
import torch.nn.functional as F
from torch import nn

from rgd3d_plugin.models.backbones import SECOND
from rgd3d_plugin.models.heads import CenterHead, SeparateHead
from rgd3d_plugin.models.necks import SECONDFPN
from rgd3d_plugin.registry import MODELS

from tests.models.det_helpers import tiny_model_cfg


def test_second_and_fpn_shapes_and_structure():
    backbone = SECOND(in_channels=16, out_channels=[8, 16, 32], layer_nums=[3, 5, 5], layer_strides=[2, 2, 2])
    outs = backbone(torch.randn(2, 16, 32, 48))
    assert [tuple(o.shape) for o in outs] == [(2, 8, 16, 24), (2, 16, 8, 12), (2, 32, 4, 6)]
    convs = [m for m in backbone.modules() if isinstance(m, nn.Conv2d)]
    assert len(convs) == 3 + 3 + 5 + 5 and all(c.bias is None for c in convs)
    bns = [m for m in backbone.modules() if isinstance(m, nn.BatchNorm2d)]
    assert all(bn.eps == 1e-3 and bn.momentum == 0.01 for bn in bns)  # ref §13
    neck = SECONDFPN(in_channels=[8, 16, 32], out_channels=[4, 4, 4], upsample_strides=[1, 2, 4])
    (fused,) = neck(outs)
    assert fused.shape == (2, 12, 16, 24)
    deconvs = [m for m in neck.modules() if isinstance(m, nn.ConvTranspose2d)]
    assert [d.stride[0] for d in deconvs] == [1, 2, 4]  # a deconv even at stride 1 (ref §13)


# The oracle's BatchNorm constants are ref §13's, not read from the modules: a layer built with another eps or
# momentum fails the comparison.
BN_EPS, BN_MOMENTUM = 1e-3, 0.01
# float64 keeps 2.2e-16 relative per operation; the deepest path sums 3 x 3 x 32 products through 16 conv-BN-ReLU
# layers and a deconv, and the two computations were measured to differ by at most 1.2e-14 of the maps' max.
# TOL (relative to the max) leaves five orders of margin, while a wrong eps (1e-5 for 1e-3) moves the last stage
# by 5e-4 of its max (test_the_oracle_tells_a_wrong_eps_and_a_flipped_deconv_kernel_apart).
TOL = 1e-9
STRIDES = [2, 2, 2]  # of the backbone's stages


def _randomise_batch_norms(module, gen):
    """Non-trivial affine parameters and running statistics, so that each of them shows in the output."""
    with torch.no_grad():
        for bn in module.modules():
            if isinstance(bn, nn.BatchNorm2d):
                c = bn.num_features
                bn.weight.copy_(torch.rand(c, generator=gen, dtype=torch.float64) + 0.5)
                bn.bias.copy_(torch.randn(c, generator=gen, dtype=torch.float64) * 0.2)
                bn.running_mean.copy_(torch.randn(c, generator=gen, dtype=torch.float64) * 0.2)
                bn.running_var.copy_(torch.rand(c, generator=gen, dtype=torch.float64) + 0.5)
    return module


def _batch_norm(x, bn, training, eps=BN_EPS):
    """BatchNorm2d from its definition: [B, C, H, W] normalised by the batch's (training) or the running
    statistics, then scaled and shifted; in training also the running statistics the step leaves behind
    (momentum-weighted, the variance unbiased). Returns (y, (running_mean, running_var))."""
    shape = (1, -1, 1, 1)
    if training:
        mean = x.mean(dim=(0, 2, 3))
        var = ((x - mean.view(shape)) ** 2).mean(dim=(0, 2, 3))
        n = x.numel() // x.shape[1]
        running = ((1 - BN_MOMENTUM) * bn.running_mean + BN_MOMENTUM * mean,
                   (1 - BN_MOMENTUM) * bn.running_var + BN_MOMENTUM * var * n / (n - 1))
    else:
        mean, var, running = bn.running_mean, bn.running_var, (bn.running_mean, bn.running_var)
    y = (x - mean.view(shape)) / torch.sqrt(var.view(shape) + eps) * bn.weight.view(shape) + bn.bias.view(shape)
    return y, running


def _deconv(x, weight, s):
    """ConvTranspose2d with kernel = stride = s from its definition: input cell (i, j) paints the s x s block
    (i * s + p, j * s + q) with sum_c x[b, c, i, j] * weight[c, o, p, q]. [B, C, H, W] -> [B, O, H s, W s]."""
    b, _, h, w = x.shape
    return torch.einsum("bcij,copq->boipjq", x, weight).reshape(b, weight.shape[1], h * s, w * s)


def _second_oracle(backbone, x, training, eps=BN_EPS):
    """SECOND's stage outputs: stage i = a 3x3 stride-`layer_strides[i]` conv, then `layer_nums[i]` 3x3 stride-1
    convs, each followed by BatchNorm and ReLU (padding 1, no bias). Also every BatchNorm's running statistics
    after the step, in module order."""
    outs, running = [], []
    for stage, stride in zip(backbone.blocks, STRIDES):
        convs = [m for m in stage if isinstance(m, nn.Conv2d)]
        bns = [m for m in stage if isinstance(m, nn.BatchNorm2d)]
        for k, (conv, bn) in enumerate(zip(convs, bns)):
            x, stats = _batch_norm(F.conv2d(x, conv.weight, None, stride if k == 0 else 1, 1), bn, training, eps)
            x = x.clamp(min=0)
            running.append(stats)
        outs.append(x)
    return outs, running


def _fpn_oracle(neck, feats, strides, training, eps=BN_EPS, flip_kernel=False):
    """SECONDFPN: each level upsampled by a kernel = stride deconv (s >= 1, unless a 1x1 conv replaces it at
    s = 1) or downsampled by a kernel = stride conv (s < 1), then BatchNorm and ReLU; the levels concatenated
    on channels in level order. [B, sum(out_channels), H, W]."""
    ups = []
    for deblock, feat, s in zip(neck.deblocks, feats, strides):
        up, bn = deblock[0], deblock[1]
        if isinstance(up, nn.ConvTranspose2d):
            weight = up.weight.transpose(2, 3) if flip_kernel else up.weight
            y = _deconv(feat, weight, int(s))
        else:
            k = int(round(1 / s))
            y = F.conv2d(feat, up.weight, None, k)
        ups.append(_batch_norm(y, bn, training, eps)[0].clamp(min=0))
    return torch.cat(ups, dim=1)


NECKS = {  # the demo's (a deconv at every stride, ref §13) and mmdet3d CenterPoint-Pillar's (conv below 1)
    "deconv": dict(upsample_strides=[1, 2, 4], use_conv_for_no_stride=False, out_size=(16, 24)),
    "conv_below_1": dict(upsample_strides=[0.5, 1, 2], use_conv_for_no_stride=True, out_size=(8, 12)),
}


def _backbone_and_neck(neck_kind):
    torch.manual_seed(0)  # the convolutions keep torch's default init
    gen = torch.Generator().manual_seed(1)
    backbone = SECOND(in_channels=16, out_channels=[8, 16, 32], layer_nums=[3, 5, 5], layer_strides=STRIDES)
    spec = NECKS[neck_kind]
    neck = SECONDFPN(in_channels=[8, 16, 32], out_channels=[4, 6, 8], upsample_strides=spec["upsample_strides"],
                     use_conv_for_no_stride=spec["use_conv_for_no_stride"])
    return (_randomise_batch_norms(backbone.double(), gen), _randomise_batch_norms(neck.double(), gen),
            torch.randn(2, 16, 32, 48, generator=gen, dtype=torch.float64))


@pytest.mark.parametrize("neck_kind", sorted(NECKS))
@pytest.mark.parametrize("training", [False, True], ids=["eval", "train"])
def test_second_and_fpn_equal_the_float64_oracle(neck_kind, training):
    backbone, neck, x = _backbone_and_neck(neck_kind)
    backbone.train(training)
    neck.train(training)
    with torch.no_grad():
        want_outs, want_running = _second_oracle(backbone, x, training)
        want_fused = _fpn_oracle(neck, want_outs, NECKS[neck_kind]["upsample_strides"], training)
        outs = backbone(x)
        (fused,) = neck(outs)
    assert len(outs) == 3
    for got, want in zip(outs, want_outs):
        torch.testing.assert_close(got, want, rtol=0, atol=TOL * float(want.abs().amax()))
    assert fused.shape == (2, 18) + NECKS[neck_kind]["out_size"]
    torch.testing.assert_close(fused, want_fused, rtol=0, atol=TOL * float(want_fused.abs().amax()))
    bns = [m for m in backbone.modules() if isinstance(m, nn.BatchNorm2d)]
    for bn, (mean, var) in zip(bns, want_running, strict=True):  # momentum 0.01: the step moves them 1 %
        torch.testing.assert_close(bn.running_mean, mean, rtol=0, atol=TOL)
        torch.testing.assert_close(bn.running_var, var, rtol=0, atol=TOL)


@torch.no_grad()
def test_the_oracle_tells_a_wrong_eps_and_a_flipped_deconv_kernel_apart():
    # The comparison above is not trivial: torch's default BatchNorm eps (1e-5 for ref §13's 1e-3), or the
    # deconv's s x s kernel read transposed, move the maps far beyond TOL.
    backbone, neck, x = _backbone_and_neck("deconv")
    backbone.eval()
    neck.eval()
    strides = NECKS["deconv"]["upsample_strides"]
    outs, _ = _second_oracle(backbone, x, training=False)
    wrong_eps, _ = _second_oracle(backbone, x, training=False, eps=1e-5)
    assert float((wrong_eps[-1] - outs[-1]).abs().amax()) > 1e-5 * float(outs[-1].abs().amax())
    fused = _fpn_oracle(neck, outs, strides, training=False)
    flipped = _fpn_oracle(neck, outs, strides, training=False, flip_kernel=True)
    assert float((flipped - fused).abs().amax()) > 1e-3 * float(fused.abs().amax())


def test_backbone_and_neck_errors():
    with pytest.raises(ValueError, match=r"x must have shape \[B, 16, H, W\]"):
        SECOND(in_channels=16, out_channels=[8], layer_nums=[1], layer_strides=[2])(torch.randn(1, 3, 8, 8))
    with pytest.raises(ValueError, match="same length"):
        SECOND(in_channels=16, out_channels=[8, 16], layer_nums=[1], layer_strides=[2])
    with pytest.raises(ValueError, match="norm_cfg type must be one of"):
        SECOND(in_channels=16, out_channels=[8], layer_nums=[1], layer_strides=[2], norm_cfg=dict(type="GN"))
    neck = SECONDFPN(in_channels=[8, 16], out_channels=[4, 4], upsample_strides=[1, 2])
    with pytest.raises(ValueError, match="x must hold 2 feature maps"):
        neck([torch.randn(1, 8, 8, 8)])
    with pytest.raises(ValueError, match="upsampled maps differ"):
        neck([torch.randn(1, 8, 8, 8), torch.randn(1, 16, 8, 8)])


def test_separate_head_outputs_and_prior_bias():
    head = SeparateHead(in_channels=8, heads=dict(reg=(2, 2), heatmap=(3, 2)), head_conv=6, final_kernel=3)
    head.init_weights()
    out = head(torch.randn(2, 8, 10, 12))
    assert out["reg"].shape == (2, 2, 10, 12) and out["heatmap"].shape == (2, 3, 10, 12)
    assert torch.all(head.heatmap[-1].bias == -2.19)


def _heatmap_biases(model):
    return torch.cat([h.heatmap[-1].bias.detach() for h in model.pts_bbox_head.task_heads])


def test_default_init_applies_prior_and_authors_init_skips_it():
    torch.manual_seed(0)
    model = MODELS.build(tiny_model_cfg())
    model.init_weights()
    assert torch.allclose(_heatmap_biases(model), torch.tensor(-2.19))
    authors = MODELS.build(tiny_model_cfg(authors_init=True))
    default_conv = authors.pts_backbone.blocks[0][0].weight.detach().clone()
    authors.init_weights()
    assert not torch.allclose(_heatmap_biases(authors), torch.tensor(-2.19))  # ref §20: the prior is dead
    assert torch.equal(authors.pts_backbone.blocks[0][0].weight, default_conv)  # no Kaiming re-init
    # The ConvModule equivalents are Kaiming-normal (fan_out) from construction on, in both modes.
    conv = authors.pts_bbox_head.shared_conv.conv
    fan_out = conv.out_channels * conv.kernel_size[0] * conv.kernel_size[1]
    std = conv.weight.std().item()
    assert 0.6 * (2 / fan_out) ** 0.5 < std < 1.4 * (2 / fan_out) ** 0.5


def test_center_head_config_errors():
    coder = dict(type="CenterPointBBoxCoder", pc_range=[0, 0], out_size_factor=2, voxel_size=[0.16, 0.16],
                 code_size=7)
    tasks = [dict(num_class=1, class_names=["Car"])]
    with pytest.raises(ValueError, match="tasks must list"):
        CenterHead(in_channels=8, tasks=[], bbox_coder=coder)
    with pytest.raises(ValueError, match="num_class 2 != len"):
        CenterHead(in_channels=8, tasks=[dict(num_class=2, class_names=["Car"])], bbox_coder=coder)
    with pytest.raises(ValueError, match="common_heads must define"):
        CenterHead(in_channels=8, tasks=tasks, bbox_coder=coder, common_heads=dict(reg=(2, 2)))
    with pytest.raises(ValueError, match=r"nms_type must be one of \('circle', 'rotate'\)"):
        CenterHead(in_channels=8, tasks=tasks, bbox_coder=coder, test_cfg=dict(nms_type="bev", post_max_size=5))
    with pytest.raises(ValueError, match="nms_thr is required with nms_type='rotate'"):
        CenterHead(in_channels=8, tasks=tasks, bbox_coder=coder, test_cfg=dict(nms_type="rotate", post_max_size=5))
    with pytest.raises(ValueError, match="min_radius needs one value per task"):
        CenterHead(in_channels=8, tasks=tasks, bbox_coder=coder, test_cfg=dict(min_radius=[1, 2], post_max_size=5))
    with pytest.raises(ValueError, match="loss_gaussian.a has 2 values but the tasks name 1 classes"):
        CenterHead(in_channels=8, tasks=tasks, bbox_coder=coder, loss_gaussian=dict(type="BoxGaussianLoss", a=[3, 1]))
    train_cfg = dict(grid_size=[64, 64, 1], voxel_size=[0.16, 0.16, 5], out_size_factor=2,
                     point_cloud_range=[0, 0, -3, 10.24, 10.24, 2], gaussian_overlap=0.1, min_radius=2, max_objs=9)
    with pytest.raises(ValueError, match="code_weights needs 8 values"):
        CenterHead(in_channels=8, tasks=tasks, bbox_coder=coder, train_cfg=dict(train_cfg, code_weights=[1.0] * 10))
    with pytest.raises(ValueError, match=r"train_cfg is missing \['max_objs'\]"):
        CenterHead(in_channels=8, tasks=tasks, bbox_coder=coder,
                   train_cfg={k: v for k, v in train_cfg.items() if k != "max_objs"})
    head = CenterHead(in_channels=8, tasks=tasks, bbox_coder=coder)
    with pytest.raises(ValueError, match=r"x must have shape \[B, 8, H, W\]"):
        head(torch.randn(1, 4, 6, 6))
    with pytest.raises(ValueError, match="x must be one feature map .* got 2 levels"):
        head([torch.randn(1, 8, 6, 6)] * 2)
    with pytest.raises(ValueError, match="code_size = 9 needs a 'vel' branch"):
        CenterHead(in_channels=8, tasks=tasks, bbox_coder=dict(coder, code_size=9))
    with pytest.raises(ValueError, match="code_size must be 7 .* or 9"):
        CenterHead(in_channels=8, tasks=tasks, bbox_coder=dict(coder, code_size=8))

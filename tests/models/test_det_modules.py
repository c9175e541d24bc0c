"""SECOND, SECONDFPN, SeparateHead and CenterHead structure, initialisation and input errors."""
import pytest
import torch
from torch import nn

from rgd3d_plugin.models.backbones import SECOND
from rgd3d_plugin.models.heads import CenterHead, SeparateHead
from rgd3d_plugin.models.necks import SECONDFPN
from rgd3d_plugin.registry import MODELS

from det_helpers import tiny_model_cfg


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

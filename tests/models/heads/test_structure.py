"""SeparateHead's outputs and prior bias; CenterHead's construction and input errors."""
import pytest
import torch

from rgd3d_plugin.models.heads import CenterHead, SeparateHead


def test_separate_head_outputs_and_prior_bias():
    head = SeparateHead(in_channels=8, heads=dict(reg=(2, 2), heatmap=(3, 2)), head_conv=6, final_kernel=3)
    head.init_weights()
    out = head(torch.randn(2, 8, 10, 12))
    assert out["reg"].shape == (2, 2, 10, 12) and out["heatmap"].shape == (2, 3, 10, 12)
    assert torch.all(head.heatmap[-1].bias == -2.19)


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

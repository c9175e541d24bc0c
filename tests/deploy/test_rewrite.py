"""deploy/rewrite.py: the export's rewrites compute the detector's function (float64 against F.conv2d from the
definition), touch only a copy, and apply where their shapes fit."""
import pytest
import torch
import torch.nn.functional as F
from torch import nn

from rgd3d_plugin.deploy.rewrite import ProjectedConv2d, TapConv2d, rewrite_for_export
from rgd3d_plugin.precision import to_bf16_convolutions
from tests.deploy.helpers import DEMO_CONFIG, PILLAR_CONFIG
from tests.no_skip import skip_machine_lacks


@pytest.mark.parametrize("out_channels, bias", [(1, True), (2, True), (3, False), (8, True)])
@pytest.mark.parametrize("channels_last", [False, True])
def test_tap_convolution_equals_the_convolution(out_channels, bias, channels_last):
    torch.manual_seed(out_channels)
    conv = nn.Conv2d(16, out_channels, 3, padding=1, bias=bias).double()
    x = torch.randn(2, 16, 9, 7, dtype=torch.float64)  # odd, unequal sides: the borders and the tap offsets
    if channels_last:
        x = x.contiguous(memory_format=torch.channels_last)
    want = F.conv2d(x, conv.weight, conv.bias, padding=1)
    torch.testing.assert_close(TapConv2d(conv)(x), want, rtol=0, atol=1e-12)


def test_tap_convolution_refuses_other_convolutions():
    for conv in (nn.Conv2d(8, 9, 3, padding=1), nn.Conv2d(8, 2, 3, padding=1, stride=2), nn.Conv2d(8, 2, 1),
                 nn.Conv2d(8, 2, 3, padding=1, padding_mode="reflect"), nn.Conv2d(8, 2, 3, padding=2, dilation=2)):
        with pytest.raises(ValueError, match="TapConv2d needs a 3x3 convolution"):
            TapConv2d(conv)


@pytest.mark.parametrize("proj_bias, conv_bias", [(True, False), (False, True), (True, True)])
def test_projected_convolution_equals_projection_then_convolution(proj_bias, conv_bias):
    torch.manual_seed(0)
    proj = nn.Conv2d(12, 10, 1, bias=proj_bias).double()
    conv = nn.Conv2d(10, 6, 3, padding=1, bias=conv_bias).double()
    with torch.no_grad():
        if proj_bias:
            proj.bias.mul_(10)  # a large bias: the border, where only part of the window sees it, must be right
    x = torch.randn(2, 12, 8, 5, dtype=torch.float64)
    torch.testing.assert_close(ProjectedConv2d(proj, conv)(x), conv(proj(x)), rtol=0, atol=1e-11)
    with pytest.raises(ValueError, match="ProjectedConv2d needs a 1x1 convolution"):
        ProjectedConv2d(nn.Conv2d(12, 10, 3, padding=1), conv)


def _maps(detector, bev):
    with torch.no_grad():
        x = detector.pts_neck(detector.pts_backbone(bev))[0]
        if detector.pts_bev_proj is not None:
            x = detector.pts_bev_proj(x)
        return detector.pts_bbox_head(x)


@pytest.mark.parametrize("config", [DEMO_CONFIG, PILLAR_CONFIG], ids=["rgd3d", "pillar"])
def test_the_rewritten_copy_gives_the_head_maps_and_the_original_is_untouched(config):
    from rgd3d_plugin.apis import init_detector

    torch.manual_seed(0)
    detector = init_detector(str(config)).eval()
    before = {k: v.clone() for k, v in detector.state_dict().items()}
    rewritten = rewrite_for_export(detector)
    modules = list(rewritten.modules())
    assert sum(isinstance(m, ProjectedConv2d) for m in modules) == 1 and rewritten.pts_bev_proj is None
    assert sum(isinstance(m, TapConv2d) for m in modules) == 15  # 3 tasks x 5 box attributes
    assert not any(isinstance(m, (ProjectedConv2d, TapConv2d)) for m in detector.modules())
    assert detector.pts_bev_proj is not None
    assert all(torch.equal(v, before[k]) for k, v in detector.state_dict().items())
    bev = torch.randn(1, detector.pts_backbone.blocks[0][0].in_channels, 64, 64)
    want, got = _maps(detector, bev), _maps(rewritten, bev)
    for task_want, task_got in zip(want, got):
        for name in task_want:
            torch.testing.assert_close(task_got[name], task_want[name], rtol=1e-5, atol=1e-5)


def test_a_bf16_detector_only_changes_layout():
    from rgd3d_plugin.apis import init_detector
    from rgd3d_plugin.precision import bf16_supported

    if not bf16_supported(torch.device("cpu")):
        skip_machine_lacks("a CPU with native bf16")
    detector = to_bf16_convolutions(init_detector(str(DEMO_CONFIG)).eval())
    rewritten = rewrite_for_export(detector)
    assert not any(isinstance(m, (ProjectedConv2d, TapConv2d)) for m in rewritten.modules())
    assert rewritten.pts_bev_proj is not None
    weight = rewritten.pts_bbox_head.shared_conv.conv.weight
    assert weight.dtype == torch.bfloat16 and weight.is_contiguous(memory_format=torch.channels_last)

"""The detector's init_weights: the heatmap prior by default, the authors' skipped initialisation (ref §20)."""
import torch

from rgd3d_plugin.registry import MODELS
from tests.models.det_helpers import tiny_model_cfg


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

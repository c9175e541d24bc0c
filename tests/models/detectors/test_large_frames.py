"""A frame of 100,000 points beside an empty and a single-point frame trains and predicts through the
real RGD3D VoD layout (PGE's LFA + splat, SECOND, FPN, CenterHead) with memory linear in N (no N x N matrix)."""
import resource

import pytest
import torch
from mmengine.config import Config

from rgd3d_plugin.registry import MODELS
from tests import REPO_ROOT
from tests.models.det_helpers import make_sample, narrow_layers

CONFIGS = REPO_ROOT / "configs"
N_LARGE = 100_000


def _narrow_rgd3d_vod():
    cfg = Config.fromfile(str(CONFIGS / "_base_" / "models" / "rgd3d_vod.py")).model
    # GFA is exact attention: O(N) memory (flash kernel) but O(N^2) time, too slow for a test at 1e5 points.
    cfg.pts_voxel_encoder.gfa_cfg = None
    cfg.pts_voxel_encoder.out_channels = 16
    cfg.pts_middle_encoder.in_channels = 16
    cfg.pts_backbone.in_channels = 16
    narrow_layers(cfg)
    torch.manual_seed(0)
    model = MODELS.build(cfg)
    model.init_weights()
    return model


def _max_rss_bytes():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


@pytest.mark.slow
def test_hundred_thousand_points_train_and_predict_in_linear_memory():
    model = _narrow_rgd3d_vod()
    gen = torch.Generator().manual_seed(0)
    xyz = torch.rand(N_LARGE, 3, generator=gen) * torch.tensor([51.0, 51.0, 4.9]) + torch.tensor([0.1, -25.5, -2.95])
    large = torch.cat([xyz, torch.randn(N_LARGE, 4, generator=gen)], 1)
    one = torch.tensor([[5.0, 1.0, -0.5, -0.5, -0.2, 0.0, 0.0]])
    frames = [torch.zeros(0, 7), one, large]
    car = [10.0, 2.0, -1.5, 4.0, 1.8, 1.5, 0.3]
    samples = [make_sample([], []), make_sample([car], [0]), make_sample([car], [0])]
    before = _max_rss_bytes()
    model.train()
    data = model.data_preprocessor(dict(inputs=dict(points=frames), data_samples=samples), True)
    losses = model(**data, mode="loss")
    assert all(torch.isfinite(v) for v in losses.values()), losses
    sum(v for k, v in losses.items() if "loss" in k).backward()
    assert all(torch.isfinite(p.grad).all() for p in model.parameters() if p.grad is not None)
    model.eval()
    with torch.no_grad():
        data = model.data_preprocessor(dict(inputs=dict(points=frames), data_samples=samples), False)
        out = model(**data, mode="predict")
    assert out[0].pred_instances_3d.bboxes_3d.shape == (0, 7)
    assert all(torch.isfinite(s.pred_instances_3d.bboxes_3d).all() for s in out)
    # An N x N float32 matrix would be 40 GB; everything here must fit in a small multiple of the inputs.
    growth = _max_rss_bytes() - before
    assert growth < 3e9, f"peak memory grew by {growth / 1e9:.1f} GB"

"""LocalFeatureAggregation against a float64 loop written from the paper's equation."""
import pytest
import torch

from rgd3d_plugin.models.encoders.local_aggregation import LocalFeatureAggregation
from tests.models.encoder_helpers import random_frames, vod_frames


def lfa_loop(xyz, feats, batch, weight, bias, radius, reduce):
    """f(i) = reduce over {j in frame(i): ‖p_j − p_i‖ < r} of W [f_j, p_j − p_i] + b, in float64."""
    xyz, feats, weight, bias = (t.double() for t in (xyz, feats, weight, bias))
    out = []
    for i in range(xyz.shape[0]):
        values = []
        for j in range(xyz.shape[0]):
            if batch[j] == batch[i] and float(((xyz[j] - xyz[i]) ** 2).sum()) < radius ** 2:
                values.append(weight @ torch.cat([feats[j], xyz[j] - xyz[i]]) + bias)
        stacked = torch.stack(values)
        out.append(stacked.mean(0) if reduce == "mean" else stacked.max(0).values)
    return torch.stack(out)


@pytest.mark.parametrize("reduce", ["mean", "max"])
@pytest.mark.parametrize("backend", ["auto", "torch"])
def test_lfa_equals_loop_float64(reduce, backend):
    frames = random_frames([50, 40], extent=(1.5, 1.5, 0.4), dtype=torch.float64)
    pts = torch.cat(frames)
    batch = torch.repeat_interleave(torch.arange(2), torch.tensor([50, 40]))
    lfa = LocalFeatureAggregation(7, 16, radius=0.32, reduce=reduce, backend=backend).double()
    got = lfa(pts[:, :3], pts, batch)
    want = lfa_loop(pts[:, :3], pts, batch.tolist(), lfa.linear.weight, lfa.linear.bias, 0.32, reduce)
    torch.testing.assert_close(got, want, rtol=1e-10, atol=1e-10)


def test_lfa_float32_on_a_real_frame(vod_example):
    frame = vod_frames(vod_example)[0]
    batch = torch.zeros(frame.shape[0], dtype=torch.long)
    lfa = LocalFeatureAggregation(7, 64)
    got = lfa(frame[:, :3], frame, batch)
    want = lfa_loop(frame[:, :3], frame, batch.tolist(), lfa.linear.weight, lfa.linear.bias, 0.32, "mean")
    # float32 cancellation of W_p p_j − W_p p_i at |p| ≈ 50 m: a few 1e-6 absolute.
    torch.testing.assert_close(got.double(), want, rtol=1e-5, atol=2e-5)


def test_lfa_isolated_point_is_its_own_projection():
    pts = torch.tensor([[0.0, 0, 0, 1.0], [5.0, 5, 5, -2.0]])
    lfa = LocalFeatureAggregation(4, 3)
    got = lfa(pts[:, :3], pts, torch.zeros(2, dtype=torch.long))
    want = torch.nn.functional.linear(torch.cat([pts, torch.zeros(2, 3)], 1), lfa.linear.weight, lfa.linear.bias)
    torch.testing.assert_close(got, want)


def test_lfa_bad_options():
    with pytest.raises(ValueError, match="lfa_cfg.reduce must be one of"):
        LocalFeatureAggregation(7, 8, reduce="sum")
    with pytest.raises(ValueError, match="lfa_cfg.radius must be > 0"):
        LocalFeatureAggregation(7, 8, radius=0)

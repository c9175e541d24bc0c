"""GlobalFeatureAggregation: a float64 per-frame oracle, batched = frame by frame, frame independence."""
import math

import pytest
import torch

from rgd3d_plugin.models.encoders import frames as frame_layout
from rgd3d_plugin.models.encoders.global_aggregation import GlobalFeatureAggregation
from tests.models.encoder_helpers import random_frames


def layer_norm(x, norm):
    mean = x.mean(-1, keepdim=True)
    var = ((x - mean) ** 2).mean(-1, keepdim=True)
    return (x - mean) / torch.sqrt(var + norm.eps) * norm.weight + norm.bias


def linear(x, layer):
    return x @ layer.weight.T + layer.bias


def gfa_frame_oracle(f, gfa, heads=1, scale=1.0, residual="normed", out_proj=False):
    """One frame, written from the block's definition with explicit softmax and per-head loops."""
    x = linear(f, gfa.input_proj)
    xn = layer_norm(x, gfa.norm1)
    q, k, v = linear(xn, gfa.q_proj), linear(xn, gfa.k_proj), linear(xn, gfa.v_proj)
    d = x.shape[1] // heads
    outs = []
    for h in range(heads):
        cols = slice(h * d, (h + 1) * d)
        logits = (q[:, cols] @ k[:, cols].T) * (1 / math.sqrt(d) if scale is None else scale)
        weights = torch.exp(logits - logits.max(1, keepdim=True).values)
        outs.append((weights / weights.sum(1, keepdim=True)) @ v[:, cols])
    attn = torch.cat(outs, 1)
    if out_proj:
        attn = linear(attn, gfa.out_proj)
    h = attn + (xn if residual == "normed" else x)
    hidden = linear(layer_norm(h, gfa.norm2), gfa.ffn[0])
    hidden = 0.5 * hidden * (1 + torch.erf(hidden / math.sqrt(2)))
    return linear(hidden, gfa.ffn[2]) + h


@pytest.mark.parametrize("options", [
    dict(),  # the authors' block
    dict(num_heads=4, qk_scale=None, residual="input", out_proj=True),
    dict(num_heads=2, qk_scale=0.5),
])
@pytest.mark.parametrize("sizes", [[30, 0, 7, 1], [12, 12], [9]])  # ragged (empty, single) and equal
def test_gfa_batched_equals_per_frame_oracle(options, sizes):
    frames = random_frames(sizes, dtype=torch.float64)
    gfa = GlobalFeatureAggregation(7, 16, **options).double()
    got = gfa(torch.cat(frames), frame_layout.from_list(frames, 7))
    kwargs = dict(heads=options.get("num_heads", 1), scale=options.get("qk_scale", 1.0),
                  residual=options.get("residual", "normed"), out_proj=options.get("out_proj", False))
    want = torch.cat([gfa_frame_oracle(f, gfa, **kwargs) for f in frames if len(f)])
    torch.testing.assert_close(got, want, rtol=1e-9, atol=1e-9)


def test_gfa_frames_never_attend_across():
    frames = random_frames([20, 12, 9], seed=1)
    gfa = GlobalFeatureAggregation(7, 16)
    base = gfa(torch.cat(frames), frame_layout.from_list(frames, 7))
    changed = [frames[0], random_frames([25], seed=7)[0], frames[2]]  # frame 1 replaced, and longer
    out = gfa(torch.cat(changed), frame_layout.from_list(changed, 7))
    torch.testing.assert_close(out[:20], base[:20], rtol=1e-6, atol=1e-6)
    torch.testing.assert_close(out[45:], base[32:], rtol=1e-6, atol=1e-6)


def test_gfa_packed_unsorted_equals_list():
    frames = random_frames([10, 5, 8], seed=2)
    gfa = GlobalFeatureAggregation(7, 8)
    packed = torch.cat(frames)
    batch = torch.repeat_interleave(torch.arange(3), torch.tensor([10, 5, 8]))
    perm = torch.randperm(23, generator=torch.Generator().manual_seed(0))
    want = gfa(packed, frame_layout.from_list(frames, 7))
    got = gfa(packed[perm], frame_layout.from_packed(packed[perm], batch[perm], 3, 7))
    torch.testing.assert_close(got, want[perm], rtol=1e-6, atol=1e-6)


def test_gfa_empty_batch_and_bad_options():
    gfa = GlobalFeatureAggregation(7, 8)
    out = gfa(torch.zeros(0, 7), frame_layout.from_list([torch.zeros(0, 7), torch.zeros(0, 7)], 7))
    assert out.shape == (0, 8)
    with pytest.raises(ValueError, match="num_heads = 3 must divide out_channels = 8"):
        GlobalFeatureAggregation(7, 8, num_heads=3)
    with pytest.raises(ValueError, match="gfa_cfg.residual must be one of"):
        GlobalFeatureAggregation(7, 8, residual="raw")


@pytest.mark.slow
def test_gfa_memory_is_linear_in_points():
    """Forward + backward at N = 10,000 in a fresh process: far below one N × N float matrix (400 MB)."""
    import subprocess
    import sys
    code = ("import torch\n"
            "from rgd3d_plugin.models.encoders import frames as frame_layout\n"
            "from rgd3d_plugin.models.encoders.global_aggregation import GlobalFeatureAggregation\n"
            "gfa = GlobalFeatureAggregation(7, 64)\n"
            "pts = [torch.randn(10000, 7), torch.randn(3000, 7)]\n"
            "frames = frame_layout.from_list(pts, 7)\n"
            "def rss(field):\n"
            "    return next(int(l.split()[1]) for l in open('/proc/self/status') if l.startswith(field)) / 1024\n"
            "open('/proc/self/clear_refs', 'w').write('5')\n"
            "base = rss('VmRSS')\n"
            "gfa(torch.cat(pts), frames).sum().backward()\n"
            "print(rss('VmHWM') - base)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert float(out.stdout.strip().splitlines()[-1]) < 150  # MB

"""SECONDFPN's structure and input errors, and its values against a float64 deconv / conv / BatchNorm / ReLU
oracle written from the definitions."""
import pytest
import torch
import torch.nn.functional as F
from torch import nn

from rgd3d_plugin.models.necks import SECONDFPN
from tests.models.batch_norm_oracle import BN_EPS, batch_norm, randomise_batch_norms

# float64 keeps 2.2e-16 relative per operation; each level is one deconv (or conv) of at most 32 channels, then
# BatchNorm and ReLU, and the two computations were measured to differ by at most 8e-16 of the map's max.
# TOL (relative to the max) leaves six orders of margin, while the deconv's kernel read transposed moves the map
# by 0.66 of its max (test_the_oracle_tells_a_flipped_deconv_kernel_apart).
TOL = 1e-9
# The feature maps of SECOND with out_channels [8, 16, 32] and strides [2, 2, 2] on a [2, 16, 32, 48] BEV map.
LEVELS = [(2, 8, 16, 24), (2, 16, 8, 12), (2, 32, 4, 6)]


def test_second_fpn_shapes_and_structure():
    neck = SECONDFPN(in_channels=[8, 16, 32], out_channels=[4, 4, 4], upsample_strides=[1, 2, 4])
    (fused,) = neck([torch.randn(shape) for shape in LEVELS])
    assert fused.shape == (2, 12, 16, 24)
    deconvs = [m for m in neck.modules() if isinstance(m, nn.ConvTranspose2d)]
    assert [d.stride[0] for d in deconvs] == [1, 2, 4]  # a deconv even at stride 1 (ref §13)


def _deconv(x, weight, s):
    """ConvTranspose2d with kernel = stride = s from its definition: input cell (i, j) paints the s x s block
    (i * s + p, j * s + q) with sum_c x[b, c, i, j] * weight[c, o, p, q]. [B, C, H, W] -> [B, O, H s, W s]."""
    b, _, h, w = x.shape
    return torch.einsum("bcij,copq->boipjq", x, weight).reshape(b, weight.shape[1], h * s, w * s)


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
        ups.append(batch_norm(y, bn, training, eps)[0].clamp(min=0))
    return torch.cat(ups, dim=1)


NECKS = {  # the demo's (a deconv at every stride, ref §13) and mmdet3d CenterPoint-Pillar's (conv below 1)
    "deconv": dict(upsample_strides=[1, 2, 4], use_conv_for_no_stride=False, out_size=(16, 24)),
    "conv_below_1": dict(upsample_strides=[0.5, 1, 2], use_conv_for_no_stride=True, out_size=(8, 12)),
}


def _neck(neck_kind):
    torch.manual_seed(0)  # the convolutions keep torch's default init
    gen = torch.Generator().manual_seed(1)
    spec = NECKS[neck_kind]
    neck = SECONDFPN(in_channels=[8, 16, 32], out_channels=[4, 6, 8], upsample_strides=spec["upsample_strides"],
                     use_conv_for_no_stride=spec["use_conv_for_no_stride"])
    return (randomise_batch_norms(neck.double(), gen),
            [torch.randn(shape, generator=gen, dtype=torch.float64) for shape in LEVELS])


@pytest.mark.parametrize("neck_kind", sorted(NECKS))
@pytest.mark.parametrize("training", [False, True], ids=["eval", "train"])
def test_second_fpn_equals_the_float64_oracle(neck_kind, training):
    neck, feats = _neck(neck_kind)
    neck.train(training)
    with torch.no_grad():
        want_fused = _fpn_oracle(neck, feats, NECKS[neck_kind]["upsample_strides"], training)
        (fused,) = neck(feats)
    assert fused.shape == (2, 18) + NECKS[neck_kind]["out_size"]
    torch.testing.assert_close(fused, want_fused, rtol=0, atol=TOL * float(want_fused.abs().amax()))


@torch.no_grad()
def test_the_oracle_tells_a_flipped_deconv_kernel_apart():
    # The comparison above is not trivial: the deconv's s x s kernel read transposed moves the map far beyond TOL.
    neck, feats = _neck("deconv")
    neck.eval()
    strides = NECKS["deconv"]["upsample_strides"]
    fused = _fpn_oracle(neck, feats, strides, training=False)
    flipped = _fpn_oracle(neck, feats, strides, training=False, flip_kernel=True)
    assert float((flipped - fused).abs().amax()) > 1e-3 * float(fused.abs().amax())


def test_second_fpn_errors():
    neck = SECONDFPN(in_channels=[8, 16], out_channels=[4, 4], upsample_strides=[1, 2])
    with pytest.raises(ValueError, match="x must hold 2 feature maps"):
        neck([torch.randn(1, 8, 8, 8)])
    with pytest.raises(ValueError, match="upsampled maps differ"):
        neck([torch.randn(1, 8, 8, 8), torch.randn(1, 16, 8, 8)])

"""PointGaussianEncoder: authors' configs on real frames, call forms, invariances, gradients, bad input."""
import pytest
import torch

from rgd3d_plugin.models.encoders import PointGaussianEncoder
from rgd3d_plugin.models.encoders import frames as frame_layout
from rgd3d_plugin.registry import MODELS
from rgd3d_plugin.structures import Gaussians
from tests.models.encoder_helpers import (
    TJ4D_RANGE,
    VOD_RANGE,
    authors_encoder_cfg,
    random_frames,
    tj4d_frames,
    vod_frames,
)

SMALL_RANGE = [0.0, -3.0, -1.0, 6.0, 3.0, 2.0]


def scatter_for(pc_range, shape, channels=64):
    return MODELS.build(dict(type="GaussianSplatScatter", in_channels=channels, output_shape=shape,
                             point_cloud_range=pc_range))


def small_encoder(**kwargs):
    torch.manual_seed(0)
    return PointGaussianEncoder(7, 16, point_cloud_range=SMALL_RANGE, **kwargs)


def check_gaussians(g, points):
    n = sum(len(p) for p in points)
    assert isinstance(g, Gaussians) and g.batch_size == len(points)
    assert g.means.shape == (n, 3) and g.scales.shape == (n, 3) and g.rotations.shape == (n, 4)
    assert g.opacities.shape == (n,) and g.batch_idx.dtype == torch.long
    for t in (g.means, g.scales, g.rotations, g.opacities, g.features):
        assert torch.isfinite(t).all()


@pytest.mark.parametrize("dataset", ["vod", "tj4d"])
def test_authors_configs_run_on_real_frames(dataset, request):
    if dataset == "vod":
        frames, cfg = vod_frames(request.getfixturevalue("vod_example")), authors_encoder_cfg(7, VOD_RANGE, [320, 320])
    else:
        frames = tj4d_frames(request.getfixturevalue("tj4d_sample"))
        cfg = authors_encoder_cfg(8, TJ4D_RANGE, [496, 432])
    encoder = MODELS.build(cfg)
    assert encoder.point_cloud_range == cfg["pc_range"] and encoder.output_shape == cfg["output_shape"]
    assert encoder.attributes.linear.in_features == 3 + cfg["in_channels"] + 128  # ref §11: 138 / 139
    g = encoder(points=frames)
    check_gaussians(g, frames)
    assert torch.equal(g.means, torch.cat(frames)[:, :3])  # max_offset 0: the means are the points
    assert torch.equal(g.opacities, torch.ones_like(g.opacities))
    # σ(·)·max_scale with max_scale 1: in float32 the sigmoid reaches 0 and 1 exactly at large logits.
    assert ((g.scales >= 0) & (g.scales <= cfg["gaussian_cfg"]["max_scale"])).all()
    torch.testing.assert_close(g.rotations.norm(dim=1), torch.ones(len(g.means)))
    bev = scatter_for(cfg["pc_range"], cfg["output_shape"])(g, batch_size=len(frames))
    assert bev.shape == (len(frames), 64, *cfg["output_shape"]) and torch.isfinite(bev).all()
    assert all(bev[i].abs().sum() > 0 for i in range(len(frames)))


def test_call_forms_agree():
    frames = random_frames([40, 0, 25])
    encoder = small_encoder()
    by_list = encoder(points=frames)
    packed = torch.cat(frames)
    batch = torch.repeat_interleave(torch.arange(3), torch.tensor([40, 0, 25]))
    perm = torch.randperm(65, generator=torch.Generator().manual_seed(1))
    by_packed = encoder.encode(frame_layout.from_packed(packed[perm], batch[perm], 3, 7))
    for a, b in zip(by_list[:5], by_packed[:5]):
        torch.testing.assert_close(a[perm], b, rtol=1e-5, atol=1e-5)
    assert torch.equal(by_packed.batch_idx, batch[perm]) and by_packed.batch_size == 3


def voxels_of(frames, per_voxel=2):
    """Each frame's points, in order, as mmdet3d's padded voxels of up to `per_voxel` points (coors (b, 0, 0, j))."""
    features, num_points, coors = [], [], []
    for b, frame in enumerate(frames):
        for j, start in enumerate(range(0, len(frame), per_voxel)):
            rows = frame[start:start + per_voxel]
            features.append(torch.cat([rows, rows.new_zeros(per_voxel - len(rows), rows.shape[1])]))
            num_points.append(len(rows))
            coors.append([b, 0, 0, j])
    return torch.stack(features), torch.tensor(num_points, dtype=torch.int32), torch.tensor(coors, dtype=torch.int32)


def test_voxel_call_equals_the_points_call_and_takes_b_from_the_metas():
    frames = random_frames([31, 20, 0], seed=2)  # the last frame is empty: only the metas say B = 3
    encoder = small_encoder()
    by_points = encoder(points=frames)
    voxels = voxels_of(frames)
    with_metas = encoder(*voxels, None, [dict(sample_idx=i) for i in range(3)])
    without = encoder(*voxels)  # VoxelNet's call: B = max(batch) + 1
    for a, b, c in zip(by_points[:6], with_metas[:6], without[:6]):
        assert torch.equal(a, b) and torch.equal(a, c)
    assert (by_points.batch_size, with_metas.batch_size, without.batch_size) == (3, 3, 2)


def test_point_order_within_a_frame_does_not_matter():
    frames = random_frames([60, 30], seed=3)
    encoder = small_encoder()
    perm = torch.randperm(60, generator=torch.Generator().manual_seed(2))
    base = encoder(points=frames)
    shuffled = encoder(points=[frames[0][perm], frames[1]])
    for a, b in zip(base[:5], shuffled[:5]):
        torch.testing.assert_close(a[:60][perm], b[:60], rtol=1e-5, atol=1e-5)
    scatter = scatter_for(SMALL_RANGE, (40, 40), 16)
    torch.testing.assert_close(scatter(base), scatter(shuffled), rtol=1e-4, atol=1e-5)  # distinct heights


def test_changing_one_frame_leaves_the_others():
    frames = random_frames([30, 20, 10], seed=4)
    encoder = small_encoder()
    base = encoder(points=frames)
    other = encoder(points=[frames[0], random_frames([35], seed=9)[0], frames[2]])
    torch.testing.assert_close(other.features[:30], base.features[:30], rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(other.features[65:], base.features[50:], rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("gaussian_cfg", [None, dict(max_offset=0.5, pred_opacities=True)])
def test_gradients_reach_every_parameter(gaussian_cfg):
    encoder = small_encoder(gaussian_cfg=gaussian_cfg)
    frames = random_frames([50, 30], seed=5)
    bev = scatter_for(SMALL_RANGE, (40, 40), 16)(encoder(points=frames))
    (bev * torch.randn_like(bev)).sum().backward()
    for name, param in encoder.named_parameters():
        assert param.grad is not None and torch.count_nonzero(param.grad) > 0, name
    rows = encoder.attributes.linear.weight.grad
    if gaussian_cfg is None:  # means are the points and opacity is 1: those rows get nothing
        assert torch.count_nonzero(rows[:3]) == 0 and torch.count_nonzero(rows[10]) == 0
    else:
        assert torch.count_nonzero(rows[:2]) > 0 and torch.count_nonzero(rows[10]) > 0


@pytest.mark.parametrize("lfa, gfa, width", [(None, None, 10), (dict(radius=0.5), None, 26), (None, True, 26),
                                             (dict(reduce="max"), dict(num_heads=4, qk_scale=None), 42)])
def test_ablation_variants_by_config(lfa, gfa, width):
    encoder = PointGaussianEncoder(7, 16, lfa_cfg=lfa, gfa_cfg=gfa)
    assert (encoder.lfa is None) == (lfa is None) and (encoder.gfa is None) == (gfa is None)
    assert encoder.attributes.linear.in_features == width
    check_gaussians(encoder(points=random_frames([12, 3])), [[0] * 12, [0] * 3])


def test_empty_frames_single_point_and_origin():
    encoder = small_encoder()
    all_empty = encoder(points=[torch.zeros(0, 7), torch.zeros(0, 7)])
    assert all_empty.means.shape == (0, 3) and all_empty.batch_size == 2
    bev = scatter_for(SMALL_RANGE, (20, 20), 16)(all_empty)
    assert bev.shape == (2, 16, 20, 20) and not bev.any()
    one = encoder(points=[torch.zeros(0, 7), torch.zeros(1, 7)])  # a single point at the sensor origin
    check_gaussians(one, [[], [0]])
    assert one.batch_idx.tolist() == [1]


@pytest.mark.slow
def test_hundred_thousand_points_without_attention():
    """LFA + attributes + splat at N = 100,000 in one frame: pairs, not N × N (attention is O(N²) time)."""
    gen = torch.Generator().manual_seed(6)
    pts = torch.cat([torch.rand(100_000, 3, generator=gen) * torch.tensor([50.0, 50.0, 4.0])
                     - torch.tensor([0.0, 25.0, 2.0]), torch.randn(100_000, 4, generator=gen)], 1)
    encoder = PointGaussianEncoder(7, 8, gfa_cfg=None)
    g = encoder(points=[pts])
    bev = scatter_for(VOD_RANGE, (320, 320), 8)(g)
    bev.sum().backward()
    assert torch.isfinite(bev).all() and encoder.lfa.linear.weight.grad is not None


def packed(encoder, points, batch_idx, batch_size=None):
    return encoder.encode(frame_layout.from_packed(points, batch_idx, batch_size, encoder.in_channels))


VOXELS = torch.zeros(4, 3, 7)  # M = 4 voxels of P = 3 rows


@pytest.mark.parametrize("call, error, match", [
    (lambda e: e(points=[torch.zeros(5, 6)]), ValueError,
     r"points\[0\] must have shape \[N, C\] = \[N, 7\] \(C = in_channels\), got \[5, 6\]"),
    (lambda e: e(points=[torch.zeros(5, 7, dtype=torch.long)]), TypeError,
     r"points\[0\] must be float32, float64, float16 or bfloat16, got torch.int64"),
    (lambda e: e(points=[torch.zeros(5, 7), torch.zeros(5, 7, device="meta")]), ValueError,
     r"points\[1\] is on meta but points\[0\] is on cpu"),
    (lambda e: e(points=[torch.zeros(5, 7), torch.zeros(5, 7, dtype=torch.float64)]), TypeError,
     r"points\[1\] must be float32, the dtype of points\[0\], got torch.float64"),
    (lambda e: e(points=[]), ValueError, "the list of frames is empty"),
    (lambda e: e(points="points"), TypeError, "points must be a list of per-frame tensors"),
    (lambda e: e([torch.zeros(5, 7)]), TypeError, r"the voxel call needs .*go in as encoder\(points=\[\.\.\.\]\)"),
    (lambda e: e(VOXELS, points=[torch.zeros(5, 7)]), TypeError, "not both"),
    (lambda e: packed(e, torch.zeros(5, 7), torch.zeros(4, dtype=torch.long)), ValueError,
     r"batch_idx must have shape \[N\] = \[5\], got \[4\]"),
    (lambda e: packed(e, torch.zeros(5, 7), torch.zeros(5, 1, dtype=torch.long)), ValueError,
     r"batch_idx must have shape \[N\] = \[5\], got \[5, 1\]"),
    (lambda e: packed(e, torch.zeros(5, 7), torch.full((5,), 3), 2), ValueError,
     r"batch_idx must lie in \[0, batch_size = 2\)"),
    (lambda e: packed(e, torch.zeros(5, 7), torch.zeros(5)), TypeError,
     "batch_idx must be int32 or int64, got torch.float32"),
    (lambda e: e(VOXELS, torch.ones(4, dtype=torch.int32)), TypeError, "the voxel call needs features"),
    (lambda e: e(VOXELS, torch.ones(3, dtype=torch.int32), torch.zeros(4, 4, dtype=torch.int32)), ValueError,
     r"num_points must have shape \[M\] = \[4\], got \[3\]"),
    (lambda e: e(VOXELS, torch.ones(4, dtype=torch.int32), torch.zeros(4, 3, dtype=torch.int32)), ValueError,
     r"coors must have shape \[M, 4\] = \[4, 4\] \(batch, z, y, x\), got \[4, 3\]"),
])
def test_bad_input_names_the_argument(call, error, match):
    with pytest.raises(error, match=match):
        call(small_encoder())


def test_bad_config():
    with pytest.raises(ValueError, match="in_channels must be an int >= 3"):
        PointGaussianEncoder(2)
    with pytest.raises(ValueError, match="not both"):
        PointGaussianEncoder(7, point_cloud_range=VOD_RANGE, pc_range=VOD_RANGE)
    with pytest.raises(TypeError):
        PointGaussianEncoder(7, lfa_cfg=dict(radius=0.3, neighbours=8))


def test_cpu_forward_is_bitwise_deterministic():
    encoder = small_encoder()
    frames = random_frames([80, 40], seed=8)
    first, second = encoder(points=frames), encoder(points=frames)
    for a, b in zip(first[:5], second[:5]):
        assert torch.equal(a, b)

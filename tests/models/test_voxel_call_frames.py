"""On every real sample frame, PGE + GaussianSplatScatter give the same BEV map in mmdet3d's voxel call as with raw
points, although voxelization reorders the points (the splat's order is the Gaussians' own, ref §12).

The frames go through the dataset configs' own test pipelines (normalisation, TJ4D's duplicate merging, the strict
range filter); the encoder and scatter are the authors' configs with a seeded random initialisation.
"""

import torch
import torch.nn.functional as F
from mmengine.config import Config

from rgd3d_plugin.ops.bev_gaussian_projection import project_gaussians_bev
from rgd3d_plugin.ops.bev_gaussian_splat_ref import rasterize_bev_ref
from rgd3d_plugin.registry import MODELS, TRANSFORMS
from tests import REPO_ROOT

CONFIGS = REPO_ROOT / "configs" / "_base_"
BATCH = 4  # frames per call: a TJ4D map of 4 frames is 4 x 64 x 496 x 432 floats (220 MB)


def pipeline_frames(dataset, paths):
    """The points of each frame after the dataset's test pipeline, up to packing, as float32 tensors."""
    cfg = Config.fromfile(str(CONFIGS / "datasets" / f"{dataset}.py"))
    steps = [TRANSFORMS.build(step) for step in cfg.test_pipeline if step["type"] != "Pack3DDetInputs"]
    frames = []
    for path in paths:
        results = dict(lidar_path=str(path))
        for step in steps:
            results = step(results)
        frames.append(torch.from_numpy(results["points"]))
    return frames


def encoder_and_scatter(dataset):
    model = Config.fromfile(str(CONFIGS / "models" / f"rgd3d_{dataset}.py")).model
    torch.manual_seed(0)
    encoder = MODELS.build(model.pts_voxel_encoder).eval()
    scatter = MODELS.build(model.pts_middle_encoder).eval()
    return encoder, scatter


def voxel_call_gaussians(encoder, frames):
    """mmdet3d 1.x: hard-voxelize each frame into pillars, prepend the frame index to coors, encode with
    (voxels, num_points, coors, img_feats, metas). The pillars cover the whole range and hold up to 256 points, so
    nothing is dropped (checked). Returns the Gaussians (points in voxel order) and coors."""
    pcr = encoder.point_cloud_range
    voxel_layer = MODELS.build(dict(type="Voxelization", voxel_size=[0.16, 0.16, pcr[5] - pcr[2]],
                                    point_cloud_range=pcr, max_num_points=256, max_voxels=100_000)).eval()
    voxels, coors, num_points = [], [], []
    for i, frame in enumerate(frames):
        v, c, n = voxel_layer(frame)
        voxels.append(v)
        coors.append(F.pad(c, (1, 0), value=i))
        num_points.append(n)
    voxels, coors, num_points = torch.cat(voxels), torch.cat(coors), torch.cat(num_points)
    assert int(num_points.sum()) == sum(len(f) for f in frames) and int(num_points.max()) < 256
    metas = [dict(sample_idx=i) for i in range(len(frames))]
    return encoder(voxels, num_points, coors, None, metas), coors


def voxel_call(encoder, scatter, frames):
    """The voxel call's BEV map: the scatter gets coors and a 0-dim tensor batch size, as from mmdet3d."""
    gaussians, coors = voxel_call_gaussians(encoder, frames)
    return scatter(gaussians, coors, coors[-1, 0] + 1)


def assert_voxel_call_equals_raw_points(dataset, paths):
    frames = pipeline_frames(dataset, paths)
    # Points at one position (VoD has a few: 3 of one frame's 207): the encoder orders them by their features and
    # the splat keeps their input order, which the voxel call keeps too (one pillar, filled in input order).
    encoder, scatter = encoder_and_scatter(dataset)
    worst = 0.0
    with torch.no_grad():
        for start in range(0, len(frames), BATCH):
            chunk = frames[start:start + BATCH]
            raw = scatter(encoder(points=chunk), batch_size=len(chunk))
            voxel = voxel_call(encoder, scatter, chunk)
            assert voxel.shape == raw.shape == (len(chunk), 64, *scatter.output_shape)
            scale = float(raw.abs().amax())
            assert scale > 1.0  # a real map, not zeros
            # The encoder works in a fixed order of the points and the splat in a fixed order of the Gaussians, so
            # both calls do the same arithmetic and the maps agree bit for bit here. The check allows 1e-5 of the
            # map's max, about 80 float32 ulps (eps 1.2e-7): relative, since rounding scales with the values and
            # the seeded random weights set the map's scale; room for a BLAS whose rounding follows memory layout.
            # It still fails for the ~1.5e-3 of input-order compositing (test below), and for Gaussians that
            # differ by rounding alone: one alpha crossing alpha_min moved frame 070085 by 2.6e-4 of its max
            # before the encoder fixed its order.
            worst = max(worst, float((voxel - raw).abs().amax()) / scale)
    assert worst <= 1e-5, f"voxel call vs raw points: max |difference| / max |map| = {worst:.2e}"


def test_all_41_tj4d_frames(tj4d_sample):
    paths = sorted((tj4d_sample / "training" / "velodyne").glob("*.bin"))
    assert len(paths) == 41
    assert_voxel_call_equals_raw_points("tj4d", paths)


def test_all_3_vod_frames(vod_example):
    paths = sorted((vod_example / "radar" / "training" / "velodyne").glob("*.bin"))
    assert len(paths) == 3
    assert_voxel_call_equals_raw_points("vod", paths)


def input_order_map(gaussians, scatter):
    """The map as the splat made it before ref §12's order: equal heights composited in the order given."""
    height, width = scatter.output_shape
    kwargs = {k: v for k, v in scatter.splat_kwargs.items() if k in ("alpha_min", "alpha_max", "t_min")}
    means2d, cov2d = project_gaussians_bev(gaussians.means, gaussians.scales, gaussians.rotations,
                                           scatter.bev_range, scatter.output_shape, scatter.splat_kwargs["eps2d"])
    # Order keys whose x is the position in the input: ties in z then follow the input order.
    position = torch.arange(len(gaussians.means), dtype=gaussians.means.dtype)
    keys = torch.stack([position, torch.zeros_like(position), gaussians.means[:, 2]], 1)
    return rasterize_bev_ref(means2d, cov2d, gaussians.opacities, gaussians.features, keys, gaussians.batch_idx,
                             gaussians.batch_size, height, width, **kwargs)


def test_input_order_would_fail_the_tolerance(tj4d_sample):
    # The equality above is not trivial. In frames 070106 and 070107 the voxel call hands equal-height points over
    # in another relative order (in the other 39 it happens to keep it), and compositing equal heights in input
    # order, as the splat did before ref §12's order, made the two calls differ by about 1.5e-3 of the map's max.
    paths = [tj4d_sample / "training" / "velodyne" / f"{name}.bin" for name in ("070106", "070107")]
    frames = pipeline_frames("tj4d", paths)
    assert int(torch.unique(frames[0][:, 2], return_counts=True)[1].max()) >= 5  # points sharing a height
    encoder, scatter = encoder_and_scatter("tj4d")
    with torch.no_grad():
        raw = input_order_map(encoder(points=frames), scatter)
        voxel = input_order_map(voxel_call_gaussians(encoder, frames)[0], scatter)
    assert float((voxel - raw).abs().amax()) / float(raw.abs().amax()) > 1e-4


def test_encoder_gaussians_do_not_depend_on_point_order(vod_example):
    # What makes the two calls agree bit for bit: each point's Gaussian is the same whatever the order of the points
    # of its frame, and comes back at the point's input position.
    frames = pipeline_frames("vod", sorted((vod_example / "radar" / "training" / "velodyne").glob("*.bin")))
    perms = [torch.randperm(len(f), generator=torch.Generator().manual_seed(i)) for i, f in enumerate(frames)]
    encoder, _ = encoder_and_scatter("vod")
    with torch.no_grad():
        given = encoder(points=frames)
        shuffled = encoder(points=[f[p] for f, p in zip(frames, perms)])
    offsets = torch.tensor([0] + [len(f) for f in frames]).cumsum(0)[:-1]
    back = torch.argsort(torch.cat([p + o for p, o in zip(perms, offsets)]))  # shuffled position of each point
    for name in ("means", "scales", "rotations", "opacities", "features", "batch_idx"):
        assert torch.equal(getattr(shuffled, name)[back], getattr(given, name)), name
    assert torch.equal(given.means, torch.cat(frames)[:, :3])  # input order kept (the means are the points)

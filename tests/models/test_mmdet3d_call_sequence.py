"""Both encoder/scatter pairs driven through mmdet3d's MVXTwoStageDetector call sequence."""
import torch
import torch.nn.functional as F

from rgd3d_plugin.registry import MODELS
from tests.models.encoder_helpers import VOD_RANGE, authors_encoder_cfg, vod_frames

VOXEL_LAYER = dict(type="Voxelization", voxel_size=[0.16, 0.16, 5], point_cloud_range=VOD_RANGE,
                   max_num_points=32, max_voxels=(16000, 40000))
PILLAR_PAIR = (dict(type="PillarFeatureNet", in_channels=7, feat_channels=[64], with_distance=False,
                    voxel_size=[0.16, 0.16, 5], point_cloud_range=VOD_RANGE, legacy=False),
               dict(type="PointPillarsScatter", in_channels=64, output_shape=[320, 320]))
GAUSSIAN_PAIR = (authors_encoder_cfg(7, VOD_RANGE, [320, 320]),
                 dict(type="GaussianSplatScatter", in_channels=64, output_shape=[320, 320],
                      point_cloud_range=VOD_RANGE))


def mmdet3d_extract_pts_feat(voxel_layer, voxel_encoder, middle_encoder, points):
    """mmdet3d 1.x: voxelize each frame, pad coors with the frame index, encode, scatter with a tensor B."""
    voxels, coors, num_points = [], [], []
    for i, frame in enumerate(points):
        v, c, n = voxel_layer(frame)
        voxels.append(v)
        coors.append(F.pad(c, (1, 0), mode="constant", value=i))
        num_points.append(n)
    voxels, coors, num_points = torch.cat(voxels), torch.cat(coors), torch.cat(num_points)
    metas = [dict(sample_idx=i) for i in range(len(points))]
    voxel_features = voxel_encoder(voxels, num_points, coors, None, metas)
    batch_size = coors[-1, 0] + 1  # a 0-dim tensor, as mmdet3d passes it
    return middle_encoder(voxel_features, coors, batch_size), num_points


def test_pillar_pair_in_the_mmdet3d_sequence(vod_example):
    frames = vod_frames(vod_example)
    torch.manual_seed(0)
    encoder, scatter = (MODELS.build(cfg).eval() for cfg in PILLAR_PAIR)
    bev, num_points = mmdet3d_extract_pts_feat(MODELS.build(VOXEL_LAYER).eval(), encoder, scatter, frames)
    assert bev.shape == (3, 64, 320, 320)
    # Every occupied cell holds its pillar's feature, every other cell is 0.
    voxels, coors, num = MODELS.build(VOXEL_LAYER).eval()(frames[1])
    feats = encoder(voxels, num, F.pad(coors, (1, 0)))
    cells = coors.long()
    torch.testing.assert_close(bev[1][:, cells[:, 1], cells[:, 2]].T, feats)
    assert torch.count_nonzero(bev[1].abs().sum(0)) == len(cells)


def test_gaussian_pair_in_the_mmdet3d_sequence_equals_raw_points(vod_example):
    frames = vod_frames(vod_example)
    torch.manual_seed(0)
    encoder, scatter = (MODELS.build(cfg) for cfg in GAUSSIAN_PAIR)
    bev, num_points = mmdet3d_extract_pts_feat(MODELS.build(VOXEL_LAYER).eval(), encoder, scatter, frames)
    assert int(num_points.sum()) == sum(len(f) for f in frames)  # no point was dropped
    raw = scatter(encoder(points=frames), batch_size=len(frames))
    assert bev.shape == raw.shape == (3, 64, 320, 320)
    torch.testing.assert_close(bev, raw, rtol=1e-4, atol=1e-4)
    assert raw.abs().amax() > 0.1

# The CenterPoint-Pillar baseline at the demo's size: configs/demo/rgd3d_demo.py with the pillar encoder pair
# (hard voxelisation + PillarFeatureNet + PointPillarsScatter) instead of PGE + splatting, and no Box Gaussian
# Loss, as configs/centerpoint_pillar/centerpoint_pillar_vod.py does for the full model. Used by the demo for
# the feature-map comparison (the paper's Fig. 5) and by `tools/benchmark.py --compare`.
_base_ = ['./rgd3d_demo.py']

point_cloud_range = _base_.point_cloud_range  # the dataset base's (configs/_base_/datasets/vod.py)
voxel_size = [0.4, 0.4, 5]
grid_size = [128, 128, 1]
feat = 32

model = dict(
    data_preprocessor=dict(type='Det3DDataPreprocessor', voxel=True, voxel_layer=dict(
        max_num_points=10, voxel_size=voxel_size, point_cloud_range=point_cloud_range,
        max_voxels=(16000, 40000))),
    pts_voxel_encoder=dict(_delete_=True, type='PillarFeatureNet', in_channels=7, feat_channels=[feat],
                           with_distance=False, voxel_size=voxel_size, point_cloud_range=point_cloud_range),
    pts_middle_encoder=dict(_delete_=True, type='PointPillarsScatter', in_channels=feat,
                            output_shape=[grid_size[1], grid_size[0]]),
    pts_bbox_head=dict(loss_gaussian=None))

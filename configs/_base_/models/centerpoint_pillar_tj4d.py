# CenterPoint-Pillar baseline (the paper's Table 4 (a)): the RadarGaussianDet3D network with the pillar
# encoder pair instead of PGE + splatting, no Box Gaussian Loss, and the working initialisation.
_base_ = ['./rgd3d_tj4d.py']
# Dunder names stay local to this file (mmengine drops them), so they never clash with the dataset base.
__point_cloud_range = _base_.point_cloud_range  # the dataset base's, through rgd3d_tj4d.py
__voxel_size = [0.16, 0.16, 6]

model = dict(
    authors_init=False,
    # 10 points per pillar and (16000, 40000) pillars: the PointPillars radar settings of the VoD devkit.
    data_preprocessor=dict(type='Det3DDataPreprocessor', voxel=True, voxel_layer=dict(
        max_num_points=10, voxel_size=__voxel_size, point_cloud_range=__point_cloud_range,
        max_voxels=(16000, 40000))),
    pts_voxel_encoder=dict(_delete_=True, type='PillarFeatureNet', in_channels=8, feat_channels=[64],
                           with_distance=False, voxel_size=__voxel_size, point_cloud_range=__point_cloud_range),
    pts_middle_encoder=dict(_delete_=True, type='PointPillarsScatter', in_channels=64, output_shape=[496, 432]),
    pts_bbox_head=dict(loss_gaussian=None, bgl_xy_in_cells=False))

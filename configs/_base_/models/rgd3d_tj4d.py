# RadarGaussianDet3D on TJ4DRadSet with the authors' values (docs/reference-implementation.md,
# ref §9-§20).
# The model reads the dataset base's point_cloud_range (written there once, ref §1), so it is the base's base.
# Dunder names stay local to this file (mmengine drops them), so they never clash with the dataset base.
_base_ = ['../datasets/tj4d.py']
__point_cloud_range = _base_.point_cloud_range
__voxel_size = [0.16, 0.16, 6]  # BEV pixel; the z entry is unused
__grid_size = [432, 496, 1]  # (x cells, y cells, z)
__out_size_factor = 2  # the head works at 0.32 m cells, H = 248, W = 216

model = dict(
    type='RadarGaussianDet3D',
    data_preprocessor=dict(type='Det3DDataPreprocessor'),
    # ref §20: the authors' init_weights is a no-op (no -2.19 heatmap prior, no Kaiming initialisers).
    authors_init=True,
    pts_voxel_encoder=dict(
        type='PointGaussianEncoder', in_channels=8, out_channels=64, point_cloud_range=__point_cloud_range,
        lfa_cfg=dict(radius=0.32, reduce='mean'), gfa_cfg=True,
        gaussian_cfg=dict(max_offset=0.0, max_scale=1.0, pred_opacities=False)),
    pts_middle_encoder=dict(type='GaussianSplatScatter', in_channels=64, output_shape=[496, 432],
                            point_cloud_range=__point_cloud_range),
    pts_backbone=dict(type='SECOND', in_channels=64, out_channels=[64, 128, 256], layer_nums=[3, 5, 5],
                      layer_strides=[2, 2, 2], norm_cfg=dict(type='BN', eps=1e-3, momentum=0.01)),
    pts_neck=dict(type='SECONDFPN', in_channels=[64, 128, 256], out_channels=[128, 128, 128],
                  upsample_strides=[1, 2, 4], norm_cfg=dict(type='BN', eps=1e-3, momentum=0.01),
                  use_conv_for_no_stride=False),
    pts_bev_proj=dict(in_channels=384, out_channels=384),
    pts_bbox_head=dict(
        type='CenterHead',
        in_channels=384,
        tasks=[dict(num_class=1, class_names=['Car']), dict(num_class=1, class_names=['Pedestrian']),
               dict(num_class=1, class_names=['Cyclist']), dict(num_class=1, class_names=['Truck'])],
        common_heads=dict(reg=(2, 2), height=(1, 2), dim=(3, 2), rot=(2, 2)),
        share_conv_channel=64,
        bbox_coder=dict(type='CenterPointBBoxCoder', post_center_range=[-5, -45, -7, 75, 45, 5],
                        max_num=350, score_threshold=0.1, out_size_factor=__out_size_factor,
                        voxel_size=__voxel_size[:2], pc_range=__point_cloud_range[:2], code_size=7),
        separate_head=dict(type='SeparateHead', init_bias=-2.19, final_kernel=3),
        loss_cls=dict(type='GaussianFocalLoss', reduction='mean'),
        loss_bbox=dict(type='L1Loss', reduction='mean', loss_weight=0.25),
        # The authors' TJ4D config has no scale factors, i.e. a = 1 for every class (ref §17), although
        # the paper's text says a = 3 for Car and Truck (a=[3.0, 1.0, 1.0, 3.0] follows the text).
        loss_gaussian=dict(type='BoxGaussianLoss', a=1.0, loss_weight=1.0),
        # ref §18: the authors' BGL takes the x, y offsets in 0.32 m cells.
        bgl_xy_in_cells=True,
        norm_bbox=True),
    train_cfg=dict(pts=dict(
        point_cloud_range=__point_cloud_range, grid_size=__grid_size, voxel_size=__voxel_size,
        out_size_factor=__out_size_factor, dense_reg=1, gaussian_overlap=0.1, max_objs=500, min_radius=2,
        code_weights=[1.0] * 8)),
    # ref §19: circle NMS on squared centre distances per task, at most 83 boxes each. score_threshold,
    # post_center_limit_range and pre_max_size are the authors' values; behind the coder's equal score and
    # range filters and its 350 candidates they change nothing here, and act when edited.
    test_cfg=dict(pts=dict(
        nms_type='circle', min_radius=[4, 0.3, 0.85, 12], post_max_size=83, score_threshold=0.1,
        post_center_limit_range=[-5, -45, -7, 75, 45, 5], pre_max_size=1000)))

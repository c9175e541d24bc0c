# View-of-Delft, 5-scan accumulated radar, as the authors train and evaluate it.
# The authors' values: docs/reference-implementation.md §1, §3, §5, §7, §26.
# Prepare with `python tools/create_data.py vod --root-path data/vod` (docs/datasets_prepare.md).
# data_root is the create_data out dir; override it in every loader, e.g.
#   --cfg-options train_dataloader.dataset.data_root=DIR val_dataloader.dataset.data_root=DIR
#   test_dataloader.dataset.data_root=DIR
dataset_type = 'VoDDataset'
data_root = 'data/vod/'
info_prefix = 'vod_radar_5_scans'  # create_data's info name for --radar-scans 5 (the default)
class_names = ['Car', 'Pedestrian', 'Cyclist']
metainfo = dict(classes=class_names)
point_cloud_range = [0, -25.6, -3, 51.2, 25.6, 2]  # ref §1
# ref §3, verbatim: x, y, z, RCS, v_r, v_r_compensated, time (time left raw)
point_norm_mean = [0, 0, 0, -12.339, -2.818, 0.037, 0]
point_norm_std = [1, 1, 1, 13.240, 1.926, 1.929, 1]
load_points = dict(type='LoadPointsFromFile', coord_type='LIDAR', load_dim=7, use_dim=7,
                   norm_mean=point_norm_mean, norm_std=point_norm_std)

train_pipeline = [  # ref §5
    load_points,
    dict(type='LoadAnnotations3D', with_bbox_3d=True, with_label_3d=True),
    dict(type='GlobalRotScaleTrans', rot_range=[-0.3925, 0.3925], scale_ratio_range=[0.95, 1.05],
         translation_std=[0, 0, 0]),
    dict(type='RandomFlip3D', flip_ratio_bev_horizontal=0.5, flip_ratio_bev_vertical=0.0),
    dict(type='PointsRangeFilter', point_cloud_range=point_cloud_range),
    dict(type='ObjectRangeFilter', point_cloud_range=point_cloud_range),
    dict(type='ObjectNameFilter', classes=class_names),
    dict(type='PointShuffle'),
    dict(type='Pack3DDetInputs', keys=['points', 'gt_bboxes_3d', 'gt_labels_3d']),
]
test_pipeline = [  # ref §7 (MultiScaleFlipAug3D at scale 1 without flips is the identity)
    load_points,
    dict(type='PointsRangeFilter', point_cloud_range=point_cloud_range),
    dict(type='Pack3DDetInputs', keys=['points']),
]

# The loaders collate with mmengine's default, pseudo_collate; not written here, because from a
# `rgd3d_plugin::` base mmengine would hand the base's `_scope_` to it as an argument.
train_dataloader = dict(
    batch_size=8,  # ref §5
    num_workers=0,  # the authors load in the main process (ref §5)
    persistent_workers=False,
    sampler=dict(type='DefaultSampler', shuffle=True),
    dataset=dict(type=dataset_type, data_root=data_root, ann_file=info_prefix + '_infos_train.pkl',
                 metainfo=metainfo, pipeline=train_pipeline, test_mode=False, filter_empty_gt=True))
val_dataloader = dict(
    batch_size=1,  # the authors' test batch (ref §7); any size gives the same predictions
    num_workers=0,
    persistent_workers=False,
    drop_last=False,
    sampler=dict(type='DefaultSampler', shuffle=False),
    # VoD's test split has no labels: the authors validate and test on val (ref §1)
    dataset=dict(type=dataset_type, data_root=data_root, ann_file=info_prefix + '_infos_val.pkl',
                 metainfo=metainfo, pipeline=test_pipeline, test_mode=True))
test_dataloader = val_dataloader

# The metric reads eval_ann_info, calib, image_shape and sample_idx from each sample's metainfo.
# vod_devkit_1_0_3: the devkit version behind the paper's numbers (ref §26)
val_evaluator = dict(type='VoDMetric', vod_devkit_1_0_3=True)
test_evaluator = val_evaluator

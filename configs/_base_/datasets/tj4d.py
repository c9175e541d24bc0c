# TJ4DRadSet, as the authors train and evaluate it.
# The authors' values: docs/reference-implementation.md §1, §3, §5-§7.
# Prepare with `python tools/create_data.py tj4d --root-path data/tj4d` (docs/datasets_prepare.md).
# data_root is the create_data out dir; override it in every loader, e.g.
#   --cfg-options train_dataloader.dataset.data_root=DIR val_dataloader.dataset.data_root=DIR
#   test_dataloader.dataset.data_root=DIR
dataset_type = 'TJ4DDataset'
data_root = 'data/tj4d/'
info_prefix = 'tj4d'
class_names = ['Car', 'Pedestrian', 'Cyclist', 'Truck']
metainfo = dict(classes=class_names)
point_cloud_range = [0, -39.68, -4, 69.12, 39.68, 2]  # ref §1
# ref §3, verbatim: X, Y, Z, V_r, Range, Power, Alpha, Beta
point_norm_mean = [0, 0, 0, -6.569, 86.196, 10.526, -1.093, -0.347]
point_norm_std = [1, 1, 1, 1.496, 70.192, 3.643, 20.438, 3.902]
load_points = dict(type='LoadPointsFromFile', coord_type='LIDAR', load_dim=8, use_dim=8,
                   norm_mean=point_norm_mean, norm_std=point_norm_std)
remove_duplicates = dict(type='RemoveDuplicatePoints', atol=1e-4)  # ref §6, train and test

train_pipeline = [  # ref §5
    load_points,
    remove_duplicates,
    dict(type='LoadAnnotations3D', with_bbox_3d=True, with_label_3d=True),
    dict(type='GlobalRotScaleTrans', rot_range=[0, 0], scale_ratio_range=[0.95, 1.05],
         translation_std=[0, 0, 0]),
    dict(type='RandomFlip3D', flip_ratio_bev_horizontal=0.5, flip_ratio_bev_vertical=0.0),
    dict(type='PointsRangeFilter', point_cloud_range=point_cloud_range),
    dict(type='ObjectRangeFilter', point_cloud_range=point_cloud_range),
    dict(type='ObjectNameFilter', classes=class_names),
    dict(type='PointShuffle'),
    dict(type='Pack3DDetInputs', keys=['points', 'gt_bboxes_3d', 'gt_labels_3d']),
]
test_pipeline = [  # ref §7
    load_points,
    remove_duplicates,
    dict(type='PointsRangeFilter', point_cloud_range=point_cloud_range),
    dict(type='Pack3DDetInputs', keys=['points']),
]

# The loaders collate with mmengine's default, pseudo_collate; not written here, because from a
# `rgd3d_plugin::` base mmengine would hand the base's `_scope_` to it as an argument.
train_dataloader = dict(
    batch_size=8,  # ref §5
    num_workers=0,
    persistent_workers=False,
    sampler=dict(type='DefaultSampler', shuffle=True),
    dataset=dict(type=dataset_type, data_root=data_root, ann_file=info_prefix + '_infos_train.pkl',
                 metainfo=metainfo, pipeline=train_pipeline, test_mode=False, filter_empty_gt=True))
val_dataloader = dict(
    batch_size=1,  # the authors' test batch (ref §7)
    num_workers=0,
    persistent_workers=False,
    drop_last=False,
    sampler=dict(type='DefaultSampler', shuffle=False),
    # the authors validate on test (ref §1)
    dataset=dict(type=dataset_type, data_root=data_root, ann_file=info_prefix + '_infos_test.pkl',
                 metainfo=metainfo, pipeline=test_pipeline, test_mode=True))
test_dataloader = val_dataloader

# The metric reads eval_ann_info, calib, image_shape and sample_idx from each sample's metainfo.
val_evaluator = dict(type='TJ4DMetric')
test_evaluator = val_evaluator

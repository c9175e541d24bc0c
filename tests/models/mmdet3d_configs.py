"""Model configs copied from mmdet3d 1.4's shipped configs, with this plugin's type names, and the state-dict
layout that mmdet3d's modules give them, derived from mmdet3d's module structure (its source), not by
running it."""
import copy

# configs/_base_/models/centerpoint_pillar02_second_secfpn_nus.py with the point cloud range of
# configs/centerpoint/centerpoint_pillar02_second_secfpn_8xb4-cyclic-20e_nus-3d.py filled in; 'CenterPoint'
# becomes RadarGaussianDet3D, the other types get the `rgd3d_plugin.` prefix, the losses stay `mmdet.`.
NUS_RANGE = [-51.2, -51.2, -5.0, 51.2, 51.2, 3.0]
NUS_VOXEL = [0.2, 0.2, 8]
CENTERPOINT_PILLAR = dict(
    type='rgd3d_plugin.RadarGaussianDet3D',
    data_preprocessor=dict(
        type='rgd3d_plugin.Det3DDataPreprocessor', voxel=True,
        voxel_layer=dict(max_num_points=20, voxel_size=NUS_VOXEL, max_voxels=(30000, 40000),
                         point_cloud_range=NUS_RANGE)),
    pts_voxel_encoder=dict(
        type='rgd3d_plugin.PillarFeatureNet', in_channels=5, feat_channels=[64], with_distance=False,
        voxel_size=(0.2, 0.2, 8), norm_cfg=dict(type='BN1d', eps=1e-3, momentum=0.01), legacy=False,
        point_cloud_range=NUS_RANGE),
    pts_middle_encoder=dict(type='rgd3d_plugin.PointPillarsScatter', in_channels=64, output_shape=(512, 512)),
    pts_backbone=dict(
        type='rgd3d_plugin.SECOND', in_channels=64, out_channels=[64, 128, 256], layer_nums=[3, 5, 5],
        layer_strides=[2, 2, 2], norm_cfg=dict(type='BN', eps=1e-3, momentum=0.01),
        conv_cfg=dict(type='Conv2d', bias=False)),
    pts_neck=dict(
        type='rgd3d_plugin.SECONDFPN', in_channels=[64, 128, 256], out_channels=[128, 128, 128],
        upsample_strides=[0.5, 1, 2], norm_cfg=dict(type='BN', eps=1e-3, momentum=0.01),
        upsample_cfg=dict(type='deconv', bias=False), use_conv_for_no_stride=True),
    pts_bbox_head=dict(
        type='rgd3d_plugin.CenterHead',
        in_channels=sum([128, 128, 128]),
        tasks=[
            dict(num_class=1, class_names=['car']),
            dict(num_class=2, class_names=['truck', 'construction_vehicle']),
            dict(num_class=2, class_names=['bus', 'trailer']),
            dict(num_class=1, class_names=['barrier']),
            dict(num_class=2, class_names=['motorcycle', 'bicycle']),
            dict(num_class=2, class_names=['pedestrian', 'traffic_cone']),
        ],
        common_heads=dict(reg=(2, 2), height=(1, 2), dim=(3, 2), rot=(2, 2), vel=(2, 2)),
        share_conv_channel=64,
        bbox_coder=dict(
            type='rgd3d_plugin.CenterPointBBoxCoder', post_center_range=[-61.2, -61.2, -10.0, 61.2, 61.2, 10.0],
            max_num=500, score_threshold=0.1, out_size_factor=4, voxel_size=NUS_VOXEL[:2], code_size=9,
            pc_range=NUS_RANGE[:2]),
        separate_head=dict(type='rgd3d_plugin.SeparateHead', init_bias=-2.19, final_kernel=3),
        loss_cls=dict(type='mmdet.GaussianFocalLoss', reduction='mean'),
        loss_bbox=dict(type='mmdet.L1Loss', reduction='mean', loss_weight=0.25),
        norm_bbox=True),
    train_cfg=dict(pts=dict(
        grid_size=[512, 512, 1], voxel_size=NUS_VOXEL, out_size_factor=4, dense_reg=1, gaussian_overlap=0.1,
        max_objs=500, min_radius=2, code_weights=[1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.2, 0.2],
        point_cloud_range=NUS_RANGE)),
    test_cfg=dict(pts=dict(
        post_center_limit_range=[-61.2, -61.2, -10.0, 61.2, 61.2, 10.0], max_per_img=500, max_pool_nms=False,
        min_radius=[4, 12, 10, 1, 0.85, 0.175], score_threshold=0.1, pc_range=[-51.2, -51.2], out_size_factor=4,
        voxel_size=NUS_VOXEL[:2], nms_type='rotate', pre_max_size=1000, post_max_size=83, nms_thr=0.2)))


def centerpoint_pillar(nms_type='rotate'):
    """The config above; 'circle' is centerpoint_pillar02_second_secfpn_head-circlenms_8xb4-cyclic-20e_nus-3d."""
    cfg = copy.deepcopy(CENTERPOINT_PILLAR)
    cfg['test_cfg']['pts']['nms_type'] = nms_type
    return cfg


# configs/_base_/models/pointpillars_hv_secfpn_kitti.py: the parts this plugin re-implements.
KITTI_RANGE = [0, -39.68, -3, 69.12, 39.68, 1]
POINTPILLARS_PARTS = dict(
    data_preprocessor=dict(
        type='rgd3d_plugin.Det3DDataPreprocessor', voxel=True,
        voxel_layer=dict(max_num_points=32, point_cloud_range=KITTI_RANGE, voxel_size=[0.16, 0.16, 4],
                         max_voxels=(16000, 40000))),
    voxel_encoder=dict(type='rgd3d_plugin.PillarFeatureNet', in_channels=4, feat_channels=[64], with_distance=False,
                       voxel_size=[0.16, 0.16, 4], point_cloud_range=KITTI_RANGE),
    middle_encoder=dict(type='rgd3d_plugin.PointPillarsScatter', in_channels=64, output_shape=[496, 432]),
    backbone=dict(type='rgd3d_plugin.SECOND', in_channels=64, layer_nums=[3, 5, 5], layer_strides=[2, 2, 2],
                  out_channels=[64, 128, 256]),
    neck=dict(type='rgd3d_plugin.SECONDFPN', in_channels=[64, 128, 256], upsample_strides=[1, 2, 4],
              out_channels=[128, 128, 128]))

_BN = ("weight", "bias", "running_mean", "running_var", "num_batches_tracked")


def _bn(prefix, c):
    return {f"{prefix}.{k}": (() if k == "num_batches_tracked" else (c,)) for k in _BN}


def pfn_layout(cfg):
    """mmdet3d's PillarFeatureNet: pfn_layers.i = PFNLayer(norm = BN1d, linear = Linear without bias)."""
    widths = [cfg["in_channels"] + 6 + cfg.get("with_distance", False)] + list(cfg["feat_channels"])
    keys = {}
    for i in range(len(widths) - 1):
        units = widths[i + 1] if i == len(widths) - 2 else widths[i + 1] // 2
        keys.update(_bn(f"pfn_layers.{i}.norm", units))
        keys[f"pfn_layers.{i}.linear.weight"] = (units, widths[i])
    return keys


def second_layout(cfg):
    """mmdet3d's SECOND: blocks.i = Sequential(conv, BN, ReLU, (conv, BN, ReLU) x layer_nums[i])."""
    keys, c_in = {}, cfg["in_channels"]
    bias = cfg.get("conv_cfg", dict(type="Conv2d", bias=False)).get("bias", True)  # nn.Conv2d's default: True
    for i, (c_out, num) in enumerate(zip(cfg["out_channels"], cfg["layer_nums"])):
        for j in range(num + 1):
            keys[f"blocks.{i}.{3 * j}.weight"] = (c_out, c_in if j == 0 else c_out, 3, 3)
            if bias:
                keys[f"blocks.{i}.{3 * j}.bias"] = (c_out,)
            keys.update(_bn(f"blocks.{i}.{3 * j + 1}", c_out))
        c_in = c_out
    return keys


def second_fpn_layout(cfg):
    """mmdet3d's SECONDFPN: deblocks.i = Sequential(deconv (k = s) or conv (k = 1 / s), BN, ReLU)."""
    keys = {}
    for i, (c_in, c_out, s) in enumerate(zip(cfg["in_channels"], cfg["out_channels"], cfg["upsample_strides"])):
        if s > 1 or (s == 1 and not cfg.get("use_conv_for_no_stride", False)):
            keys[f"deblocks.{i}.0.weight"] = (c_in, c_out, int(s), int(s))  # ConvTranspose2d: [in, out, k, k]
        else:
            k = int(round(1 / s))
            keys[f"deblocks.{i}.0.weight"] = (c_out, c_in, k, k)
        keys.update(_bn(f"deblocks.{i}.1", c_out))
    return keys


def center_head_layout(cfg):
    """mmdet3d's CenterHead: shared_conv = ConvModule(conv, bn); task_heads.t.<name> = Sequential(
    ConvModule x (num_conv - 1), Conv2d with bias)."""
    share = cfg.get("share_conv_channel", 64)
    final = cfg.get("separate_head", {}).get("final_kernel", 1)
    head_conv = cfg.get("separate_head", {}).get("head_conv", 64)
    keys = {"shared_conv.conv.weight": (share, cfg["in_channels"], 3, 3)}
    keys.update(_bn("shared_conv.bn", share))
    for t, task in enumerate(cfg["tasks"]):
        heads = dict(cfg["common_heads"], heatmap=(task["num_class"], cfg.get("num_heatmap_convs", 2)))
        for name, (out, num_conv) in heads.items():
            c_in = share
            for k in range(num_conv - 1):
                keys[f"task_heads.{t}.{name}.{k}.conv.weight"] = (head_conv, c_in, final, final)
                keys.update(_bn(f"task_heads.{t}.{name}.{k}.bn", head_conv))
                c_in = head_conv
            keys[f"task_heads.{t}.{name}.{num_conv - 1}.weight"] = (out, c_in, final, final)
            keys[f"task_heads.{t}.{name}.{num_conv - 1}.bias"] = (out,)
    return keys


def detector_layout(cfg):
    """The state dict of mmdet3d's CenterPoint built from `cfg` (no parameters in the preprocessor, the
    scatter or the losses)."""
    keys = {}
    for prefix, part, layout in (("pts_voxel_encoder", "pts_voxel_encoder", pfn_layout),
                                 ("pts_backbone", "pts_backbone", second_layout),
                                 ("pts_neck", "pts_neck", second_fpn_layout),
                                 ("pts_bbox_head", "pts_bbox_head", center_head_layout)):
        keys.update({f"{prefix}.{k}": v for k, v in layout(cfg[part]).items()})
    return keys

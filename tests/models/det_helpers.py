"""Small building blocks shared by the detector tests (a tiny BEV encoder stands in for PGE / pillars)."""
import copy

import torch
from mmengine.config import Config
from mmengine.structures import InstanceData
from torch import nn

from rgd3d_plugin.registry import MODELS
from rgd3d_plugin.structures import Det3DDataSample


@MODELS.register_module(name="TestDetTinyPointEncoder", force=True)
class TinyPointEncoder(nn.Module):
    """Per-point Linear; returns (features [N, C], batch_idx [N], xy [N, 2]) for the tiny scatter."""

    def __init__(self, in_channels: int, out_channels: int):
        super().__init__()
        self.linear = nn.Linear(in_channels, out_channels)

    def forward(self, points):
        feats = self.linear(torch.cat(points)) if points else self.linear.weight.new_zeros(0, 0)
        batch_idx = torch.cat([torch.full((p.shape[0],), i, dtype=torch.long) for i, p in enumerate(points)])
        return feats, batch_idx, torch.cat(points)[:, :2]


@MODELS.register_module(name="TestDetTinyScatter", force=True)
class TinyScatter(nn.Module):
    """Sums point features into BEV cells of `voxel_size` over `pc_range`; [B, C, H, W]."""

    def __init__(self, in_channels: int, grid: tuple, pc_range: list, voxel_size: float):
        super().__init__()
        self.c, self.w, self.h = in_channels, grid[0], grid[1]
        self.pc_range, self.voxel_size = pc_range, voxel_size

    def forward(self, enc, coors=None, batch_size=None):
        feats, batch_idx, xy = enc
        ix = ((xy[:, 0] - self.pc_range[0]) / self.voxel_size).long().clamp(0, self.w - 1)
        iy = ((xy[:, 1] - self.pc_range[1]) / self.voxel_size).long().clamp(0, self.h - 1)
        out = feats.new_zeros(batch_size, self.h * self.w, self.c)
        out.index_put_((batch_idx, iy * self.w + ix), feats, accumulate=True)
        return out.view(batch_size, self.h, self.w, self.c).permute(0, 3, 1, 2).contiguous()


PC_RANGE = [0.0, -5.12, -3.0, 10.24, 5.12, 2.0]
VOXEL = [0.16, 0.16, 5.0]
GRID = [64, 64, 1]


def tiny_model_cfg(in_channels=4, loss_gaussian=True, bgl_xy_in_cells=False, authors_init=False):
    """A 64 x 64 BEV detector with two tasks (Car; Pedestrian + Cyclist)."""
    return dict(
        type="RadarGaussianDet3D",
        authors_init=authors_init,
        pts_voxel_encoder=dict(type="TestDetTinyPointEncoder", in_channels=in_channels, out_channels=8),
        pts_middle_encoder=dict(type="TestDetTinyScatter", in_channels=8, grid=GRID[:2], pc_range=PC_RANGE,
                                voxel_size=VOXEL[0]),
        pts_backbone=dict(type="SECOND", in_channels=8, out_channels=[8, 16], layer_nums=[1, 1],
                          layer_strides=[2, 2]),
        pts_neck=dict(type="SECONDFPN", in_channels=[8, 16], out_channels=[8, 8], upsample_strides=[1, 2]),
        pts_bev_proj=dict(in_channels=16, out_channels=12),
        pts_bbox_head=dict(
            type="CenterHead", in_channels=12,
            tasks=[dict(num_class=1, class_names=["Car"]), dict(num_class=2, class_names=["Pedestrian", "Cyclist"])],
            common_heads=dict(reg=(2, 2), height=(1, 2), dim=(3, 2), rot=(2, 2)), share_conv_channel=8,
            bbox_coder=dict(type="CenterPointBBoxCoder", pc_range=PC_RANGE[:2], out_size_factor=2,
                            voxel_size=VOXEL[:2], post_center_range=[-1, -6, -5, 11, 6, 4], max_num=50,
                            score_threshold=0.1, code_size=7),
            separate_head=dict(type="SeparateHead", init_bias=-2.19, final_kernel=3, head_conv=8),
            loss_gaussian=dict(type="BoxGaussianLoss", a=[3.0, 1.0, 1.0]) if loss_gaussian else None,
            bgl_xy_in_cells=bgl_xy_in_cells),
        train_cfg=dict(pts=dict(grid_size=GRID, voxel_size=VOXEL, out_size_factor=2, point_cloud_range=PC_RANGE,
                                gaussian_overlap=0.1, min_radius=2, max_objs=50, code_weights=[1.0] * 8)),
        test_cfg=dict(pts=dict(min_radius=[4, 0.3], post_max_size=20, nms_type="circle")))


def narrow_layers(cfg, width=16):
    """Keeps a model config's grid, encoder and head layout; 16-channel backbone, neck and head (in place)."""
    cfg.pts_backbone.update(out_channels=[width] * 3, layer_nums=[1, 1, 1])
    cfg.pts_neck.update(in_channels=[width] * 3, out_channels=[width] * 3)
    cfg.pts_bev_proj = dict(in_channels=3 * width, out_channels=width)
    cfg.pts_bbox_head.update(in_channels=width, share_conv_channel=width, separate_head=dict(
        type="SeparateHead", init_bias=-2.19, final_kernel=3, head_conv=width))
    return cfg


def make_sample(boxes, labels, idx="000"):
    sample = Det3DDataSample(metainfo=dict(sample_idx=idx))
    sample.gt_instances_3d = InstanceData(bboxes_3d=torch.as_tensor(boxes, dtype=torch.float32).reshape(-1, 7),
                                          labels_3d=torch.as_tensor(labels, dtype=torch.long).reshape(-1))
    return sample


def random_points(n, gen, c=4):
    pts = torch.rand(n, c, generator=gen)
    pts[:, 0] *= 10.0
    pts[:, 1] = pts[:, 1] * 10.0 - 5.0
    return pts


def load_real_frame(training_dir, frame_id, num_features, class_names, pc_range):
    """One KITTI-layout frame as (points [N, C] float32 inside pc_range, Det3DDataSample with GT in range).

    Uses the datasets engineer's readers and the shared box conversion; boxes are the radar frame's
    (x, y, z_bottom, dx, dy, dz, yaw); classes not in `class_names` are dropped.
    """
    import numpy as np

    from rgd3d_plugin.datasets.kitti_io import read_calib, read_label, read_points
    from rgd3d_plugin.structures.boxes import camera_to_radar_boxes

    points = read_points(str(training_dir / "velodyne" / f"{frame_id}.bin"), num_features)
    lo, hi = np.array(pc_range[:3]), np.array(pc_range[3:])
    points = points[((points[:, :3] > lo) & (points[:, :3] < hi)).all(axis=1)]
    calib = read_calib(str(training_dir / "calib" / f"{frame_id}.txt"))
    annos = read_label(str(training_dir / "label_2" / f"{frame_id}.txt"))
    keep = np.isin(annos["name"], class_names)
    boxes = camera_to_radar_boxes(annos["location"][keep], annos["dimensions"][keep], annos["rotation_y"][keep],
                                  calib)
    labels = np.array([class_names.index(n) for n in annos["name"][keep]], dtype=np.int64)
    in_range = ((boxes[:, 0] > pc_range[0]) & (boxes[:, 0] < pc_range[3]) & (boxes[:, 1] > pc_range[1])
                & (boxes[:, 1] < pc_range[4]))
    sample = make_sample(boxes[in_range], labels[in_range], idx=frame_id)
    return torch.from_numpy(points), sample


def small_config_model(cfg_path, pc_range, voxel, grid, tasks=None, min_radius=None, bgl_a=None, channels=16):
    """A config's model on another range / grid with `channels`-wide layers; same components and losses.

    Args:
        cfg_path: a model config (PointGaussianEncoder or PillarFeatureNet encoder).
        pc_range, voxel, grid: the new point cloud range, BEV pixel (3 values) and (x, y, 1) grid (multiples
            of 8).
        tasks, min_radius: optional new head tasks and their circle-NMS radii.
        bgl_a: when given and the model has a BGL: this `a` with metric (not cell-unit) offsets.
        channels: width of the encoder output, backbone, neck and head.
    """
    model = copy.deepcopy(Config.fromfile(str(cfg_path)).model)
    c = channels
    enc = model.pts_voxel_encoder
    enc.point_cloud_range = pc_range
    if enc.type == "PointGaussianEncoder":
        enc.out_channels = c
        model.pts_middle_encoder.update(in_channels=c, point_cloud_range=pc_range)
    else:
        enc.update(feat_channels=[c], voxel_size=voxel)
        model.pts_middle_encoder.in_channels = c
        model.data_preprocessor.voxel_layer.update(voxel_size=voxel, point_cloud_range=pc_range)
    model.pts_middle_encoder.output_shape = [grid[1], grid[0]]
    model.pts_backbone.update(in_channels=c, out_channels=[c, 2 * c, 2 * c], layer_nums=[1, 1, 1])
    model.pts_neck.update(in_channels=[c, 2 * c, 2 * c], out_channels=[c, c, c])
    model.pts_bev_proj = dict(in_channels=3 * c, out_channels=2 * c)
    head = model.pts_bbox_head
    head.update(in_channels=2 * c, share_conv_channel=c,
                separate_head=dict(type="SeparateHead", init_bias=-2.19, final_kernel=3, head_conv=c))
    if tasks is not None:
        head.tasks = tasks
        model.test_cfg.pts.min_radius = min_radius
    head.bbox_coder.update(pc_range=pc_range[:2], voxel_size=voxel[:2])
    if head.loss_gaussian is not None and bgl_a is not None:
        head.loss_gaussian.a = bgl_a
        head.bgl_xy_in_cells = False
    model.train_cfg.pts.update(point_cloud_range=pc_range, grid_size=grid, voxel_size=voxel)
    model.authors_init = False
    torch.manual_seed(0)
    built = MODELS.build(model)
    built.init_weights()
    return built

"""mmdet3d's own shipped configs, adapted to the real radar frames, and the encoder swap.

Adaptation (nothing else of the shipped configs changes):
- CenterPoint-Pillar (nuScenes lidar, 5 point features, 102.4 m square) on View-of-Delft: 7 point features
  (x, y, z, RCS, v_r, v_r compensated, time), the VoD range [0, -25.6, -3, 51.2, 25.6, 2] and one 5 m tall
  pillar (voxel 0.2 x 0.2 x 5 m, so a 256 x 256 BEV and a 64 x 64 head at the shipped stride 4). The six
  nuScenes tasks, velocity head and losses stay: VoD Car / Cyclist / Pedestrian train `car` / `bicycle` /
  `pedestrian`, with zero velocity targets.
- PointPillars (KITTI lidar, 4 features, Car) on TJ4DRadSet: 8 point features (x, y, z, V_r, range, power,
  alpha, beta) and the TJ4D z range [-4, 2] (voxel height 6 m); the x / y range, BEV and anchors are KITTI's.
"""
import copy
import hashlib
import pathlib

from mmengine.config import Config, ConfigDict

from tests.interop.interop_frames import TJ4D_RANGE, VOD_RANGE

CENTERPOINT = "mmdet3d::centerpoint/centerpoint_pillar02_second_secfpn_head-circlenms_8xb4-cyclic-20e_nus-3d.py"
POINTPILLARS = "mmdet3d::pointpillars/pointpillars_hv_secfpn_8xb6-160e_kitti-3d-car.py"
NUSCENES_CLASSES = ["car", "truck", "construction_vehicle", "bus", "trailer", "barrier", "motorcycle", "bicycle",
                    "pedestrian", "traffic_cone"]
VOD_CLASSES = ["Car", "Cyclist", "Pedestrian"]
VOD_TO_NUSCENES = [NUSCENES_CLASSES.index(c) for c in ("car", "bicycle", "pedestrian")]
CENTERPOINT_VOXEL = [0.2, 0.2, 5.0]
CENTERPOINT_BEV = [256, 256]
POINTPILLARS_VOXEL = [0.16, 0.16, 6.0]
POINTPILLARS_BEV = [496, 432]


def load_config(base: str, tmp_dir: pathlib.Path, body: str = "") -> Config:
    """Config.fromfile of a file `_base_ = [base]` + body written in tmp_dir (how a user's config starts)."""
    path = pathlib.Path(tmp_dir) / f"config_{hashlib.sha1((base + body).encode()).hexdigest()[:12]}.py"
    path.write_text(f"_base_ = [{base!r}]\n{body}")
    return Config.fromfile(str(path))


def centerpoint_on_vod(cfg: Config) -> dict:
    """The CenterPoint-Pillar model dict of `cfg`, adapted to VoD radar frames (a copy)."""
    model = copy.deepcopy(cfg.model.to_dict())
    bev = CENTERPOINT_BEV
    model["data_preprocessor"]["voxel_layer"].update(point_cloud_range=VOD_RANGE, voxel_size=CENTERPOINT_VOXEL)
    model["pts_voxel_encoder"].update(in_channels=7, voxel_size=CENTERPOINT_VOXEL, point_cloud_range=VOD_RANGE)
    model["pts_middle_encoder"].update(output_shape=bev)
    post_range = [VOD_RANGE[0] - 10, VOD_RANGE[1] - 10, -10.0, VOD_RANGE[3] + 10, VOD_RANGE[4] + 10, 10.0]
    model["pts_bbox_head"]["bbox_coder"].update(pc_range=VOD_RANGE[:2], voxel_size=CENTERPOINT_VOXEL[:2],
                                                post_center_range=post_range)
    model["train_cfg"]["pts"].update(grid_size=[bev[1], bev[0], 1], voxel_size=CENTERPOINT_VOXEL,
                                     point_cloud_range=VOD_RANGE)
    model["test_cfg"]["pts"].update(pc_range=VOD_RANGE[:2], voxel_size=CENTERPOINT_VOXEL[:2],
                                    post_center_limit_range=post_range)
    return model


def pointpillars_on_tj4d(cfg: Config) -> dict:
    """The PointPillars model dict of `cfg`, adapted to TJ4D radar frames (a copy)."""
    model = copy.deepcopy(cfg.model.to_dict())
    model["data_preprocessor"]["voxel_layer"].update(point_cloud_range=TJ4D_RANGE, voxel_size=POINTPILLARS_VOXEL)
    model["voxel_encoder"].update(in_channels=8, voxel_size=POINTPILLARS_VOXEL, point_cloud_range=TJ4D_RANGE)
    return model


def gaussian_pair(in_channels: int, point_cloud_range, output_shape) -> tuple:
    """The PGE + GaussianSplatScatter entries that replace PillarFeatureNet + PointPillarsScatter."""
    return (dict(type="rgd3d_plugin.PointGaussianEncoder", in_channels=in_channels, out_channels=64,
                 point_cloud_range=list(point_cloud_range)),
            dict(type="rgd3d_plugin.GaussianSplatScatter", in_channels=64, output_shape=list(output_shape),
                 point_cloud_range=list(point_cloud_range)))


def with_gaussian_pair(model: dict, encoder_key: str, scatter_key: str) -> dict:
    """`model` with its pillar encoder pair swapped for PGE + splatting at the same range and BEV (a copy)."""
    model = copy.deepcopy(model)
    pillar = model[encoder_key]
    encoder, scatter = gaussian_pair(pillar["in_channels"], pillar["point_cloud_range"],
                                     model[scatter_key]["output_shape"])
    model[encoder_key], model[scatter_key] = encoder, scatter
    return model


def plugin_type(cfg: dict) -> dict:
    """The same config dict with its top-level type looked up in the plugin's scope."""
    cfg = copy.deepcopy(cfg)
    cfg["type"] = f"rgd3d_plugin.{cfg['type'].split('.')[-1]}"
    return cfg


def build_in_mmdet3d_scope(cfg: dict):
    """MODELS.build of mmdet3d under its default scope 'mmdet3d', as mmdet3d's Runner builds a config
    (a ConfigDict: mmdet3d reads some entries as attributes, e.g. `train_cfg.pts`)."""
    from mmdet3d.registry import MODELS
    from mmengine.registry import DefaultScope

    with DefaultScope.overwrite_default_scope("mmdet3d"):
        return MODELS.build(ConfigDict(copy.deepcopy(cfg)))

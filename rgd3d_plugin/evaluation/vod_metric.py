"""VoDMetric: the View-of-Delft protocol as an mmengine metric."""
from typing import Optional, Sequence

from rgd3d_plugin.registry import METRICS

from .kitti_metric import KittiStyleMetric


@METRICS.register_module()
class VoDMetric(KittiStyleMetric):
    """VoD 3D and BEV AP (11-point, 40-pixel rule) over the entire area and the driving corridor.

    Keys (with the default prefix 'vod'): `vod/entire_area/Car_3d`, ..., `vod/entire_area/mAP_3d`,
    `vod/entire_area/mAP_bev`, and the same under `vod/roi/`. Select checkpoints with
    `save_best='vod/entire_area/mAP_3d'`.

    Args:
        pcd_limit_range: radar-frame range for the KITTI conversion (default: the authors' VoD range, ref §19).
        vod_devkit_1_0_3: reproduce vod-tudelft 1.0.3 (the paper's numbers) instead of the devkit
            repository's current semantics (ref §26).
        result_dir: write `<sample_idx>.txt` KITTI result files there.
        collect_device, prefix, collect_dir: see mmengine's BaseMetric.
    """

    default_prefix = "vod"
    # ref §19 / §24: the authors' VoD post_center_range, used as pcd_limit_range in the KITTI conversion
    DEFAULT_PCD_LIMIT_RANGE = (-5.0, -30.6, -6.0, 56.2, 30.6, 5.0)

    def __init__(self, pcd_limit_range: Sequence[float] = DEFAULT_PCD_LIMIT_RANGE,
                 vod_devkit_1_0_3: bool = False, result_dir: Optional[str] = None, collect_device: str = "cpu",
                 prefix: Optional[str] = None, collect_dir: Optional[str] = None) -> None:
        super().__init__("vod", pcd_limit_range, result_dir, dict(vod_devkit_1_0_3=vod_devkit_1_0_3),
                         collect_device, prefix, collect_dir)

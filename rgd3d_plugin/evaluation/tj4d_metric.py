"""TJ4DMetric: the authors' TJ4DRadSet protocol as an mmengine metric."""
from typing import Optional, Sequence

from rgd3d_plugin.registry import METRICS

from .kitti_metric import KittiStyleMetric


@METRICS.register_module()
class TJ4DMetric(KittiStyleMetric):
    """TJ4DRadSet 3D and BEV AP (41-sum / 40) at cumulative range levels, strict and loose overlaps.

    Keys (with the default prefix 'tj4d'): `tj4d/<Class>_<3d|bev>_<easy|moderate|hard>_<strict|loose>`
    and `tj4d/mAP_<3d|bev>_<easy|moderate|hard>`. The authors select with
    `save_best='tj4d/mAP_3d_moderate'`.

    Args:
        pcd_limit_range: radar-frame range for the KITTI conversion (default: the authors' TJ4D
            post_center_range, ref §24).
        tj4d_overall_map: the classes' overlaps in `mAP_*`: 'authors' (Car and Truck strict, Pedestrian
            and Cyclist loose: comparable with the paper) or 'official' (Car and Pedestrian loose, Cyclist
            and Truck strict: comparable with papers scored by TJ4DRadSet's script); ref §28.
        result_dir: write `<sample_idx>.txt` KITTI result files there.
        collect_device, prefix, collect_dir: see mmengine's BaseMetric.
    """

    default_prefix = "tj4d"
    # ref §24: the authors' TJ4D post_center_range, used as pcd_limit_range in the KITTI conversion
    DEFAULT_PCD_LIMIT_RANGE = (-5.0, -45.0, -7.0, 75.0, 45.0, 5.0)

    def __init__(self, pcd_limit_range: Sequence[float] = DEFAULT_PCD_LIMIT_RANGE,
                 tj4d_overall_map: str = "authors", result_dir: Optional[str] = None, collect_device: str = "cpu",
                 prefix: Optional[str] = None, collect_dir: Optional[str] = None) -> None:
        super().__init__("tj4d", pcd_limit_range, result_dir, dict(tj4d_overall_map=tj4d_overall_map),
                         collect_device, prefix, collect_dir)

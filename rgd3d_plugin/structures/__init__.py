"""Small typed containers and the one implementation of each geometric fact.

Only `Det3DDataSample` needs mmengine; it is imported on first use, so that the rest (boxes, points, overlaps)
runs where mmengine is absent (an exported package's runner).
"""
from .boxes import (
    box_corners_3d,
    camera_to_radar_boxes,
    points_in_boxes,
    project_to_image,
    radar_boxes_to_kitti_annos,
    radar_to_camera_boxes,
    wrap_angle,
)
from .gaussians import Gaussians
from .points import camera_fov_mask, finite_rows, in_range_mask, merge_duplicate_points, normalise_columns
from .rotated_overlap import (
    bev_corners,
    bev_intersection_aligned,
    bev_iou,
    bev_iou_aligned,
    camera_iou_3d,
    camera_iou_3d_aligned,
    camera_ious_aligned,
    radar_bev_iou,
)

__all__ = ["Det3DDataSample", "Gaussians"]
__all__ += ["wrap_angle", "box_corners_3d", "points_in_boxes", "project_to_image", "camera_to_radar_boxes",
            "radar_to_camera_boxes", "radar_boxes_to_kitti_annos"]
__all__ += ["bev_corners", "bev_intersection_aligned", "bev_iou", "bev_iou_aligned", "camera_iou_3d",
            "camera_iou_3d_aligned", "camera_ious_aligned", "radar_bev_iou"]
__all__ += ["finite_rows", "normalise_columns", "in_range_mask", "merge_duplicate_points", "camera_fov_mask"]


def __getattr__(name: str):
    if name == "Det3DDataSample":
        from .data_sample import Det3DDataSample

        return Det3DDataSample
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

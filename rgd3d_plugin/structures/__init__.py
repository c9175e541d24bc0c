"""Small typed containers and the one implementation of each geometric fact."""
from .boxes import (box_corners_3d, camera_to_radar_boxes, points_in_boxes, project_to_image,
                    radar_boxes_to_kitti_annos, radar_to_camera_boxes, wrap_angle)
from .data_sample import Det3DDataSample
from .gaussians import Gaussians
from .rotated_overlap import (bev_corners, bev_intersection_aligned, bev_iou, bev_iou_aligned, camera_iou_3d,
                              camera_iou_3d_aligned, camera_ious_aligned, radar_bev_iou)

__all__ = ["Det3DDataSample", "Gaussians"]
__all__ += ["wrap_angle", "box_corners_3d", "points_in_boxes", "project_to_image", "camera_to_radar_boxes",
            "radar_to_camera_boxes", "radar_boxes_to_kitti_annos"]
__all__ += ["bev_corners", "bev_intersection_aligned", "bev_iou", "bev_iou_aligned", "camera_iou_3d",
            "camera_iou_3d_aligned", "camera_ious_aligned", "radar_bev_iou"]

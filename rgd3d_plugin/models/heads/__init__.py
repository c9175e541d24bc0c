"""CenterPoint head: separate heads, targets, box coder, circle and rotated NMS."""
from .bbox_coder import CenterPointBBoxCoder
from .center_head import CenterHead
from .nms import circle_nms, rotated_nms
from .separate_head import SeparateHead

__all__ = ["CenterHead", "CenterPointBBoxCoder", "SeparateHead", "circle_nms", "rotated_nms"]

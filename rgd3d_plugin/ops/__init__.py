"""Compiled ops and their pure-PyTorch references. Knows nothing of models, datasets or mmengine."""
from .bev_gaussian_splat import bev_gaussian_splat
from .circle_nms import circle_nms
from .dispatch import build_info, require_backend
from .radius_neighbors import radius_neighbors, radius_neighbors_ref

__all__ = ["bev_gaussian_splat", "build_info", "circle_nms", "radius_neighbors", "radius_neighbors_ref",
           "require_backend"]

"""Detectors."""
from .dense_network import DenseNetwork
from .radar_gaussian_det3d import RadarGaussianDet3D

__all__ = ["DenseNetwork", "RadarGaussianDet3D"]

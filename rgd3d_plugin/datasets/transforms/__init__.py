"""Transforms of the VoD / TJ4DRadSet pipelines (each module registers into TRANSFORMS)."""
from .augmentation import GlobalRotScaleTrans, RandomFlip3D
from .filtering import CameraFOVFilter, ObjectNameFilter, ObjectRangeFilter, PointsRangeFilter
from .formatting import Pack3DDetInputs
from .loading import LoadAnnotations3D, LoadPointsFromDict, LoadPointsFromFile
from .point_processing import PointShuffle, RemoveDuplicatePoints

__all__ = ["LoadPointsFromFile", "LoadPointsFromDict", "RemoveDuplicatePoints", "LoadAnnotations3D",
           "GlobalRotScaleTrans", "RandomFlip3D", "PointsRangeFilter", "CameraFOVFilter", "ObjectRangeFilter",
           "ObjectNameFilter", "PointShuffle", "Pack3DDetInputs"]

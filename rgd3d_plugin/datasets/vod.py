"""View-of-Delft (radar)."""
from ..registry import DATASETS
from .kitti_radar_dataset import KittiRadarDataset


@DATASETS.register_module()
class VoDDataset(KittiRadarDataset):
    """View-of-Delft radar frames (ref §1): classes Car, Pedestrian, Cyclist (ref §4).

    Other VoD classes (bicycle, rider, ...) get label -1 and are removed by ObjectNameFilter. See
    KittiRadarDataset for the arguments and the data info fields.
    """

    METAINFO = dict(classes=("Car", "Pedestrian", "Cyclist"))
    DATASET = "vod"
    POINT_FEATURES = ("x", "y", "z", "RCS", "v_r", "v_r_compensated", "time")
    # Read from the devkit's example images (also the camera resolution on the VoD website).
    IMAGE_SHAPE = (1216, 1936)

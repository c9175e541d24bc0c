"""TJ4DRadSet."""
from ..registry import DATASETS
from .kitti_radar_dataset import KittiRadarDataset


@DATASETS.register_module()
class TJ4DDataset(KittiRadarDataset):
    """TJ4DRadSet frames (ref §1): classes Car, Pedestrian, Cyclist, Truck (ref §4).

    Other classes ('Other', ...) get label -1 and are removed by ObjectNameFilter. See
    KittiRadarDataset for the arguments and the data info fields.
    """

    METAINFO = dict(classes=("Car", "Pedestrian", "Cyclist", "Truck"))
    DATASET = "tj4d"
    POINT_FEATURES = ("x", "y", "z", "V_r", "range", "power", "alpha", "beta")
    # The public release has no images: an assumption consistent with its P2 principal point (625, 462), see
    # docs/datasets_prepare.md.
    IMAGE_SHAPE = (960, 1280)

"""Per-dataset constants of the synthetic generator: object classes, sensor, clutter, file layout.

The numbers are tuned so that the generated statistics match the real sample frames described in
../shared/data/README.md (points per frame, per object by class and range, feature percentiles);
docs/datasets.md compares the two, produced by dev/synthetic_stats.py.
Sizes follow the real labels: VoD pedestrians h 1.3-1.9 m, w 0.5-0.8, l 0.6-1.0; cyclists h 1.5-1.8,
w 0.65-0.75, l 1.85-2.25; TJ4D cars h 1.5-1.8, w 1.7-2.0, l 4.6-4.8.
"""
import dataclasses
from typing import Dict, Tuple

import numpy as np

from ..tj4d import TJ4DDataset
from ..vod import VoDDataset


@dataclasses.dataclass(frozen=True)
class ObjectClass:
    """How one kind of physical object is sampled and how it reflects.

    Attributes:
        name: the label-file class name.
        count_mean: Poisson mean of objects per frame (before placement rejections).
        size_mean: (l, w, h) mean in metres; size_std: their standard deviations (clipped at +-2 std).
        moving_prob: share of objects that move.
        speed: (min, max) speed of a moving object, m/s.
        placement: where it stands: 'lane' (on the road, along it), 'kerb' (parked at the road edge, along
            it), 'sidewalk' (beside the road, any heading), 'bike_lane' (road edge, along it).
        returns_ref: expected returns of one fully visible object at 10 m in one scan; the mean falls as
            (10 / range) ** returns_falloff and is capped at returns_max.
        returns_falloff: exponent of the fall-off with range.
        returns_max: cap of the expected count (close objects).
        rcs: (mean, std) of the radar cross-section in dBsm (VoD) or the power offset in dB over the
            clutter's (TJ4D).
        doppler_std: spread of the radial velocity around the body's (limbs, wheels), m/s.
        rider_name: a second label line with this name inside the box (VoD labels a cyclist's rider too).
        rider_size: (l, w, h) of that rider box, placed at the box's bottom centre.
    """

    name: str
    count_mean: float
    size_mean: Tuple[float, float, float]
    size_std: Tuple[float, float, float]
    moving_prob: float
    speed: Tuple[float, float]
    placement: str
    returns_ref: float
    returns_falloff: float
    returns_max: float
    rcs: Tuple[float, float]
    doppler_std: float
    rider_name: str = ""
    rider_size: Tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclasses.dataclass(frozen=True)
class ClutterModel:
    """Static scatterers (everything that is not a labelled object) of one frame.

    Attributes:
        count: (min, max) number of persistent scatterers per frame.
        detect_prob: probability that one scan sees a given scatterer.
        shares: fractions of the scatterers that are near-ground returns close to the sensor, façades /
            guard rails along the road, and free scatter.
        near_range: (min, max) range of the near-ground returns, m.
        wall_offset: (min, max) lateral distance of the façades beyond the road edge, m.
        wall_height: height of the façade returns above the ground, m.
        range_median: median range of the free scatter (log-normal), m; range_sigma its log spread.
        range_max: farthest return, m.
        azimuth_std: spread of the free scatter's azimuth, degrees (clipped to the radar's field of view).
        fov_deg: half azimuth field of view of the radar, degrees.
        height_mean, height_std: free scatter height above the ground (normal), m.
        rcs_near, rcs_far: (mean, std) RCS in dBsm of near-ground and other clutter (VoD).
        power: (mean, std) power in dB of clutter within `power_knee` m; beyond it the mean falls by
            `power_slope` dB per metre (TJ4D).
        outlier_share: share of clutter returns with a spurious radial velocity (multipath, sidelobes).
        outlier_std: spread of those spurious velocities, m/s.
    """

    count: Tuple[int, int]
    detect_prob: float
    shares: Tuple[float, float, float]
    near_range: Tuple[float, float]
    wall_offset: Tuple[float, float]
    wall_height: float
    range_median: float
    range_sigma: float
    range_max: float
    azimuth_std: float
    fov_deg: float
    height_mean: float
    height_std: float
    rcs_near: Tuple[float, float] = (-38.0, 8.0)
    rcs_far: Tuple[float, float] = (-12.0, 10.0)
    power: Tuple[float, float] = (13.8, 3.6)
    power_knee: float = 60.0
    power_slope: float = 0.045
    outlier_share: float = 0.06
    outlier_std: float = 1.5


@dataclasses.dataclass(frozen=True)
class SensorModel:
    """Measurement noise and the scene around the sensor.

    Attributes:
        range_std: range noise, m. azimuth_std / elevation_std: angle noise, degrees.
        velocity_std: radial velocity noise, m/s.
        ego_speed: (min, max) ego speed, m/s; `ego_stop_prob` of the frames have the ego standing.
        ground: (z at the sensor, slope dz/dx) of the ground plane in the radar frame (the radars are
            pitched up slightly: the labels' bottoms drop about 3 cm per metre of range).
        road_half_width: (min, max) half width of the road the ego drives on, m.
        object_range: (min, max) forward distance of labelled objects, m.
        scan_period: time between two radar scans, s (accumulated clouds).
    """

    range_std: float
    azimuth_std: float
    elevation_std: float
    velocity_std: float
    ego_speed: Tuple[float, float]
    ego_stop_prob: float
    ground: Tuple[float, float]
    road_half_width: Tuple[float, float]
    object_range: Tuple[float, float]
    scan_period: float


@dataclasses.dataclass(frozen=True)
class DatasetProfile:
    """Everything the generator needs to know about one dataset.

    Attributes:
        name: 'vod' or 'tj4d'.
        classes: the kinds of physical objects.
        clutter: static scatterers. sensor: noise and scene.
        num_features: float32 columns per point in the velodyne files (the dataset class's POINT_FEATURES).
        image_shape: (H, W) of the camera image (the dataset class's IMAGE_SHAPE).
        id_digits: digits of the zero-padded frame ids.
        label_score: VoD label lines carry a 16th column (1); TJ4D lines have 15.
        dontcare_mean: Poisson mean of DontCare regions per frame.
        calib_sample: the real calibration file, relative to the shared data folder, that the tools give the
            generator to copy into every frame.
    """

    name: str
    classes: Tuple[ObjectClass, ...]
    clutter: ClutterModel
    sensor: SensorModel
    num_features: int
    image_shape: Tuple[int, int]
    id_digits: int
    label_score: bool
    dontcare_mean: float
    calib_sample: str


_PED = ObjectClass(name="Pedestrian", count_mean=2.5, size_mean=(0.72, 0.67, 1.70), size_std=(0.10, 0.07, 0.12),
                   moving_prob=0.8, speed=(0.6, 1.8), placement="sidewalk", returns_ref=14.0, returns_falloff=1.2,
                   returns_max=5.0, rcs=(-12.0, 5.0), doppler_std=0.35)
_CYC = ObjectClass(name="Cyclist", count_mean=1.8, size_mean=(2.00, 0.72, 1.72), size_std=(0.12, 0.04, 0.08),
                   moving_prob=0.9, speed=(2.5, 6.0), placement="bike_lane", returns_ref=10.0, returns_falloff=1.2,
                   returns_max=12.0, rcs=(-9.0, 6.0), doppler_std=0.3, rider_name="rider",
                   rider_size=(0.85, 0.70, 1.58))

VOD = DatasetProfile(
    name="vod",
    classes=(
        ObjectClass(name="Car", count_mean=2.2, size_mean=(4.30, 1.80, 1.60), size_std=(0.35, 0.10, 0.12),
                    moving_prob=0.45, speed=(3.0, 12.0), placement="lane", returns_ref=25.0, returns_falloff=1.0,
                    returns_max=30.0, rcs=(-3.0, 8.0), doppler_std=0.15),
        ObjectClass(name="Car", count_mean=1.5, size_mean=(4.30, 1.80, 1.60), size_std=(0.35, 0.10, 0.12),
                    moving_prob=0.0, speed=(0.0, 0.0), placement="kerb", returns_ref=25.0, returns_falloff=1.0,
                    returns_max=30.0, rcs=(-3.0, 8.0), doppler_std=0.15),
        _PED,
        _CYC,
        ObjectClass(name="bicycle", count_mean=1.5, size_mean=(1.90, 0.62, 1.18), size_std=(0.12, 0.10, 0.08),
                    moving_prob=0.0, speed=(0.0, 0.0), placement="sidewalk", returns_ref=5.0, returns_falloff=1.2,
                    returns_max=6.0, rcs=(-14.0, 6.0), doppler_std=0.05),
        ObjectClass(name="moped_scooter", count_mean=0.4, size_mean=(1.95, 0.70, 1.40), size_std=(0.20, 0.12, 0.15),
                    moving_prob=0.2, speed=(3.0, 8.0), placement="kerb", returns_ref=5.0, returns_falloff=1.2,
                    returns_max=6.0, rcs=(-13.0, 6.0), doppler_std=0.2),
    ),
    clutter=ClutterModel(count=(330, 450), detect_prob=0.7, shares=(0.26, 0.30, 0.44), near_range=(1.5, 5.5),
                         wall_offset=(3.0, 14.0), wall_height=7.0, range_median=30.0, range_sigma=0.75,
                         range_max=100.0, azimuth_std=35.0, fov_deg=75.0, height_mean=0.8, height_std=2.0),
    sensor=SensorModel(range_std=0.05, azimuth_std=0.3, elevation_std=0.6, velocity_std=0.05,
                       ego_speed=(1.0, 5.5), ego_stop_prob=0.15, ground=(0.0, -0.028),
                       road_half_width=(2.5, 5.0), object_range=(3.0, 52.0), scan_period=0.077),
    num_features=len(VoDDataset.POINT_FEATURES),
    image_shape=VoDDataset.IMAGE_SHAPE,
    id_digits=5,
    label_score=True,
    dontcare_mean=0.4,
    calib_sample="vod_example/radar/training/calib/00549.txt",
)

TJ4D = DatasetProfile(
    name="tj4d",
    classes=(
        ObjectClass(name="Car", count_mean=3.5, size_mean=(4.72, 1.78, 1.66), size_std=(0.15, 0.10, 0.10),
                    moving_prob=0.75, speed=(6.0, 20.0), placement="lane", returns_ref=12.0, returns_falloff=0.9,
                    returns_max=18.0, rcs=(2.0, 3.0), doppler_std=0.15),
        ObjectClass(name="Car", count_mean=1.0, size_mean=(4.72, 1.78, 1.66), size_std=(0.15, 0.10, 0.10),
                    moving_prob=0.0, speed=(0.0, 0.0), placement="kerb", returns_ref=12.0, returns_falloff=0.9,
                    returns_max=18.0, rcs=(2.0, 3.0), doppler_std=0.15),
        ObjectClass(name="Truck", count_mean=0.6, size_mean=(9.50, 2.50, 3.20), size_std=(1.50, 0.10, 0.30),
                    moving_prob=0.7, speed=(5.0, 16.0), placement="lane", returns_ref=14.0, returns_falloff=1.0,
                    returns_max=25.0, rcs=(4.0, 3.0), doppler_std=0.15),
        ObjectClass(name="Pedestrian", count_mean=0.6, size_mean=(0.72, 0.67, 1.70), size_std=(0.10, 0.07, 0.12),
                    moving_prob=0.8, speed=(0.6, 1.8), placement="sidewalk", returns_ref=6.0, returns_falloff=1.2,
                    returns_max=6.0, rcs=(-2.0, 3.0), doppler_std=0.35),
        ObjectClass(name="Cyclist", count_mean=0.5, size_mean=(1.90, 0.70, 1.70), size_std=(0.12, 0.05, 0.08),
                    moving_prob=0.9, speed=(2.5, 7.0), placement="bike_lane", returns_ref=7.0, returns_falloff=1.2,
                    returns_max=10.0, rcs=(-1.0, 3.0), doppler_std=0.3),
    ),
    clutter=ClutterModel(count=(3300, 4500), detect_prob=0.7, shares=(0.05, 0.30, 0.65), near_range=(5.0, 12.0),
                         wall_offset=(0.5, 6.0), wall_height=4.0, range_median=90.0, range_sigma=0.7,
                         range_max=370.0, azimuth_std=14.0, fov_deg=60.0, height_mean=2.0, height_std=2.5,
                         power=(13.8, 3.6), power_knee=60.0, power_slope=0.045),
    sensor=SensorModel(range_std=0.08, azimuth_std=0.3, elevation_std=0.6, velocity_std=0.08,
                       ego_speed=(6.0, 19.0), ego_stop_prob=0.1, ground=(-0.4, -0.03),
                       road_half_width=(5.0, 9.0), object_range=(4.0, 72.0), scan_period=0.1),
    num_features=len(TJ4DDataset.POINT_FEATURES),
    image_shape=TJ4DDataset.IMAGE_SHAPE,
    id_digits=6,
    label_score=False,
    dontcare_mean=0.0,
    calib_sample="tj4d_sample/training/calib/070070.txt",
)

PROFILES: Dict[str, DatasetProfile] = {"vod": VOD, "tj4d": TJ4D}


def class_table(profile: DatasetProfile, field: str) -> np.ndarray:
    """One `ObjectClass` field of every class, stacked: index it with class indices, [num_classes, ...]."""
    return np.array([getattr(c, field) for c in profile.classes])


def get_profile(name: str) -> DatasetProfile:
    """The profile of dataset `name` ('vod' or 'tj4d'); ValueError otherwise."""
    if name not in PROFILES:
        raise ValueError(f"format must be one of {sorted(PROFILES)}, got {name!r}")
    return PROFILES[name]

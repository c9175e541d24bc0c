"""The evaluation protocols: which objects count, at which overlaps, with which AP rule, and the keys.

- 'vod': the View-of-Delft devkit (ref §25, §26): 11-point AP; Car 0.5, Pedestrian and
  Cyclist 0.25 (BEV and 3D); one difficulty with the 40-pixel rule; regions 'entire_area' and
  'roi' (camera x in [-4, 4], z <= 25). Detections are tested in the devkit's order: height first,
  then the corridor, then the class, so a small or out-of-corridor detection of any class is an
  ignored detection. `vod_devkit_1_0_3=True` adds the PyPI 1.0.3 release's +0.01 rad to the
  rotation of the boxes in the overlaps' first argument; its `eval_class` passes the detections
  there (the parameter is named for the ground truth, but receives the detections).
- 'tj4d': the authors' TJ4DRadSet evaluation (ref §27): levels by the camera-frame distance of
  the box bottom centre, cumulative (easy <= 50 m, moderate <= 70 m, hard all); strict 0.5 and
  loose 0.25 for every class; AP = sum of the 41 samples / 40; no height, occlusion or truncation
  rule. The overall mAP takes Car and Truck strict, Pedestrian and Cyclist loose (the authors'
  rule, ref §28); `tj4d_overall_map='official'` takes Car and Pedestrian loose, Cyclist and Truck
  strict, as TJ4DRadSet's official script does.
- 'kitti': the KITTI benchmark: easy/moderate/hard by 2D height (40, 25, 25 px), occlusion
  (0, 1, 2) and truncation (0.15, 0.3, 0.5); Car, Van, Truck 0.7, others 0.5; 40-point AP.

Names are compared in lower case; 'Van' is a neighbour of Car and 'Person_sitting' of Pedestrian
(ignored, not missed) in 'vod' and 'kitti', as in their devkits.
"""
from typing import Callable, Dict, List, Sequence, Tuple

import numpy as np

from .annos import Objects
from .average_precision import ap_r11, ap_r40, ap_sum41

METRICS = ("3d", "bev")
_NEIGHBOURS = {"car": ("van",), "pedestrian": ("person_sitting",)}


def _gt_flags(gt: Objects, cls: str, ignore: np.ndarray, neighbours: bool) -> np.ndarray:
    """0 counts, 1 ignored (the class but `ignore`, or a neighbour class), -1 any other name."""
    own = gt.name_lower == cls.lower()
    near = np.isin(gt.name_lower, _NEIGHBOURS.get(cls.lower(), ())) if neighbours else np.zeros_like(own)
    return np.where(own & ~ignore, 0, np.where(near | own, 1, -1)).astype(np.int8)


def _height(bbox: np.ndarray) -> np.ndarray:
    return bbox[:, 3] - bbox[:, 1]


class Protocol:
    """One protocol's rules. Subclasses set the class attributes and `flags`.

    Attributes:
        name: protocol name; levels: the difficulty levels or regions, in output order.
        overlaps: class -> ((tag, minimum overlap), ...), the same for BEV and 3D.
        ap: the AP rule on the 41 interpolated precisions.
        default_classes: classes evaluated when none are given.
        dt_rotation_offset: added to detections' rotation_y before the overlaps.
        options: names of the keyword arguments of the constructor.
    """
    name: str
    levels: Tuple[str, ...]
    overlaps: Dict[str, Tuple[Tuple[str, float], ...]]
    ap: Callable[[np.ndarray], float]
    default_classes: Tuple[str, ...]
    dt_rotation_offset = 0.0
    options: Tuple[str, ...] = ()

    def check_classes(self, classes) -> List[str]:
        """The classes to evaluate: given ones checked against the protocol's table."""
        if classes is None:
            return list(self.default_classes)
        if isinstance(classes, str):
            classes = [classes]
        classes = list(classes)
        unknown = [c for c in classes if c not in self.overlaps]
        if unknown or not classes:
            raise ValueError(f"classes {unknown or classes} are not in the '{self.name}' protocol; "
                             f"it knows {sorted(self.overlaps)}")
        return classes

    def matchable_names(self, classes: Sequence[str]) -> List[str]:
        """Lower-case ground-truth names that can take part in matching for these classes."""
        names = [c.lower() for c in classes]
        return names + [n for c in names for n in _NEIGHBOURS.get(c, ())]

    def flags(self, gt: Objects, dt: Objects, cls: str, level: str) -> Tuple[np.ndarray, np.ndarray]:
        """(ground-truth flags [M], detection flags [D]), each 0 / 1 / -1 (see matching.py)."""
        raise NotImplementedError

    def summarize(self, ap: Dict[Tuple[str, str, str, str], float], classes: Sequence[str]) -> Dict:
        """Output dict from AP values keyed (class, level, metric, tag)."""
        raise NotImplementedError


class VoDProtocol(Protocol):
    name = "vod"
    levels = ("entire_area", "roi")
    overlaps = {"Car": (("", 0.5),), "Pedestrian": (("", 0.25),), "Cyclist": (("", 0.25),)}
    ap = staticmethod(ap_r11)
    default_classes = ("Car", "Pedestrian", "Cyclist")
    options = ("vod_devkit_1_0_3",)
    # the VoD devkit's constants (ref §25)
    min_height, max_occlusion = 40.0, 4
    corridor_x, corridor_max_z = (-4.0, 4.0), 25.0

    def __init__(self, vod_devkit_1_0_3: bool = False):
        # ref §26: vod-tudelft 1.0.3 (used for the paper's VoD numbers) adds 0.01 rad before overlaps
        self.dt_rotation_offset = 0.01 if vod_devkit_1_0_3 else 0.0

    def _outside(self, loc: np.ndarray) -> np.ndarray:
        x, z = loc[:, 0], loc[:, 2]
        return (x < self.corridor_x[0]) | (x > self.corridor_x[1]) | (z > self.corridor_max_z)

    def flags(self, gt, dt, cls, level):
        roi = level == "roi"
        ignore = (gt.occluded > self.max_occlusion) | (_height(gt.bbox) <= self.min_height)
        if roi:
            ignore |= self._outside(gt.boxes[:, :3])
        small = np.abs(_height(dt.bbox)) < self.min_height
        outside = self._outside(dt.boxes[:, :3]) if roi else np.zeros(len(small), dtype=bool)
        own = dt.name_lower == cls.lower()
        dt_flags = np.where(small | outside, 1, np.where(own, 0, -1)).astype(np.int8)
        return _gt_flags(gt, cls, ignore, neighbours=True), dt_flags

    def summarize(self, ap, classes):
        out = {}
        for level in self.levels:
            row = {}
            for metric in METRICS:
                for c in classes:
                    row[f"{c}_{metric}"] = ap[(c, level, metric, "")]
                row[f"mAP_{metric}"] = float(np.mean([ap[(c, level, metric, "")] for c in classes]))
            out[level] = row
        return out


class TJ4DProtocol(Protocol):
    name = "tj4d"
    levels = ("easy", "moderate", "hard")
    overlaps = {c: (("strict", 0.5), ("loose", 0.25)) for c in ("Car", "Pedestrian", "Cyclist", "Truck")}
    ap = staticmethod(ap_sum41)
    default_classes = ("Car", "Pedestrian", "Cyclist", "Truck")
    options = ("tj4d_overall_map",)
    # ref §28: the overlap tag each overall-mAP rule averages per class. The official script picks its
    # columns by position in its class list (the first two loose, the next two strict); these are the
    # classes at those positions in the dataset's order.
    overall_map_tags = {
        "authors": {"Car": "strict", "Pedestrian": "loose", "Cyclist": "loose", "Truck": "strict"},
        "official": {"Car": "loose", "Pedestrian": "loose", "Cyclist": "strict", "Truck": "strict"},
    }

    def __init__(self, tj4d_overall_map: str = "authors"):
        if not isinstance(tj4d_overall_map, str) or tj4d_overall_map not in self.overall_map_tags:
            raise ValueError(f"tj4d_overall_map must be one of {sorted(self.overall_map_tags)}, "
                             f"got {tj4d_overall_map!r}")
        self.headline = self.overall_map_tags[tj4d_overall_map]

    @staticmethod
    def range_level(location: np.ndarray) -> np.ndarray:
        """0 for 0 < rho <= 50 m, 1 for 50 < rho <= 70 m, else 2; rho = |location| (camera frame)."""
        rho = np.sqrt(location[:, 0] ** 2 + location[:, 1] ** 2 + location[:, 2] ** 2)
        return np.where((rho > 0) & (rho <= 50), 0, np.where((rho > 50) & (rho <= 70), 1, 2))

    def flags(self, gt, dt, cls, level):
        ignore = self.range_level(gt.boxes[:, :3]) > self.levels.index(level)
        dt_flags = np.where(dt.name_lower == cls.lower(), 0, -1).astype(np.int8)
        return _gt_flags(gt, cls, ignore, neighbours=False), dt_flags

    def summarize(self, ap, classes):
        out = {}
        for metric in METRICS:
            for c in classes:
                for level in self.levels:
                    for tag, _ in self.overlaps[c]:
                        out[f"{c}_{metric}_{level}_{tag}"] = ap[(c, level, metric, tag)]
            for level in self.levels:
                out[f"mAP_{metric}_{level}"] = float(np.mean(
                    [ap[(c, level, metric, self.headline[c])] for c in classes]))
        return out


class KittiProtocol(Protocol):
    name = "kitti"
    levels = ("easy", "moderate", "hard")
    overlaps = {"Car": (("", 0.7),), "Pedestrian": (("", 0.5),), "Cyclist": (("", 0.5),),
                "Van": (("", 0.7),), "Person_sitting": (("", 0.5),), "Truck": (("", 0.7),)}
    ap = staticmethod(ap_r40)
    default_classes = ("Car", "Pedestrian", "Cyclist")
    min_height = (40.0, 25.0, 25.0)
    max_occlusion = (0, 1, 2)
    max_truncation = (0.15, 0.3, 0.5)

    def flags(self, gt, dt, cls, level):
        d = self.levels.index(level)
        ignore = ((gt.occluded > self.max_occlusion[d]) | (gt.truncated > self.max_truncation[d])
                  | (_height(gt.bbox) <= self.min_height[d]))
        small = np.abs(_height(dt.bbox)) < self.min_height[d]
        dt_flags = np.where(small, 1, np.where(dt.name_lower == cls.lower(), 0, -1)).astype(np.int8)
        return _gt_flags(gt, cls, ignore, neighbours=True), dt_flags

    def summarize(self, ap, classes):
        out = {}
        for metric in METRICS:
            for c in classes:
                for level in self.levels:
                    out[f"{c}_{metric}_{level}"] = ap[(c, level, metric, "")]
            for level in self.levels:
                out[f"mAP_{metric}_{level}"] = float(np.mean([ap[(c, level, metric, "")] for c in classes]))
        return out


_PROTOCOLS = {"vod": VoDProtocol, "tj4d": TJ4DProtocol, "kitti": KittiProtocol}


def get_protocol(name: str, **options) -> Protocol:
    """Builds a protocol by name; options are the protocol's keyword arguments.

    Raises:
        ValueError: unknown protocol, an option the protocol does not take, or a bad option value.
    """
    if name not in _PROTOCOLS:
        raise ValueError(f"protocol must be one of {sorted(_PROTOCOLS)}, got '{name}'")
    cls = _PROTOCOLS[name]
    unknown = sorted(set(options) - set(cls.options))
    if unknown:
        takes = f"it takes {', '.join(cls.options)}" if cls.options else "it takes none"
        raise ValueError(f"protocol '{name}' takes no options {unknown} ({takes})")
    return cls(**options)

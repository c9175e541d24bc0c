"""The config's test pipeline on one frame's raw points, as torch ops that torch.export can trace.

The exported package takes the raw columns of a point file (radar frame, not normalised, not filtered) and
runs what the dataset pipeline does to them, in the same order and with the same code
(`structures/points.py`, which the dataset transforms run on numpy): `LoadPointsFromFile` (drop rows with NaN
or Inf, normalise, keep `use_dim`), then `RemoveDuplicatePoints` (ref §6) and `PointsRangeFilter` (strict
bounds) in the config's order; `Pack3DDetInputs` has nothing to do. The steps and their arguments are read
from the built transform objects, so the package has the config's values, defaults included. Any other
transform is refused by name, so that a package never silently skips a step its config has.
"""
from typing import Optional, Sequence, Tuple

import torch
from torch import nn

from rgd3d_plugin.structures.points import finite_rows, in_range_mask, merge_duplicate_points, normalise_columns

SUPPORTED_TRANSFORMS = ("LoadPointsFromFile", "RemoveDuplicatePoints", "PointsRangeFilter", "Pack3DDetInputs")


def _kind(transform) -> str:
    """The supported transform `transform` is (by class name, its own or a base's: `LoadPointsFromDict` is a
    `LoadPointsFromFile`), else its own class name."""
    names = [cls.__name__ for cls in type(transform).__mro__]
    return next((name for name in names if name in SUPPORTED_TRANSFORMS), names[0])


class PointPreprocess(nn.Module):
    """Raw points [N, load_dim] -> the points the detector sees [M, len(use_dim)].

    Args:
        load_dim: columns per raw point.
        use_dim: the columns kept (indices), after normalisation.
        norm_mean, norm_std: [load_dim] per-column normalisation, or None.
        steps: in order, ('merge duplicates', atol) and ('range filter', [xmin, ymin, zmin, xmax, ymax, zmax])
            (strict bounds).
    """

    def __init__(self, load_dim: int, use_dim: Sequence[int], norm_mean: Optional[Sequence[float]] = None,
                 norm_std: Optional[Sequence[float]] = None, steps: Sequence[Tuple[str, object]] = ()) -> None:
        super().__init__()
        self.load_dim = int(load_dim)
        self.use_dim = [int(i) for i in use_dim]
        if not self.use_dim or min(self.use_dim) < 0 or max(self.use_dim) >= self.load_dim:
            raise ValueError(f"use_dim {self.use_dim} must select columns of the {self.load_dim} loaded ones")
        self.normalise = norm_mean is not None
        if self.normalise:
            self.register_buffer("norm_mean", torch.tensor(norm_mean, dtype=torch.float32))
            self.register_buffer("norm_std", torch.tensor(norm_std, dtype=torch.float32))
            if self.norm_mean.shape != (self.load_dim,) or self.norm_std.shape != (self.load_dim,):
                raise ValueError(f"norm_mean and norm_std need {self.load_dim} values (load_dim)")
        unknown = [name for name, _ in steps if name not in ("merge duplicates", "range filter")]
        if unknown:
            raise ValueError(f"unknown preprocessing steps {unknown}")
        self.steps = [(name, arg) for name, arg in steps]

    def describe(self) -> str:
        """The steps, in order, e.g. 'drop non-finite rows, normalise, keep use_dim, range filter'."""
        names = ["drop non-finite rows"] + (["normalise"] if self.normalise else []) + ["keep use_dim"]
        return ", ".join(names + [name for name, _ in self.steps])

    @classmethod
    def from_transforms(cls, transforms: Sequence[object]) -> "PointPreprocess":
        """From the built transforms of a config's test pipeline, a `LoadPointsFromFile` (or its subclass
        `LoadPointsFromDict`) first: e.g. `apis.FramePipeline(cfg).transforms`.

        Raises:
            ValueError: naming a transform that has no in-graph version, or a pipeline that does not start
                with LoadPointsFromFile.
        """
        transforms = list(transforms)
        if not transforms or _kind(transforms[0]) != "LoadPointsFromFile":
            first = type(transforms[0]).__name__ if transforms else None
            raise ValueError(f"the test pipeline must start with LoadPointsFromFile, got {first!r}")
        load = transforms[0]
        steps = []
        for transform in transforms[1:]:
            kind = _kind(transform)
            if kind not in SUPPORTED_TRANSFORMS[1:]:
                raise ValueError(f"the test pipeline's {kind!r} has no in-graph version; an exported package "
                                 f"supports {', '.join(SUPPORTED_TRANSFORMS)}")
            if kind == "RemoveDuplicatePoints":
                steps.append(("merge duplicates", float(transform.atol)))
            elif kind == "PointsRangeFilter":
                steps.append(("range filter", [float(v) for v in transform.pcr]))
        norm = [None if v is None else [float(x) for x in v] for v in (load.norm_mean, load.norm_std)]
        return cls(load.load_dim, load.use_dim, norm[0], norm[1], steps)

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        """Args: points [N, load_dim] float32 raw columns. Returns [M, len(use_dim)] float32."""
        points = points[finite_rows(points)]
        mean, std = (self.norm_mean, self.norm_std) if self.normalise else (None, None)
        points = normalise_columns(points, self.use_dim, mean, std)
        for name, arg in self.steps:
            if name == "merge duplicates":
                points = merge_duplicate_points(points, arg)
            else:
                points = points[in_range_mask(points, arg)]
        return points

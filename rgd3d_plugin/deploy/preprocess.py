"""The config's test pipeline on one frame's raw points, as torch ops that torch.export can trace.

The exported package takes the raw columns of a point file (radar frame, not normalised, not filtered) and
runs what the dataset pipeline does to them, in the same order and with the same float32 arithmetic:
`LoadPointsFromFile` (drop rows with NaN or Inf, normalise, keep `use_dim`), then `RemoveDuplicatePoints`
(ref §6) and `PointsRangeFilter` (strict bounds) in the config's order; `Pack3DDetInputs` has nothing to do.
Any other transform is refused by name, so that a package never silently skips a step its config has.
"""
from typing import Optional, Sequence, Tuple

import torch
from torch import nn

SUPPORTED_TRANSFORMS = ("LoadPointsFromFile", "RemoveDuplicatePoints", "PointsRangeFilter", "Pack3DDetInputs")


def remove_duplicate_points(points: torch.Tensor, atol: float) -> torch.Tensor:
    """Merges points whose xyz round to the same multiple of `atol` by averaging every column (in float64),
    returned in lexicographic order of the rounded (x, y, z): `RemoveDuplicatePoints` in torch.

    Args:
        points: [N, C] float32, xyz first.
        atol: the grid in metres.

    Returns:
        [M, C] float32, M <= N.
    """
    keys = torch.round(points[:, :3].double() / atol).long()
    # Lexicographic order of the keys: stable sorts from the last key column to the first.
    order = torch.arange(points.shape[0], device=points.device)
    for column in (2, 1, 0):
        order = order[torch.argsort(keys[order, column], stable=True)]
    sorted_keys = keys[order]
    new_group = torch.ones(points.shape[0], dtype=torch.bool, device=points.device)
    new_group[1:] = (sorted_keys[1:] != sorted_keys[:-1]).any(dim=1)
    group = torch.cumsum(new_group.long(), 0) - 1  # [N] group of each sorted point
    num_groups = new_group.sum().item()  # an int, or an unbacked SymInt under torch.export
    torch._check(num_groups <= points.shape[0])
    sums = points.new_zeros((num_groups, points.shape[1]), dtype=torch.float64)
    sums.index_add_(0, group, points[order].double())
    counts = points.new_zeros(num_groups, dtype=torch.float64)
    counts.index_add_(0, group, torch.ones_like(group, dtype=torch.float64))
    return (sums / counts[:, None]).to(points.dtype)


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
    def from_pipeline(cls, pipeline: Sequence[dict]) -> "PointPreprocess":
        """From a config's test pipeline (a list of transform dicts, LoadPointsFromFile first).

        Raises:
            ValueError: naming a transform that has no in-graph version, or a pipeline that does not start
                with LoadPointsFromFile.
        """
        pipeline = [dict(t) for t in pipeline]
        if not pipeline or pipeline[0].get("type") != "LoadPointsFromFile":
            first = pipeline[0].get("type") if pipeline else None
            raise ValueError(f"the test pipeline must start with LoadPointsFromFile, got {first!r}")
        load = pipeline[0]
        load_dim = int(load.get("load_dim", 4))
        use_dim = load.get("use_dim", 4)
        use_dim = list(range(use_dim)) if isinstance(use_dim, int) else list(use_dim)
        steps = []
        for transform in pipeline[1:]:
            kind = transform.get("type")
            if kind not in SUPPORTED_TRANSFORMS[1:]:
                raise ValueError(f"the test pipeline's {kind!r} has no in-graph version; an exported package "
                                 f"supports {', '.join(SUPPORTED_TRANSFORMS)}")
            if kind == "RemoveDuplicatePoints":
                steps.append(("merge duplicates", float(transform.get("atol", 1e-4))))
            elif kind == "PointsRangeFilter":
                steps.append(("range filter", [float(v) for v in transform["point_cloud_range"]]))
        return cls(load_dim, use_dim, load.get("norm_mean"), load.get("norm_std"), steps)

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        """Args: points [N, load_dim] float32 raw columns. Returns [M, len(use_dim)] float32."""
        points = points[torch.isfinite(points).all(dim=1)]
        if self.normalise:
            points = (points - self.norm_mean) / self.norm_std
        points = points[:, self.use_dim]
        for name, arg in self.steps:
            if name == "merge duplicates":
                points = remove_duplicate_points(points, arg)
            else:
                lo, hi = points.new_tensor(arg[:3]), points.new_tensor(arg[3:])
                points = points[((points[:, :3] > lo) & (points[:, :3] < hi)).all(dim=1)]
        return points

"""Point-set processing: duplicate merging (TJ4DRadSet) and shuffling."""
import numpy as np

from ...registry import TRANSFORMS
from ...structures.points import merge_duplicate_points


@TRANSFORMS.register_module()
class RemoveDuplicatePoints:
    """Merges points whose xyz coincide on a grid of `atol` metres by averaging all their columns.

    The coordinates are rounded to multiples of `atol`; the output comes in lexicographic order of
    the rounded (x, y, z), as the authors' torch.unique-based version (ref §6); see
    `structures.points.merge_duplicate_points`, which the exported package runs too.

    Args:
        atol: grid size in metres (the authors use 1e-4).
    """

    def __init__(self, atol: float = 1e-4) -> None:
        if not atol > 0:
            raise ValueError(f"atol must be > 0, got {atol}")
        self.atol = float(atol)

    def __call__(self, results: dict) -> dict:
        results["points"] = merge_duplicate_points(results["points"], self.atol)
        return results

    def __repr__(self) -> str:
        return f"{type(self).__name__}(atol={self.atol})"


@TRANSFORMS.register_module()
class PointShuffle:
    """Randomly permutes `results['points']` (numpy's global generator, seeded by mmengine)."""

    def __init__(self) -> None:
        """Takes no argument (an explicit signature, so that an unknown one is named in the error)."""

    def __call__(self, results: dict) -> dict:
        results["points"] = results["points"][np.random.permutation(len(results["points"]))]
        return results

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"

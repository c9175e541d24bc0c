"""Point-set processing: duplicate merging (TJ4DRadSet) and shuffling."""
import numpy as np

from ...registry import TRANSFORMS


@TRANSFORMS.register_module()
class RemoveDuplicatePoints:
    """Merges points whose xyz coincide on a grid of `atol` metres by averaging all their columns.

    The coordinates are rounded to multiples of `atol`; the output comes in lexicographic order of
    the rounded (x, y, z), as the authors' torch.unique-based version (ref §6).

    Args:
        atol: grid size in metres (the authors use 1e-4).
    """

    def __init__(self, atol: float = 1e-4) -> None:
        if not atol > 0:
            raise ValueError(f"atol must be > 0, got {atol}")
        self.atol = float(atol)

    def __call__(self, results: dict) -> dict:
        points = results["points"]
        keys = np.round(points[:, :3].astype(np.float64) / self.atol).astype(np.int64)
        _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
        inverse = inverse.reshape(-1)
        sums = np.zeros((len(counts), points.shape[1]), dtype=np.float64)
        np.add.at(sums, inverse, points.astype(np.float64))
        results["points"] = (sums / counts[:, None]).astype(points.dtype)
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

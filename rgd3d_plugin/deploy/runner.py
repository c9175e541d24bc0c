"""Running an exported detector package with torch and the op library only (no mmengine, no models)."""
import json
import os
from typing import Dict, List, Optional, Tuple

import torch
from torch._inductor.package import load_package

from rgd3d_plugin.ops import build_info

from .export import DETECTOR_MODEL, PREPROCESS_MODEL


class DetectorRunner:
    """`boxes, scores, labels = runner(points)` for one frame.

    `points` is a float32 tensor [N, D] of the raw point columns (radar frame, the config's D columns in the
    dataset's file order, not normalised, not range-filtered): the package drops rows with NaN or Inf,
    normalises, merges duplicates where the config does and applies the config's range filter itself. It
    does not crop to a camera's field of view.

    Attributes:
        metadata: the package's `rgd3d.*` strings.
        point_dim: D.
        detector_point_dim: C, the columns of the preprocessed points.
        class_names: the names of the label ids.
        precision: 'fp32' or 'bf16'.
        device: where the package runs (and where `points` must be).
    """

    def __init__(self, path: str, device: Optional[torch.device] = None) -> None:
        if not os.path.isfile(path):
            raise FileNotFoundError(f"exported package not found: {path}")
        library = build_info()  # loads rgd3d_plugin._C, which registers the compiled ops the package calls
        if not library["compiled"]:
            raise RuntimeError(f"{path}: the package calls the compiled ops of rgd3d_plugin._C, which is not "
                               f"available ({library['error']}); build it with `pip install -e . --no-build-isolation`")
        self.device = torch.device(device) if device is not None else torch.device("cpu")
        index = self.device.index if self.device.index is not None else -1
        try:
            self._preprocess = load_package(path, PREPROCESS_MODEL, device_index=index)
            self._detector = load_package(path, DETECTOR_MODEL, device_index=index)
        except RuntimeError as err:
            raise ValueError(f"{path}: not a detector package of tools/export.py "
                             f"(models '{PREPROCESS_MODEL}' and '{DETECTOR_MODEL}'): {err}") from None
        self.metadata: Dict[str, str] = dict(self._detector.get_metadata())
        if "rgd3d.point_dim" not in self.metadata:
            raise ValueError(f"{path}: not a detector package of tools/export.py (no rgd3d.point_dim metadata)")
        self.path = path
        self.point_dim = int(self.metadata["rgd3d.point_dim"])
        self.detector_point_dim = int(self.metadata["rgd3d.detector_point_dim"])
        self.class_names: List[str] = json.loads(self.metadata["rgd3d.class_names"])
        self.precision = self.metadata["rgd3d.precision"]

    def __call__(self, points: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Args: points [N, D] float32 on `device`.

        Returns:
            boxes [K, 7] float32 (x, y, z_bottom, dx, dy, dz, yaw; radar frame, yaw in [-pi, pi)),
            scores [K] float32, labels [K] int64 (indices into `class_names`).
        """
        if not isinstance(points, torch.Tensor):
            raise TypeError(f"points must be a torch.Tensor [N, {self.point_dim}], got {type(points).__name__}")
        if points.dim() != 2 or points.shape[1] != self.point_dim:
            raise ValueError(f"points must have shape [N, {self.point_dim}] (the package's raw point columns), "
                             f"got {list(points.shape)}")
        if points.dtype != torch.float32:
            raise ValueError(f"points must be float32, got {points.dtype}")
        if points.device.type != self.device.type:
            raise ValueError(f"points are on {points.device}, but the package runs on {self.device}")
        frame = self.preprocess(points)
        if frame.shape[0] == 0:  # nothing left to detect on (the detector's predict does the same)
            return (points.new_zeros((0, 7)), points.new_zeros(0),
                    torch.zeros(0, dtype=torch.long, device=points.device))
        boxes, scores, labels = self._detector(frame)
        return boxes, scores, labels

    def preprocess(self, points: torch.Tensor) -> torch.Tensor:
        """The config's test pipeline on raw points [N, D] -> the detector's points [M, C] (M may be 0)."""
        if points.shape[0] == 0:  # the compiled graphs' dynamic dimension starts at 1
            return points.new_zeros((0, self.detector_point_dim))
        return self._preprocess(points.contiguous())


def load(path: str, device: Optional[torch.device] = None) -> DetectorRunner:
    """Loads a package of `tools/export.py`: `boxes, scores, labels = load(path)(points)`.

    Args:
        path: the `.pt2` file.
        device: where it runs; default the CPU (a package runs on the device type it was exported for).
    """
    return DetectorRunner(path, device)

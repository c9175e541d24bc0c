"""Running an exported OpenVINO folder with numpy and the `openvino` runtime only: no torch, no mmengine."""
import importlib
import os
from typing import Dict, List, Optional, Tuple

import numpy as np

from .manifest import DETECTOR_MODEL, PREPROCESS_MODEL, read_manifest

INSTALL_HINT = "pip install 'rgd3d_plugin[openvino]' (or `pip install -e '.[openvino]'` in a clone)"


def import_deploy_package(name: str, needed_by: str):
    """The module `name` of the `openvino` extra, or an ImportError naming what needs it and how to install it."""
    try:
        return importlib.import_module(name)
    except ImportError as err:
        raise ImportError(f"{needed_by} needs the `{name}` package, which is not installed ({err}); "
                          f"install it with: {INSTALL_HINT}") from None


def import_openvino():
    """The `openvino` module, or an ImportError that says how to install it."""
    return import_deploy_package("openvino", "the OpenVINO backend")


def _cpu_has_bf16(core) -> bool:
    return "BF16" in core.get_property("CPU", "OPTIMIZATION_CAPABILITIES")


class OpenVINODetector:
    """`boxes, scores, labels = detector(points)` for one frame, on OpenVINO's CPU plugin.

    `points` is float32 [N, D] of the raw point columns (radar frame, the config's D columns in the dataset's
    file order, not normalised, not range-filtered), a numpy array or anything `np.asarray` takes: the
    preprocessing model drops rows with NaN or Inf, normalises and applies the range filter itself. It does not
    crop to a camera's field of view.

    Args:
        folder: an exported folder (`tools/export.py --backend openvino`).
        threads: OpenVINO's inference threads (default: OpenVINO's choice, every core).
        profile: record OpenVINO's per-layer performance counters (`layer_times`; slows inference a little).

    Attributes:
        manifest: the folder's `rgd3d_model.json`.
        point_dim, detector_point_dim: D, and C, the columns of the preprocessed points.
        class_names: the names of the label ids.
        precision: what was exported ('fp32', 'bf16' or 'int8').
        inference_precision: what the CPU runs the unquantized layers in ('f32' or 'bf16').
        note: why bf16 was not used, where it was asked for and the CPU lacks it; else None.
    """

    def __init__(self, folder: str, threads: Optional[int] = None, profile: bool = False) -> None:
        self.manifest: Dict = read_manifest(folder)
        ov = import_openvino()
        self.folder = folder
        self.point_dim = int(self.manifest["point_dim"])
        self.detector_point_dim = int(self.manifest["detector_point_dim"])
        self.class_names: List[str] = list(self.manifest["class_names"])
        self.precision = self.manifest["precision"]
        core = ov.Core()
        core.add_extension(os.path.join(folder, self.manifest["ops_library"]))
        self.inference_precision, self.note = "f32", None
        if self.precision == "bf16":
            if _cpu_has_bf16(core):
                self.inference_precision = "bf16"
            else:
                self.note = (f"{folder}: exported for bf16, but this CPU has no native bf16 (AMX or AVX512-BF16); "
                             f"running in f32")
        config = {"INFERENCE_PRECISION_HINT": self.inference_precision, "PERFORMANCE_HINT": "LATENCY"}
        if threads is not None:
            config["INFERENCE_NUM_THREADS"] = int(threads)
        if profile:
            config["PERF_COUNT"] = True
        self._core = core
        # The preprocessing is exact f32 arithmetic on the point columns: never in bf16.
        self._preprocess = core.compile_model(os.path.join(folder, PREPROCESS_MODEL), "CPU",
                                              dict(config, INFERENCE_PRECISION_HINT="f32")).create_infer_request()
        self._detector = core.compile_model(os.path.join(folder, DETECTOR_MODEL), "CPU",
                                            config).create_infer_request()

    def preprocess(self, points) -> np.ndarray:
        """The config's test pipeline on raw points [N, D] -> the detector's points [M, C] float32 (M may be 0)."""
        points = self._check_points(points)
        if points.shape[0] == 0:
            return np.zeros((0, self.detector_point_dim), np.float32)
        self._preprocess.infer([points])
        return np.array(self._preprocess.get_output_tensor(0).data, copy=True)

    def __call__(self, points) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Args: points [N, D] float32.

        Returns:
            boxes [K, 7] float32 (x, y, z_bottom, dx, dy, dz, yaw; radar frame, yaw in [-pi, pi)),
            scores [K] float32, labels [K] int64 (indices into `class_names`).
        """
        frame = self.preprocess(points)
        if frame.shape[0] == 0:  # nothing left to detect on (the detector's predict does the same)
            return np.zeros((0, 7), np.float32), np.zeros(0, np.float32), np.zeros(0, np.int64)
        self._detector.infer([frame])
        boxes, scores, labels = (np.array(self._detector.get_output_tensor(i).data, copy=True) for i in range(3))
        return boxes, scores, labels.astype(np.int64, copy=False)

    def layer_times(self) -> List[Tuple[str, str, str, float]]:
        """(layer name, layer type, kernel, milliseconds) of the detector model's last inference, from OpenVINO's
        performance counters (load with `profile=True`; the kernel names the precision it ran in, e.g.
        `brgconv_avx2_I8`); layers that did not run are left out."""
        return [(info.node_name, info.node_type, info.exec_type, info.real_time.total_seconds() * 1e3)
                for info in self._detector.profiling_info if info.status.name == "EXECUTED"]

    def _check_points(self, points) -> np.ndarray:
        try:
            array = np.asarray(points)
        except (TypeError, ValueError, RuntimeError) as err:
            raise TypeError(f"points must be an array [N, {self.point_dim}] (float32), got "
                            f"{type(points).__name__}: {err}") from None
        if array.ndim != 2 or array.shape[1] != self.point_dim:
            raise ValueError(f"points must have shape [N, {self.point_dim}] (the model's raw point columns: "
                             f"{', '.join(self.manifest['point_features'])}), got {list(array.shape)}")
        if array.dtype != np.float32:
            raise ValueError(f"points must be float32, got {array.dtype}")
        return np.ascontiguousarray(array)


def load(folder: str, threads: Optional[int] = None) -> OpenVINODetector:
    """Loads an exported OpenVINO folder: `boxes, scores, labels = load(folder)(points)`."""
    return OpenVINODetector(folder, threads)

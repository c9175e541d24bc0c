"""torch.export of a trained detector, then an AOTInductor package (`.pt2`) with its metadata.

The package holds two compiled functions at batch 1 with a dynamic number of points: the config's test
pipeline (`PointPreprocess`: raw point columns -> the detector's points) and the detector (`DetectorGraph`:
points -> boxes, scores, labels), with string metadata under `rgd3d.*` that `deploy.load` and the C++
example read: the raw point columns, the class names, the precision, the preprocessing steps and what the
package was made from.
"""
import json
import os
from typing import Dict, Optional, Sequence

import torch
from torch import nn

from rgd3d_plugin.precision import model_precision

from .graph import DetectorGraph
from .preprocess import PointPreprocess
from .rewrite import rewrite_for_export

FORMAT_VERSION = "1"
PREPROCESS_MODEL = "preprocess"  # the names of the two models inside the package
DETECTOR_MODEL = "model"
MAX_POINTS = 1 << 20  # the dynamic dimension's upper bound (a frame of a million raw points)


def example_points(preprocess: PointPreprocess, num_points: int = 256, seed: int = 0) -> torch.Tensor:
    """Raw points [num_points, load_dim] for tracing: xyz uniform inside the range filter's box (or
    [-10, 10]^3), the other columns normal with the normalisation's means and deviations. Only their shapes
    matter to the trace."""
    gen = torch.Generator().manual_seed(seed)
    ranges = [arg for name, arg in preprocess.steps if name == "range filter"]
    lo, hi = (torch.tensor(ranges[0][:3]), torch.tensor(ranges[0][3:])) if ranges else \
        (torch.full((3,), -10.0), torch.full((3,), 10.0))
    xyz = lo + (hi - lo) * (0.05 + 0.9 * torch.rand(num_points, 3, generator=gen))
    feats = torch.randn(num_points, preprocess.load_dim - 3, generator=gen)
    if preprocess.normalise:
        feats = feats * preprocess.norm_std[3:] + preprocess.norm_mean[3:]
    return torch.cat([xyz, feats], dim=1)


def package_metadata(preprocess: PointPreprocess, class_names: Sequence[str], precision: str,
                     feature_names: Optional[Sequence[str]] = None, extra: Optional[Dict[str, str]] = None
                     ) -> Dict[str, str]:
    """The `rgd3d.*` strings stored in the package (AOTInductor metadata is str -> str)."""
    meta = {
        "rgd3d.format_version": FORMAT_VERSION,
        "rgd3d.point_dim": str(preprocess.load_dim),
        "rgd3d.detector_point_dim": str(len(preprocess.use_dim)),
        "rgd3d.class_names": json.dumps(list(class_names)),
        "rgd3d.precision": precision,
        "rgd3d.preprocess": preprocess.describe(),
        "rgd3d.torch_version": torch.__version__,
    }
    if feature_names is not None:
        meta["rgd3d.point_features"] = json.dumps(list(feature_names))
    for key, value in (extra or {}).items():
        meta[f"rgd3d.{key}"] = str(value)
    return meta


def export_program(module: nn.Module, example: torch.Tensor) -> torch.export.ExportedProgram:
    """torch.export of `module(points)` with the number of points dynamic, from 1 to MAX_POINTS."""
    num_points = torch.export.Dim("num_points", min=1, max=MAX_POINTS)
    with torch.no_grad():
        return torch.export.export(module, (example,), dynamic_shapes={"points": {0: num_points}}, strict=False)


def _compile(program: torch.export.ExportedProgram, options: dict) -> list:
    """AOTInductor compilation of one program into the files `package_aoti` bundles."""
    args, kwargs = program.example_inputs
    # No freezing (BatchNorm folding, weight pre-packing): inductor's freezing pass fails on the data-dependent
    # sizes of radius_neighbors and the range filter (torch 2.13: "AssertionError: u17 -> u1").
    return torch._inductor.aot_compile(program.module(check_guards=False), args, kwargs,
                                       options=dict(options, **{"aot_inductor.package": True}))


def export_detector(detector: nn.Module, preprocess: PointPreprocess, package_path: str,
                    class_names: Sequence[str], example: Optional[torch.Tensor] = None,
                    feature_names: Optional[Sequence[str]] = None, extra_metadata: Optional[Dict[str, str]] = None
                    ) -> str:
    """Exports `detector` (eval mode, on its device) as an AOTInductor package of two models.

    `PREPROCESS_MODEL`: raw points [N >= 1, load_dim] -> the points the detector sees [M, C] (M may be 0);
    `DETECTOR_MODEL`: those points [M >= 1, C] -> (boxes [K, 7], scores [K], labels [K]), traced from
    `rewrite_for_export(detector)` (the same function, laid out for the compiled convolutions). The runner
    skips the second for an empty frame.

    Args:
        detector: the trained detector (see `DetectorGraph`), in fp32 or after `to_bf16_convolutions` (the
            caller has checked that the device supports bf16).
        preprocess: the config's test pipeline in torch (`PointPreprocess.from_transforms`).
        package_path: where the `.pt2` goes (its folder is created).
        class_names: the names of the label ids.
        example: raw points to trace with [N, load_dim] (default: `example_points`).
        feature_names: the names of the raw point columns (stored for the user).
        extra_metadata: more `rgd3d.<key>` strings (e.g. the config and checkpoint used).

    Returns:
        The package path.
    """
    from torch._inductor.package import package_aoti

    if not str(package_path).endswith(".pt2"):
        raise ValueError(f"the package path must end in .pt2, got {package_path}")
    device = next(detector.parameters()).device
    preprocess = preprocess.to(device).eval()
    example = (example_points(preprocess) if example is None else example).to(device=device, dtype=torch.float32)
    with torch.no_grad():
        frame = preprocess(example)
    if frame.shape[0] < 2:
        raise ValueError(f"the example frame keeps {frame.shape[0]} points after the preprocessing "
                         f"({preprocess.describe()}); tracing needs at least 2")
    graph = DetectorGraph(rewrite_for_export(detector)).eval()
    metadata = package_metadata(preprocess, class_names, model_precision(detector), feature_names, extra_metadata)
    files = {PREPROCESS_MODEL: _compile(export_program(preprocess, example), {}),
             DETECTOR_MODEL: _compile(export_program(graph, frame), {"aot_inductor.metadata": metadata})}
    os.makedirs(os.path.dirname(os.path.abspath(package_path)), exist_ok=True)
    return package_aoti(package_path, files)

"""The whole detector as an OpenVINO folder: torch.export, `openvino.convert_model`, NNCF int8, the manifest.

The folder holds two models at batch 1 with a dynamic number of points, as the `.pt2` package does: the config's
test pipeline (`PointPreprocess`) and the detector (`DetectorGraph`: the encoder, the splat, the dense network,
the decoding and the circle NMS), with the compiled ops as OpenVINO extension ops whose library is copied into
the folder. The detector is converted in fp32; 'bf16' is a run-time choice of the CPU plugin (the manifest asks
the loader for it) and 'int8' quantizes the dense network's convolutions with NNCF (`deploy/int8.py`).
"""
import json
import os
import shutil
from typing import Dict, Optional, Sequence

import numpy as np
import torch
from torch import nn

from .export import example_points, export_program
from .graph import DetectorGraph
from .int8 import bev_maps, dense_model, quantize_detector
from .openvino.manifest import DENSE_MODEL, DETECTOR_MODEL, FORMAT_VERSION, PREPROCESS_MODEL, write_manifest
from .openvino.ops_library import EXTENSION_OPS, ops_library_path
from .openvino.runner import import_openvino
from .preprocess import PointPreprocess

OPENVINO_PRECISIONS = ("fp32", "bf16", "int8")


def _boolean_outputs_through_u8(model) -> None:
    """Routes each boolean output of an extension op through Convert(u8) and back: the CPU plugin keeps such an
    output as `boolean`, which its fused elementwise kernels refuse ("unsupported src_prc: boolean"), while
    its own Convert from u8 yields the boolean layout they take. Same values."""
    from openvino import opset13

    for op in model.get_ordered_ops():
        if op.get_type_name() not in EXTENSION_OPS:
            continue
        for out in op.outputs():
            if out.get_element_type().get_type_name() != "boolean":
                continue
            targets = list(out.get_target_inputs())
            back = opset13.convert(opset13.convert(out, "u8"), "boolean")
            for target in targets:
                target.replace_source_output(back.output(0))


def convert(module: nn.Module, example: torch.Tensor, extension: Optional[str] = None):
    """torch.export of `module(points)` (points dynamic), then `openvino.convert_model` -> ov.Model."""
    ov = import_openvino()
    program = export_program(module, example)
    model = ov.convert_model(program, extension=[extension] if extension else None)
    _boolean_outputs_through_u8(model)
    return model


def export_openvino(detector: nn.Module, preprocess: PointPreprocess, folder: str, class_names: Sequence[str],
                    precision: str = "fp32", calibration_frames: Optional[Sequence[np.ndarray]] = None,
                    example: Optional[torch.Tensor] = None, feature_names: Optional[Sequence[str]] = None,
                    extra: Optional[Dict] = None) -> Dict:
    """Writes `folder` (created; existing model files in it are replaced) and returns its manifest.

    Args:
        detector: the trained detector in fp32 and eval mode, on the CPU.
        preprocess: the config's test pipeline in torch (`PointPreprocess.from_transforms`).
        folder: the output folder.
        class_names: the names of the label ids.
        precision: 'fp32', 'bf16' (the CPU plugin's bf16, where the CPU has it) or 'int8'.
        calibration_frames: for int8, the detector's points of each calibration frame ([M_i, C] float32, after
            the test pipeline).
        example: raw points to trace with [N, load_dim] (default: `example_points`).
        feature_names: the names of the raw point columns.
        extra: more manifest entries (e.g. the config and checkpoint used).
    """
    if precision not in OPENVINO_PRECISIONS:
        raise ValueError(f"precision must be one of {OPENVINO_PRECISIONS}, got {precision!r}")
    if precision == "int8" and not calibration_frames:
        raise ValueError("int8 needs calibration frames (the config's train split)")
    ov = import_openvino()
    library = ops_library_path()
    preprocess = preprocess.cpu().eval()
    example = (example_points(preprocess) if example is None else example).to(dtype=torch.float32)
    with torch.no_grad():
        frame = preprocess(example)
    if frame.shape[0] < 2:
        raise ValueError(f"the example frame keeps {frame.shape[0]} points after the preprocessing "
                         f"({preprocess.describe()}); tracing needs at least 2")
    detector = detector.eval()
    preprocess_model = convert(preprocess, example)
    detector_model = convert(DetectorGraph(detector).eval(), frame, library)
    manifest = dict(format_version=FORMAT_VERSION, point_dim=preprocess.load_dim,
                    detector_point_dim=len(preprocess.use_dim), class_names=list(class_names),
                    point_features=list(feature_names) if feature_names is not None else [],
                    precision=precision, preprocess=preprocess.describe(),
                    ops_library=os.path.basename(library), openvino_version=ov.get_version(),
                    torch_version=torch.__version__)
    if precision == "int8":
        detector_model, dense, manifest["int8"] = quantize_detector(detector, detector_model, calibration_frames)
    else:
        dense = dense_model(detector, bev_maps(detector, [frame.numpy()])[0])
    manifest.update(extra or {})
    os.makedirs(folder, exist_ok=True)
    ov.save_model(preprocess_model, os.path.join(folder, PREPROCESS_MODEL), compress_to_fp16=False)
    ov.save_model(detector_model, os.path.join(folder, DETECTOR_MODEL), compress_to_fp16=False)
    ov.save_model(dense, os.path.join(folder, DENSE_MODEL), compress_to_fp16=False)
    shutil.copyfile(library, os.path.join(folder, manifest["ops_library"]))
    write_manifest(folder, json.loads(json.dumps(manifest)))
    return manifest

"""int8 for the OpenVINO export: NNCF post-training quantization of the dense network, with the convolutions
whose quantization costs accuracy kept in float.

Only the dense network (backbone, neck, projection, head: the convolutions, 95 % of the compute at the paper's
sizes) is quantized; the encoder, the splat, the decoding and the NMS stay in float. Which convolutions stay in
float is measured, not assumed, for each checkpoint:

1. The dense network alone (BEV map -> the head's maps) is converted and quantized with the calibration
   frames' BEV maps, its weights left as FakeQuantize nodes so that each convolution can be switched back.
2. Sensitivity: the convolutions whose quantizers add the most noise to their input and weights
   (||FQ(x) - x|| / ||x||, one inference) are the candidates; for each, the error of the head's maps against
   fp32 (the mean over maps and frames of ||q - f|| / ||f||) with that convolution alone in float is
   measured, against the error with all in int8.
3. The convolutions whose float version removes at least `KEEP_FLOAT_FRACTION` of the all-int8 error, at
   most `MAX_FLOAT_CONVOLUTIONS` of them, most helpful first, form the ignored scope. (On the demo checkpoint
   it is the backbone's first convolution: its input is the splat's sparse map, whose peaks and faint
   Gaussians one 8-bit scale cannot both hold.)
4. The whole detector is quantized with the same frames and that ignored scope.

Deterministic: the same checkpoint and frames give the same model (NNCF's statistics are computed in frame
order, and the selection is a fixed rule).
"""
import logging
from typing import Dict, List, Sequence, Set, Tuple

import numpy as np
import torch
from torch import nn

from .openvino.ops_library import SPLAT_OP
from .openvino.runner import import_deploy_package, import_openvino

KEEP_FLOAT_FRACTION = 0.1
MAX_FLOAT_CONVOLUTIONS = 3
SENSITIVITY_FRAMES = 8  # the first calibration frames, for the sensitivity run
SENSITIVITY_CANDIDATES = 8  # the convolutions measured end to end (a compile each)
CONV_TYPES = ("Convolution", "GroupConvolution", "ConvolutionBackpropData", "GroupConvolutionBackpropData")


def import_nncf():
    """The `nncf` module (its per-node INFO log silenced), or an ImportError that says how to install it."""
    nncf = import_deploy_package("nncf", "int8")
    nncf.set_log_level(logging.WARNING)
    return nncf


class _FlatDense(nn.Module):
    """The dense network with its maps as a flat tuple (task by task, keys sorted): what an OpenVINO model
    returns."""

    def __init__(self, dense: nn.Module) -> None:
        super().__init__()
        self.dense = dense

    def forward(self, bev: torch.Tensor) -> Tuple[torch.Tensor, ...]:
        return tuple(task[key] for task in self.dense(bev) for key in sorted(task))


def bev_maps(detector: nn.Module, frames: Sequence[np.ndarray]) -> List[np.ndarray]:
    """The BEV map [1, C, H, W] float32 that `detector.bev_map` makes of each frame's points [M, C]."""
    maps = []
    with torch.no_grad():
        for points in frames:
            inputs = detector.data_preprocessor(dict(inputs=dict(points=[torch.from_numpy(points)])), False)
            maps.append(detector.bev_map(inputs["inputs"]).numpy())
    return maps


def dense_model(detector: nn.Module, example: np.ndarray):
    """The detector's dense network as an ov.Model (BEV map [1, C, H, W] -> the head's maps, flat)."""
    ov = import_openvino()
    with torch.no_grad():
        program = torch.export.export(_FlatDense(detector.dense_network()).eval(), (torch.from_numpy(example),),
                                      strict=False)
    return ov.convert_model(program)


def convolutions(model) -> list:
    """The model's convolution nodes in topological order."""
    return [op for op in model.get_ordered_ops() if op.get_type_name() in CONV_TYPES]


def _convolutions_by_weights(model) -> Dict[Tuple, str]:
    """{the weights (shape and bytes, after constant folding): the convolution's name} of an fp32 model. The
    dense network and the whole detector are traced from the same modules, but their graphs may order the
    head's branches differently: the weights find the same convolution in both."""
    from openvino import passes

    folded = model.clone()
    manager = passes.Manager()
    manager.register_pass(passes.ConstantFolding())
    manager.run_passes(folded)
    found = {}
    for conv in convolutions(folded):
        weights = conv.input_value(1).get_node()
        if weights.get_type_name() != "Constant":
            raise ValueError(f"{conv.get_friendly_name()}: its weights do not fold to a constant "
                             f"({weights.get_type_name()})")
        data = weights.get_data()
        key = (data.shape, data.tobytes())
        if key in found:
            raise ValueError(f"{conv.get_friendly_name()} and {found[key]} have the same weights: the convolutions "
                             f"cannot be told apart")
        found[key] = conv.get_friendly_name()
    return found


def _relative_error(model, inputs: Sequence[np.ndarray], reference: Sequence[Sequence[np.ndarray]]) -> float:
    """The mean over frames and outputs of ||y - y_ref|| / ||y_ref||."""
    ov = import_openvino()
    request = ov.Core().compile_model(model, "CPU", {"INFERENCE_PRECISION_HINT": "f32"}).create_infer_request()
    errors = []
    for x, want in zip(inputs, reference):
        request.infer([x])
        for i, ref in enumerate(want):
            got = request.get_output_tensor(i).data.astype(np.float64)
            errors.append(np.linalg.norm(got - ref) / max(np.linalg.norm(ref), 1e-12))
    return float(np.mean(errors))


def _with_float_convolution(quantized, name: str):
    """A copy of `quantized` in which the convolution `name` reads its input and weights before their
    FakeQuantize nodes."""
    model = quantized.clone()
    conv = next(op for op in model.get_ordered_ops() if op.get_friendly_name() == name)
    for port in conv.inputs():
        source = port.get_source_output().get_node()
        if source.get_type_name() == "FakeQuantize":
            port.replace_source_output(source.input_value(0))
    return model


def _quantizer_noise(quantized, inputs: Sequence[np.ndarray]) -> List[float]:
    """Per convolution of a FakeQuantize model, the relative error its quantizers put into its input and its
    weights, ||FQ(x) - x|| / ||x|| summed over both, over `inputs` (one inference, the quantizers' inputs and
    outputs as extra model outputs)."""
    ov = import_openvino()
    model = quantized.clone()

    def key(output) -> Tuple[str, int]:
        return output.get_node().get_friendly_name(), output.get_index()

    pairs, taps = [], []  # per convolution: its quantizers' (input, output) keys; every tensor to read
    for conv in convolutions(model):
        mine = []
        for port in conv.inputs():
            source = port.get_source_output().get_node()
            if source.get_type_name() == "FakeQuantize":
                mine.append((key(source.input_value(0)), key(source.output(0))))
                taps += [source.input_value(0), source.output(0)]
        pairs.append(mine)
    model.add_outputs(taps)
    # An output's Result reads the tapped tensor: its key finds the output's index (add_outputs merges repeats).
    where = {key(out.get_node().input_value(0)): j for j, out in enumerate(model.outputs)}
    request = ov.Core().compile_model(model, "CPU", {"INFERENCE_PRECISION_HINT": "f32"}).create_infer_request()
    noise = np.zeros(len(pairs))
    for x in inputs:
        request.infer([x])

        def value(k):
            return request.get_output_tensor(where[k]).data.astype(np.float64)

        for c, mine in enumerate(pairs):
            for i, o in mine:
                before = value(i)
                noise[c] += np.linalg.norm(value(o) - before) / max(np.linalg.norm(before), 1e-12)
    return list(noise / len(inputs))


def sensitivity(fp32, maps: Sequence[np.ndarray]) -> Tuple[List[Dict], float, List[str]]:
    """The convolutions of the dense network whose int8 costs the most accuracy.

    The `SENSITIVITY_CANDIDATES` convolutions whose quantizers add the most noise (`_quantizer_noise`) are the
    candidates; for each, the error of the head's maps with it alone in float is measured against the error
    with all in int8.

    Args:
        fp32: the dense network's ov.Model (`dense_model`).
        maps: the calibration frames' BEV maps [1, C, H, W].

    Returns:
        rows (index, name, weight shape, quantizer noise, and for the candidates error and gain) in convolution
        order, the all-int8 error, and the names of the convolutions to keep in float (the rule of this
        module's docstring).
    """
    nncf = import_nncf()
    ov = import_openvino()
    compiled = ov.Core().compile_model(fp32, "CPU", {"INFERENCE_PRECISION_HINT": "f32"})
    probe = list(maps[:SENSITIVITY_FRAMES])
    reference = [[compiled(x)[i].astype(np.float64) for i in range(len(fp32.outputs))] for x in probe]
    quantized = nncf.quantize(fp32, nncf.Dataset(list(maps)), subset_size=len(maps),
                              advanced_parameters=nncf.AdvancedQuantizationParameters(
                                  backend_params={"compress_weights": False}))
    base = _relative_error(quantized, probe, reference)
    convs = convolutions(quantized)
    noise = _quantizer_noise(quantized, probe)
    rows = [dict(index=i, name=c.get_friendly_name(), weight_shape=list(c.input(1).get_shape()),
                 quantizer_noise=float(noise[i])) for i, c in enumerate(convs)]
    candidates = sorted(range(len(convs)), key=lambda i: (-noise[i], i))[:SENSITIVITY_CANDIDATES]
    for i in sorted(candidates):
        error = _relative_error(_with_float_convolution(quantized, rows[i]["name"]), probe, reference)
        rows[i].update(error=error, gain=base - error)
    ranked = sorted((rows[i] for i in candidates), key=lambda row: (-row["gain"], row["index"]))
    keep = [row["name"] for row in ranked if row["gain"] >= KEEP_FLOAT_FRACTION * base][:MAX_FLOAT_CONVOLUTIONS]
    return rows, base, keep


def dense_region(model) -> Set[str]:
    """The names of the whole detector's nodes between the splat and the last convolutions: the dense network
    (the splat's descendants that are ancestors of a convolution)."""
    ops = model.get_ordered_ops()
    splats = [op for op in ops if op.get_type_name() == SPLAT_OP]
    if len(splats) != 1:
        raise ValueError(f"the detector model has {len(splats)} {SPLAT_OP} nodes, expected one")
    after = {splats[0].get_friendly_name()}
    for op in ops:  # topological order: a node follows the splat if one of its inputs does
        if any(port.get_source_output().get_node().get_friendly_name() in after for port in op.inputs()):
            after.add(op.get_friendly_name())
    before = {conv.get_friendly_name() for conv in convolutions(model)}
    for op in reversed(ops):
        if op.get_friendly_name() in before:
            before.update(port.get_source_output().get_node().get_friendly_name() for port in op.inputs())
    return (after & before) - {splats[0].get_friendly_name()}


def quantize_detector(detector: nn.Module, model, frames: Sequence[np.ndarray]):
    """The whole detector's ov.Model with its dense network in int8 (the rule of this module's docstring).

    Args:
        detector: the eager fp32 detector the model was converted from.
        model: its ov.Model (`openvino_export.convert` of `DetectorGraph`).
        frames: the calibration frames: the detector's points [M_i, C] float32 each.

    Returns:
        The quantized ov.Model, its dense network alone quantized the same way (for benchmarks), and a report
        for the manifest (the frames used, the sensitivity table, the convolutions kept in float).
    """
    nncf = import_nncf()
    frames = [np.ascontiguousarray(f, dtype=np.float32) for f in frames]
    maps = bev_maps(detector, frames)
    dense = dense_model(detector, maps[0])
    rows, base, keep = sensitivity(dense, maps)
    dense_by_name = {name: key for key, name in _convolutions_by_weights(dense).items()}
    whole = _convolutions_by_weights(model)
    if set(dense_by_name.values()) != set(whole):
        raise ValueError(f"the detector's {len(whole)} convolutions are not the dense network's {len(dense_by_name)}")
    names = [whole[dense_by_name[name]] for name in keep]
    for row in rows:  # named as in the detector's model (the dense one is only a means)
        row["name"] = whole[dense_by_name[row["name"]]]
    region = dense_region(model)
    outside = sorted(op.get_friendly_name() for op in model.get_ordered_ops() if op.get_friendly_name() not in region)
    scope = nncf.IgnoredScope(names=outside + names, validate=False)
    quantized = nncf.quantize(model, nncf.Dataset(frames), subset_size=len(frames), ignored_scope=scope)
    dense_scope = nncf.IgnoredScope(names=list(keep), validate=False)
    dense_quantized = nncf.quantize(dense, nncf.Dataset(maps), subset_size=len(maps), ignored_scope=dense_scope)
    quantizers = sum(op.get_type_name() == "FakeQuantize" for op in quantized.get_ordered_ops())
    report = dict(calibration_frames=len(frames), sensitivity_frames=min(len(frames), SENSITIVITY_FRAMES),
                  rule=f"keep in float each convolution whose float version removes >= {KEEP_FLOAT_FRACTION:.0%} of "
                       f"the all-int8 error of the head's maps (at most {MAX_FLOAT_CONVOLUTIONS})",
                  all_int8_error=base, sensitivity=rows, float_convolutions=names,
                  fake_quantize_nodes=quantizers)
    return quantized, dense_quantized, report

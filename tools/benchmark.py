"""Frames per second of a detector at batch 1, and time per stage (the authors' timing, ref §29, without its bugs).

    python tools/benchmark.py CONFIG [CHECKPOINT] [--samples 100] [--warmup 5] [--device cpu|cuda]
                              [--compare CONFIG2 [--compare-checkpoint CKPT2]] [--compile] [--json]
                              [--precision fp32|bf16] [--exported PACKAGE.pt2|DIR] [--compare-exported PACKAGE.pt2]
                              [--conv-profile]
                              [--cfg-options k=v ...] [--allow-unsafe-checkpoints] [--allow-partial-checkpoint]

Times `model.test_step(frame)` (host-to-device copy, voxelisation for pillar models, encoder, splat or
scatter, backbone, neck, head, decoding and circle NMS) between device synchronisations, after warm-up,
over the config's test frames preloaded in memory (data loading is excluded, as in the authors' timing). Stage times
come from a second pass. `--compare` benchmarks a second config in the same run, alternating the two
models frame by frame so both meet the same machine load (fps_ratio = fps of CONFIG / fps of CONFIG2).
`--compile` also times the tensor-mode forward (points -> head outputs) eager and under torch.compile.
`--precision bf16` runs the convolutional parts in bf16 (channels_last) and also times the fp32 model in
the same run. `--exported PACKAGE` (tools/export.py) times, interleaved on the same frames, eager fp32, eager
at --precision, the package (on the frames' raw point files: it runs the test pipeline itself) and, with
--compile, torch.compile of the package's function (raw points -> boxes, at --precision): `modes` in the
output, with each mode's speed-up over eager fp32. With an OpenVINO folder as --exported, its whole frame is
timed (on the raw points) and so is its dense part alone (DIR/dense.xml on the eager BEV maps: what the
convolutions cost in that runtime), with `--compare-exported` a `.pt2` package beside it. `--conv-profile`
adds to every mode the convolutions' FLOPs per frame, the time spent inside them and the rate they run at
(over --stage-samples frames; this machine's convolution throughput bounds every mode of a convolution-bound
model; OpenVINO modes from its per-layer performance counters). `--json` prints one JSON object as the last
line.
"""
import argparse
import json
import os
import time

import torch
from mmengine.config import DictAction
from mmengine.dataset import pseudo_collate

from rgd3d_plugin.apis import init_detector
from rgd3d_plugin.apis.model_building import build_test_dataset
from rgd3d_plugin.apis.pipeline import FramePipeline
from rgd3d_plugin.cli.errors import run_tool
from rgd3d_plugin.cli.tool_args import (
    add_partial_checkpoint_argument,
    add_unsafe_checkpoint_argument,
    apply_unsafe_checkpoint_argument,
)
from rgd3d_plugin.datasets.kitti_io import read_points
from rgd3d_plugin.deploy import OpenVINODetector, load
from rgd3d_plugin.deploy.graph import DetectorGraph
from rgd3d_plugin.deploy.openvino.manifest import DENSE_MODEL, is_exported_folder
from rgd3d_plugin.deploy.preprocess import PointPreprocess
from rgd3d_plugin.precision import PRECISIONS, model_precision
from rgd3d_plugin.profiling.conv_profile import convolution_rates
from rgd3d_plugin.profiling.timing import STAGES, StageTimer, synchronize, time_calls, time_interleaved
from rgd3d_plugin.runtime.checkpoint_fit import check_checkpoint_fits
from rgd3d_plugin.runtime.threads import apply_thread_policy

OPENVINO_CONV_LAYERS = ("Convolution", "Deconvolution", "GroupConvolution")


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description="Benchmark a 3D detector at batch 1")
    parser.add_argument("config")
    parser.add_argument("checkpoint", nargs="?", help="weights (random initialisation if omitted)")
    parser.add_argument("--samples", type=int, default=100, help="timed frames (test frames repeat if fewer)")
    parser.add_argument("--warmup", type=int, default=5, help="untimed frames first")
    parser.add_argument("--stage-samples", type=int, default=20, help="frames of the per-stage pass")
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    parser.add_argument("--compare", metavar="CONFIG2", help="a second config timed in the same run")
    parser.add_argument("--compare-checkpoint", metavar="CKPT2")
    parser.add_argument("--compile", action="store_true", help="also time torch.compile of the tensor forward")
    parser.add_argument("--json", action="store_true", help="print a JSON object as the last line")
    parser.add_argument("--precision", choices=PRECISIONS, default="fp32",
                        help="bf16: the convolutions in bf16 (fp32 where the device lacks it); fp32 timed too")
    parser.add_argument("--exported", metavar="PACKAGE",
                        help="a .pt2 package or OpenVINO folder of tools/export.py, timed in the same run")
    parser.add_argument("--compare-exported", metavar="PACKAGE.pt2",
                        help="a second export (e.g. the bf16 .pt2 package beside an OpenVINO folder), timed too")
    parser.add_argument("--conv-profile", action="store_true",
                        help="also profile each mode's convolutions (FLOPs per frame, time in them, GFLOP/s)")
    parser.add_argument("--cfg-options", nargs="+", action=DictAction, default={},
                        help="override entries of both configs, e.g. test_dataloader.dataset.data_root=DIR")
    add_unsafe_checkpoint_argument(parser)
    add_partial_checkpoint_argument(parser)
    args = parser.parse_args(argv)
    apply_unsafe_checkpoint_argument(args)
    for name in ("samples", "warmup", "stage_samples"):
        if getattr(args, name) < (1 if name != "warmup" else 0):
            parser.error(f"--{name.replace('_', '-')} must be positive, got {getattr(args, name)}")
    return args


def load_model_and_frames(config: str, checkpoint, cfg_options: dict, device: torch.device, count: int,
                          precision: str = "fp32", allow_partial: bool = False):
    """The model in eval mode on `device` (at `precision`), and up to `count` test frames as batch-1 collated
    batches, with the dataset. A checkpoint must fill the model exactly, unless `allow_partial`."""
    model = init_detector(config, checkpoint, device, cfg_options, precision)
    if checkpoint:
        check_checkpoint_fits(model, checkpoint, allow_partial)
    dataset = build_test_dataset(model.cfg)
    return model, [pseudo_collate([dataset[i]]) for i in range(min(count, len(dataset)))], dataset


@torch.no_grad()
def benchmark(runs, args: argparse.Namespace) -> list:
    """Times each (config, checkpoint) of `runs`, frame by frame in turn (a fair ratio on a busy machine)."""
    device = torch.device(args.device)
    loaded = [load_model_and_frames(config, ckpt, args.cfg_options, device, args.samples, args.precision,
                                    args.allow_partial_checkpoint) for config, ckpt in runs]
    timed = [[frames[i % len(frames)] for i in range(args.samples)] for _, frames, _ in loaded]
    all_times = time_interleaved([model.test_step for model, _, _ in loaded], timed, device, args.warmup)
    results = []
    for (config, ckpt), (model, frames, _), frames_timed, times in zip(runs, loaded, timed, all_times):
        with StageTimer(model, device) as timer:
            for frame in frames_timed[: args.stage_samples]:
                timer.run(lambda f=frame: model.test_step(f))
        result = dict(config=config, checkpoint=ckpt, device=str(device), precision=model_precision(model),
                      samples=len(times), unique_frames=len(frames), fps=len(times) / sum(times),
                      ms_per_frame=1e3 * sum(times) / len(times), stages_ms=timer.mean_ms())
        if args.compile:
            result["compile"] = compile_gain(model, frames, device, args.warmup)
        results.append(result)
    model, frames, dataset = loaded[0]
    if model_precision(model) == "bf16" or args.exported or args.conv_profile:
        results[0]["modes"] = deployment_modes(args, model, frames, dataset, device)
    return results


def raw_points(dataset, index: int, load_dim: int) -> torch.Tensor:
    """The unprocessed columns of a test frame's point file (what an exported package takes)."""
    return torch.from_numpy(read_points(dataset.get_data_info(index)["lidar_path"], load_dim))


def deployment_modes(args: argparse.Namespace, model, frames: list, dataset, device: torch.device) -> dict:
    """Eager fp32, eager at --precision, the package and (--compile) torch.compile, interleaved frame by frame.

    Returns:
        {mode: dict(ms_per_frame, speedup_vs_eager_fp32, speedup_vs_eager_same_precision)} (plus
        `first_call_s` for torch.compile, and with --conv-profile the `convolution_rates` entries); mode
        names end with their precision.
    """
    reference = model
    if model_precision(model) != "fp32":
        reference = init_detector(args.config, args.checkpoint, device, args.cfg_options, "fp32")
    calls = {"eager fp32": (reference.test_step, frames)}
    if model_precision(model) != "fp32":
        calls[f"eager {model_precision(model)}"] = (model.test_step, frames)
    first_call_s = None
    if args.exported and args.compile and not is_exported_folder(args.exported):
        transforms = FramePipeline(model.cfg, note_no_calib=False).transforms
        preprocess = PointPreprocess.from_transforms(transforms).to(device)
        raw = [raw_points(dataset, i, preprocess.load_dim).to(device) for i in range(len(frames))]
        # radius_neighbors' pair count is data-dependent: trace through it instead of breaking the graph.
        torch._dynamo.config.capture_dynamic_output_shape_ops = True
        compiled = torch.compile(torch.nn.Sequential(preprocess, DetectorGraph(model)).eval(), dynamic=True)
        start = time.perf_counter()
        compiled(raw[0])
        synchronize(device)
        first_call_s = time.perf_counter() - start
        calls[f"torch.compile {model_precision(model)}"] = (compiled, raw)
    for path in (args.exported, args.compare_exported):
        if path:
            calls.update(exported_calls(path, model, frames, dataset, device))
    timed = [[xs[i % len(xs)] for i in range(args.samples)] for _, xs in calls.values()]
    times = time_interleaved([fn for fn, _ in calls.values()], timed, device, args.warmup)
    ms = {name: 1e3 * sum(t) / len(t) for name, t in zip(calls, times)}
    modes = {}
    for name, v in ms.items():
        modes[name] = dict(ms_per_frame=v, speedup_vs_eager_fp32=ms["eager fp32"] / v)
        same = f"eager {name.split()[-1]}"  # the eager mode at this mode's precision, when timed
        if same in ms:
            modes[name]["speedup_vs_eager_same_precision"] = ms[same] / v
    if first_call_s is not None:
        modes[f"torch.compile {model_precision(model)}"]["first_call_s"] = first_call_s
    if args.exported and is_exported_folder(args.exported):
        whole = next(name for name in ms if name.startswith("openvino") and not name.endswith("alone"))
        modes[whole]["vs_dense_part_alone"] = ms[whole] / ms[f"{whole} dense part alone"]
    if args.conv_profile:
        profiled = {name: (fn, xs[: args.stage_samples]) for name, (fn, xs) in calls.items()
                    if not name.startswith("openvino")}
        rates = convolution_rates(profiled, (reference.test_step, frames[0]))
        for name, entry in rates.items():
            modes[name].update(entry)
        gflop = rates["eager fp32"]["conv_gflop"]
        for name, (fn, xs) in calls.items():
            if name.startswith("openvino"):
                modes[name].update(openvino_conv_profile(fn, xs[: args.stage_samples], gflop))
    return modes


def exported_calls(path: str, model, frames: list, dataset, device: torch.device) -> dict:
    """{mode: (fn, inputs)} of an export on the test frames' raw points: a `.pt2` package ('exported <precision>'),
    or an OpenVINO folder ('openvino <precision>', and its dense part alone on the eager BEV maps)."""
    if not is_exported_folder(path):
        runner = load(path, device)
        return {f"exported {runner.precision}": (runner, [raw_points(dataset, i, runner.point_dim).to(device)
                                                         for i in range(len(frames))])}
    runner = load(path)
    name = f"openvino {runner.precision}"
    calls = {name: (runner, [raw_points(dataset, i, runner.point_dim).numpy() for i in range(len(frames))])}
    maps = [model.bev_map(model.data_preprocessor(frame, False)["inputs"]).float().numpy() for frame in frames]
    calls[f"{name} dense part alone"] = (dense_part(path, runner), maps)
    return calls


def dense_part(folder: str, runner):
    """The folder's dense network alone (dense.xml, quantized as the whole model's), compiled as the runner's."""
    import openvino as ov

    request = ov.Core().compile_model(os.path.join(folder, DENSE_MODEL), "CPU",
                                      {"INFERENCE_PRECISION_HINT": runner.inference_precision,
                                       "PERFORMANCE_HINT": "LATENCY"}).create_infer_request()
    return lambda bev: request.infer([bev])


def openvino_conv_profile(runner, inputs: list, gflop: float) -> dict:
    """conv_ms, conv_share, conv_gflop and conv_gflops_per_s of an OpenVINO mode, from its performance counters
    (a second load of the same folder with them on)."""
    if not hasattr(runner, "manifest"):  # the dense part alone: its counters are the whole model's convolutions
        return {}
    profiled = OpenVINODetector(runner.folder, profile=True)
    conv_ms = total_ms = 0.0
    for x in inputs:
        start = time.perf_counter()
        profiled(x)
        total_ms += 1e3 * (time.perf_counter() - start)
        conv_ms += sum(ms for _, kind, _, ms in profiled.layer_times() if kind in OPENVINO_CONV_LAYERS)
    conv_ms, total_ms = conv_ms / len(inputs), total_ms / len(inputs)
    return dict(conv_ms=conv_ms, conv_share=conv_ms / total_ms, conv_gflop=gflop,
                conv_gflops_per_s=gflop / (conv_ms / 1e3))


def compile_gain(model, frames, device: torch.device, warmup: int) -> dict:
    """Tensor-mode forward (preprocessed points -> head outputs), eager vs torch.compile."""
    import torch._dynamo

    inputs = [model.data_preprocessor(f, False)["inputs"] for f in frames]
    eager = time_calls(lambda x: model(x, mode="tensor"), inputs, device, warmup)
    torch._dynamo.reset()
    torch._dynamo.utils.counters.clear()
    # radius_neighbors returns a data-dependent number of pairs (its fake kernel declares a dynamic size);
    # without this flag dynamo breaks the graph there instead of tracing through it.
    torch._dynamo.config.capture_dynamic_output_shape_ops = True
    compiled_fn = torch.compile(lambda x: model(x, mode="tensor"), dynamic=True)
    synchronize(device)
    start = time.perf_counter()
    compiled_fn(inputs[0])
    synchronize(device)
    compile_s = time.perf_counter() - start
    compiled = time_calls(compiled_fn, inputs, device, warmup)
    breaks = sum(torch._dynamo.utils.counters["graph_break"].values())
    return dict(eager_ms=1e3 * sum(eager) / len(eager), compiled_ms=1e3 * sum(compiled) / len(compiled),
                speedup=sum(eager) / sum(compiled), first_call_s=compile_s, graph_breaks=breaks)


def report(result: dict) -> str:
    lines = [f"{result['config']} on {result['device']} ({result['precision']}): {result['fps']:.2f} fps "
             f"({result['ms_per_frame']:.2f} ms per frame, {result['samples']} frames, batch 1)"]
    lines += [f"  {stage:<16} {result['stages_ms'][stage]:9.3f} ms" for stage in STAGES]
    if "compile" in result:
        c = result["compile"]
        lines.append(f"  tensor forward: eager {c['eager_ms']:.2f} ms, compiled {c['compiled_ms']:.2f} ms "
                     f"(x{c['speedup']:.2f}; first call {c['first_call_s']:.1f} s; {c['graph_breaks']} graph breaks)")
    for name, mode in result.get("modes", {}).items():
        first = f" (first call {mode['first_call_s']:.1f} s)" if "first_call_s" in mode else ""
        same = mode.get("speedup_vs_eager_same_precision")
        show_same = same is not None and not name.startswith("eager") and name.split()[-1] != "fp32"
        same = f", x{same:.2f} vs eager {name.split()[-1]}" if show_same else ""
        lines.append(f"  {name:<22} {mode['ms_per_frame']:9.2f} ms per frame  "
                     f"x{mode['speedup_vs_eager_fp32']:.2f} vs eager fp32{same}{first}")
        if "conv_ms" in mode:
            lines.append(f"  {'':<22} convolutions {mode['conv_ms']:.1f} ms ({mode['conv_share']:.0%} of the frame): "
                         f"{mode['conv_gflop']:.1f} GFLOP at {mode['conv_gflops_per_s']:.0f} GFLOP/s")
    return "\n".join(lines)


def main(argv=None) -> dict:
    args = parse_args(argv)
    runs = [(args.config, args.checkpoint)] + ([(args.compare, args.compare_checkpoint)] if args.compare else [])
    results = benchmark(runs, args)
    for result in results:
        print(report(result))
    out = results[0]
    if args.compare:
        out = dict(out, compare=results[1], fps_ratio=out["fps"] / results[1]["fps"])
        print(f"fps ratio {args.config} / {args.compare}: {out['fps_ratio']:.3f}")
    if args.json:
        print(json.dumps(out))
    return out


if __name__ == "__main__":
    apply_thread_policy()
    run_tool(main)

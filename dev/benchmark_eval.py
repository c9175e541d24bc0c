"""Times the KITTI-style evaluator on a VoD-val-sized synthetic set, beside the VoD devkit.

    python dev/benchmark_eval.py [--frames 1296] [--devkit-python PYTHON | --no-devkit] [--json OUT]

The devkit (vod-tudelft 1.0.3, which needs numba) runs in its own interpreter on the same files: by
default the one `bash tools/setup_devkit_env.sh` creates in this checkout (`.devkit-venv`, or
`$RGD3D_VOD_DEVKIT_PYTHON`), when it exists. Its first call includes numba's compilation, so the warm
time is the best of the later calls. Our 'vod' protocol runs with vod_devkit_1_0_3=True, and the
table reports the largest AP difference.
"""
import argparse
import json
import os
import tempfile

from benchlib import machine
from mmengine.logging import print_log

from rgd3d_plugin.datasets.kitti_io import write_kitti_result
from rgd3d_plugin.evaluation import evaluate_kitti_folders, kitti_eval
from rgd3d_plugin.profiling.timing import fastest
from rgd3d_plugin.testing.synthetic_annos import make_synthetic_annos
from rgd3d_plugin.testing.vod_devkit import DEVKIT_SETUP_SCRIPT, find_devkit_python, run_vod_devkit

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _max_diff(ours: dict, devkit: dict) -> float:
    return max(abs(ours[region][f"{c}_{m}"] - devkit[region][f"{c}_{m}_all"])
               for region in ("entire_area", "roi") for c in ("Car", "Pedestrian", "Cyclist") for m in ("3d", "bev"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=1296, help="frames (VoD val has 1296)")
    parser.add_argument("--objects", type=float, default=20.0, help="mean labelled objects per frame")
    parser.add_argument("--false-positives", type=float, default=5.0, help="mean unmatched detections per frame")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=3, help="timed runs each (best is reported)")
    parser.add_argument("--devkit-python", default=None,
                        help="interpreter of a separate env with vod-tudelft 1.0.3 and numba "
                             "(default: this checkout's .devkit-venv, when it exists)")
    parser.add_argument("--no-devkit", action="store_true", help="time our evaluator only")
    parser.add_argument("--json", default=None, help="write the figures to this JSON file")
    args = parser.parse_args()
    if args.no_devkit and args.devkit_python:
        parser.error("--no-devkit and --devkit-python exclude each other")
    if not args.no_devkit and args.devkit_python is None:
        default = find_devkit_python(REPO_ROOT)
        if os.path.isfile(default):
            args.devkit_python = default
        else:
            print_log(f"no VoD devkit at {default} (create it with `bash {DEVKIT_SETUP_SCRIPT}`): "
                      "timing our evaluator only", logger="current")

    gt, dt = make_synthetic_annos(args.frames, args.objects, args.false_positives, args.seed)
    out = dict(machine=machine(), frames=args.frames,
               gt_objects=int(sum(len(g["name"]) for g in gt)), detections=int(sum(len(d["name"]) for d in dt)))
    with tempfile.TemporaryDirectory() as tmp:
        gt_dir, dt_dir = os.path.join(tmp, "label_2"), os.path.join(tmp, "results")
        os.makedirs(gt_dir)
        os.makedirs(dt_dir)
        for i, (g, d) in enumerate(zip(gt, dt)):
            write_kitti_result(os.path.join(gt_dir, f"{i:05d}.txt"), g)
            write_kitti_result(os.path.join(dt_dir, f"{i:05d}.txt"), d)

        ours = kitti_eval(gt, dt, protocol="vod", vod_devkit_1_0_3=True)
        out["ours_in_memory_s"] = fastest(lambda: kitti_eval(gt, dt, protocol="vod", vod_devkit_1_0_3=True),
                                          args.repeats, warmup=False)
        out["ours_folders_s"] = fastest(lambda: evaluate_kitti_folders(gt_dir, dt_dir, "vod", vod_devkit_1_0_3=True),
                                        args.repeats, warmup=False)
        for protocol in ("tj4d", "kitti"):
            out[f"ours_{protocol}_in_memory_s"] = fastest(lambda: kitti_eval(gt, dt, protocol=protocol), args.repeats,
                                                          warmup=False)
        out["ours"] = ours
        if args.devkit_python:
            run = run_vod_devkit(args.devkit_python, [(gt_dir, dt_dir)], repeats=max(2, args.repeats))[0]
            out["devkit_first_call_s"] = run["times"][0]
            out["devkit_warm_s"] = min(run["times"][1:])
            out["devkit"] = run["result"]
            out["max_abs_ap_difference"] = _max_diff(ours, run["result"])
            out["devkit_warm_over_ours_folders"] = out["devkit_warm_s"] / out["ours_folders_s"]

    print(f"{out['machine']}: {args.frames} frames, {out['gt_objects']} labelled objects, "
          f"{out['detections']} detections")
    print(f"ours, vod, in memory      {out['ours_in_memory_s']:8.3f} s")
    print(f"ours, vod, from folders   {out['ours_folders_s']:8.3f} s")
    for protocol in ("tj4d", "kitti"):
        print(f"ours, {protocol:5s}, in memory    {out[f'ours_{protocol}_in_memory_s']:8.3f} s")
    if args.devkit_python:
        print(f"devkit 1.0.3, first call  {out['devkit_first_call_s']:8.3f} s (numba JIT included)")
        print(f"devkit 1.0.3, warm        {out['devkit_warm_s']:8.3f} s")
        print(f"devkit warm / ours (folders): {out['devkit_warm_over_ours_folders']:.1f}x; "
              f"largest AP difference {out['max_abs_ap_difference']:.3g}")
    for region, row in ours.items():
        print(region, " ".join(f"{k}={v:.2f}" for k, v in row.items()))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)


if __name__ == "__main__":
    main()

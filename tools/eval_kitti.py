"""Evaluates a folder of KITTI result files against a label folder and prints a table.

    python tools/eval_kitti.py --protocol vod GT_LABEL_DIR RESULT_DIR [--json OUT] [--vod-devkit-1-0-3]
    python tools/eval_kitti.py --protocol tj4d GT_LABEL_DIR RESULT_DIR [--tj4d-overall-map authors|official]

By default the frames are those with a result file (as the VoD devkit does); `--frame-ids FILE`
evaluates the ids listed one per line (an ImageSets split), and then a missing result file is an
error. The JSON is written to a temporary file and renamed, so an interrupted run leaves no partial
JSON behind.
"""
import argparse
import json
import os

from rgd3d_plugin.cli.errors import run_tool
from rgd3d_plugin.evaluation import evaluate_kitti_folders
from rgd3d_plugin.evaluation.metrics_table import format_metric_tables
from rgd3d_plugin.runtime.atomic_write import atomic_write


def _read_ids(path: str):
    if not os.path.isfile(path):
        raise FileNotFoundError(f"frame id file not found: {path}")
    with open(path) as f:
        return [line.strip() for line in f if line.strip()]


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("gt_label_dir", help="folder of ground-truth <frame>.txt labels")
    parser.add_argument("result_dir", help="folder of <frame>.txt detections (16 fields, last the score)")
    parser.add_argument("--protocol", choices=("vod", "tj4d", "kitti"), default="vod")
    parser.add_argument("--frame-ids", default=None, help="file with one frame id per line")
    parser.add_argument("--classes", nargs="+", default=None, help="classes (default: the protocol's)")
    parser.add_argument("--vod-devkit-1-0-3", action="store_true",
                        help="vod: reproduce vod-tudelft 1.0.3 (+0.01 rad on detections), as the paper")
    parser.add_argument("--tj4d-overall-map", choices=("authors", "official"), default=None,
                        help="tj4d: the overall mAP's overlaps, the authors' (default: Car and Truck strict, "
                             "Pedestrian and Cyclist loose, as the paper) or the official script's (Car and "
                             "Pedestrian loose, Cyclist and Truck strict)")
    parser.add_argument("--json", default=None, help="write the result dict to this JSON file")
    args = parser.parse_args(argv)

    options = {}
    if args.vod_devkit_1_0_3:
        if args.protocol != "vod":
            parser.error("--vod-devkit-1-0-3 applies to --protocol vod only")
        options["vod_devkit_1_0_3"] = True
    if args.tj4d_overall_map is not None:
        if args.protocol != "tj4d":
            parser.error("--tj4d-overall-map applies to --protocol tj4d only")
        options["tj4d_overall_map"] = args.tj4d_overall_map
    frame_ids = _read_ids(args.frame_ids) if args.frame_ids else None
    result = evaluate_kitti_folders(args.gt_label_dir, args.result_dir, args.protocol, frame_ids,
                                    args.classes, **options)
    print(format_metric_tables(result, prefix=args.protocol))
    if args.json:
        atomic_write(args.json, json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    run_tool(main)

"""Prepares VoD or TJ4DRadSet for training: info files and camera-FOV-cropped points.

    python tools/create_data.py vod --root-path data/vod [--out-dir DIR] [--radar-scans 1|3|5]
    python tools/create_data.py tj4d --root-path data/tj4d [--out-dir DIR]

Writes `<out-dir>/<prefix>_infos_<split>.pkl` for every `ImageSets/<split>.txt` and the cropped
points under `<out-dir>/.../velodyne_reduced/`. `--out-dir` defaults to the root when it is
writable; the out dir is the `data_root` of the dataset configs. See docs/datasets_prepare.md.
"""
import argparse
import os
import sys

from rgd3d_plugin.cli.errors import run_tool
from rgd3d_plugin.datasets.info_builder import create_infos, tj4d_layout, vod_layout


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", choices=["vod", "tj4d"])
    parser.add_argument("--root-path", required=True, help="the dataset as shipped")
    parser.add_argument("--out-dir", help="where the infos and velodyne_reduced/ go (default: the root)")
    parser.add_argument("--radar-scans", type=int, choices=[1, 3, 5], default=None,
                        help="VoD only: single-scan radar/ or the accumulated radar_3_scans/radar_5_scans "
                             "(default 5, the authors' choice, ref §1)")
    parser.add_argument("--image-shape", type=int, nargs=2, metavar=("H", "W"), default=None,
                        help="image size for frames without an image file (default: the dataset's, "
                             "see docs/datasets_prepare.md)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(argv)
    if not os.path.isdir(args.root_path):
        sys.exit(f"--root-path {args.root_path}: no such folder")
    out_dir = args.out_dir or args.root_path
    if args.out_dir is None and not os.access(args.root_path, os.W_OK):
        sys.exit(f"--root-path {args.root_path} is not writable: pass --out-dir")
    if args.dataset == "tj4d":
        if args.radar_scans not in (None, 1):
            sys.exit("--radar-scans applies to VoD only (TJ4DRadSet has one radar scan per frame)")
        layout = tj4d_layout(args.root_path)
    else:
        layout = vod_layout(args.root_path, args.radar_scans or 5)
    os.makedirs(out_dir, exist_ok=True)
    written = create_infos(layout, out_dir, image_shape_default=args.image_shape, progress=not args.no_progress)
    for split, path in written.items():
        print(f"{split}: {path}")
    return 0


if __name__ == "__main__":
    run_tool(main)

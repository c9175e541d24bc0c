"""Writes a synthetic radar dataset in the exact layout of View-of-Delft or TJ4DRadSet.

    python tools/make_synthetic.py --format vod --out data/synth_vod --frames 500 --seed 0 --radar-scans 5
    python tools/make_synthetic.py --format tj4d --out data/synth_tj4d --frames 100 --seed 0

Then prepare it like the real dataset: python tools/create_data.py vod --root-path data/synth_vod
(see docs/datasets.md for the layout and how its statistics compare with the real frames).
"""
import argparse
import pathlib
import sys
import time

from rgd3d_plugin.cli.errors import run_tool
from rgd3d_plugin.datasets.synthetic import generate_dataset, get_profile
from rgd3d_plugin.runtime.shared_data import shared_data_dir

REPO = pathlib.Path(__file__).resolve().parents[1]


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--format", required=True, choices=["vod", "tj4d"], help="the dataset layout to write")
    parser.add_argument("--out", required=True, help="the dataset root to write")
    parser.add_argument("--frames", type=int, required=True, help="number of labelled frames")
    parser.add_argument("--seed", type=int, default=0, help="non-negative seed (frame i depends on seed and i)")
    parser.add_argument("--radar-scans", type=int, choices=[1, 3, 5], default=1,
                        help="VoD: scans accumulated per cloud (5 writes radar/ and radar_5_scans/)")
    parser.add_argument("--val-fraction", type=float, default=0.2,
                        help="share of frames in the held-out split (VoD val, TJ4D test)")
    parser.add_argument("--shared-data", type=pathlib.Path, default=shared_data_dir(REPO),
                        help="the real sample frames, whose calibration file every frame copies (default "
                             "$RGD3D_SHARED_DATA, else ../shared/data beside the repository; absent: the same "
                             "numbers, typed)")
    return parser.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(argv)
    start = time.perf_counter()
    try:
        sample = args.shared_data / get_profile(args.format).calib_sample
        summary = generate_dataset(args.format, args.out, args.frames, args.seed, args.radar_scans,
                                   args.val_fraction, calib_file=sample if sample.is_file() else None)
    except (ValueError, TypeError) as e:
        print(f"make_synthetic.py: error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {summary['frames']} {args.format} frames to {args.out} in {time.perf_counter() - start:.1f} s")
    print(f"splits: {summary['splits']}")
    print(f"points: {summary['points']}")
    print(f"label lines: {dict(sorted(summary['objects'].items()))}")
    return 0


if __name__ == "__main__":
    run_tool(main)

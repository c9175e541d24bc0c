"""Compares the synthetic generator's statistics with the real sample frames (the table of docs/datasets.md).

    python dev/synthetic_stats.py --frames 200 --seed 0

Generates synthetic VoD (1 and 5 scans) and TJ4D sets in a temporary folder, reads them and the real
frames of ../shared/data through the datasets' own readers, and prints a markdown table: points per
frame, points inside the evaluation range, the share of in-range points inside a labelled box, points
per object by class (median; p10 to p90; median within / beyond 25 m; share empty; count) and the
p5 / p50 / p95 of the feature columns of the in-range points. Boxes are the labels converted to the radar
frame (datasets.ground_truth.radar_ground_truth); a point counts for a box when it lies inside it.
"""
import argparse
import pathlib
import sys
import tempfile

import numpy as np

from rgd3d_plugin.datasets.ground_truth import radar_ground_truth
from rgd3d_plugin.datasets.kitti_io import read_calib, read_label, read_points, read_split
from rgd3d_plugin.datasets.synthetic import generate_dataset, get_profile
from rgd3d_plugin.runtime.shared_data import shared_data_dir
from rgd3d_plugin.structures.boxes import points_in_boxes

REPO = pathlib.Path(__file__).resolve().parents[1]

RANGES = {"vod": [0, -25.6, -3, 51.2, 25.6, 2], "tj4d": [0, -39.68, -4, 69.12, 39.68, 2]}  # ref §1
FEATURES = {"vod": ["RCS", "v_r", "v_r_comp", "time"], "tj4d": ["V_r", "Range", "Power", "Alpha", "Beta"]}
CLASSES = {"vod": ["Car", "Pedestrian", "Cyclist"], "tj4d": ["Car", "Pedestrian", "Cyclist", "Truck"]}
NEAR = 25.0  # m, the split of the per-object counts


def frame_stats(root: pathlib.Path, fmt: str, ids):
    """Per-frame point counts, per-object (class, distance, points) and the in-range feature rows."""
    per_frame, in_range, inside_share, objects, rows = [], [], [], [], []
    limit = np.array(RANGES[fmt])
    for frame_id in ids:
        points = read_points(str(root / "velodyne" / f"{frame_id}.bin"), 7 if fmt == "vod" else 8)
        annos = read_label(str(root / "label_2" / f"{frame_id}.txt"))
        calib = read_calib(str(root / "calib" / f"{frame_id}.txt"))
        boxes, names = radar_ground_truth(annos, calib)
        mask = points_in_boxes(points.astype(np.float64), boxes)  # [N, M]
        ranged = np.all((points[:, :3] > limit[:3]) & (points[:, :3] < limit[3:]), axis=1)
        per_frame.append(len(points))
        in_range.append(int(ranged.sum()))
        inside_share.append(mask[ranged].any(1).mean() if ranged.any() else 0.0)
        rows.append(points[ranged, 3:])
        dist = np.hypot(boxes[:, 0], boxes[:, 1])
        objects += list(zip(names, dist, mask.sum(0)))
    return np.array(per_frame), np.array(in_range), float(np.mean(inside_share)), objects, np.concatenate(rows)


def _spread(values) -> str:
    return f"{int(values.min()):,} to {int(values.max()):,} (median {int(np.median(values)):,})"


def object_cell(objects, name) -> str:
    counts = np.array([n for c, _, n in objects if c == name])
    if not len(counts):
        return "none"
    dist = np.array([d for c, d, _ in objects if c == name])
    near = f"{np.median(counts[dist < NEAR]):g}" if (dist < NEAR).any() else "-"
    far = f"{np.median(counts[dist >= NEAR]):g}" if (dist >= NEAR).any() else "-"
    p10, p90 = np.percentile(counts, [10, 90])
    return (f"{np.median(counts):g}; {p10:g} to {p90:g}; {near} / {far}; {np.mean(counts == 0):.2f} "
            f"({len(counts)})")


def feature_cell(rows, fmt) -> str:
    p = np.percentile(rows, [5, 50, 95], axis=0)
    return "; ".join(f"{name} {p[0, i]:.1f} / {p[1, i]:.1f} / {p[2, i]:.1f}" for i, name in enumerate(FEATURES[fmt]))


def table(columns) -> str:
    """Markdown table: one column per (title, fmt, stats)."""
    lines = ["| | " + " | ".join(title for title, _, _ in columns) + " |",
             "| --- |" + " --- |" * len(columns)]
    labels = ["points per frame", "inside the evaluation range (no FOV crop)", "share of in-range points in a box"]
    cells = [[_spread(s[0]) for _, _, s in columns], [_spread(s[1]) for _, _, s in columns],
             [f"{s[2]:.2f}" for _, _, s in columns]]
    names = sorted({n for _, fmt, _ in columns for n in CLASSES[fmt]}, key=["Car", "Pedestrian", "Cyclist",
                                                                              "Truck"].index)
    for name in names:
        labels.append(f"points per {name} (median; p10 to p90; median within / beyond {NEAR:g} m; share empty (n))")
        cells.append([object_cell(s[3], name) if name in CLASSES[fmt] else "n/a" for _, fmt, s in columns])
    labels.append("feature columns after xyz, p5 / p50 / p95 (in-range points)")
    cells.append([feature_cell(s[4], fmt) for _, fmt, s in columns])
    lines += ["| " + label + " | " + " | ".join(row) + " |" for label, row in zip(labels, cells)]
    return "\n".join(lines)


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=200, help="synthetic frames per set")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--shared-data", type=pathlib.Path, default=None, help="the real sample frames")
    return parser.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(argv)
    shared = args.shared_data or shared_data_dir(REPO)
    vod_real = shared / "vod_example" / "radar"
    tj4d_real = shared / "tj4d_sample"
    if not vod_real.is_dir() or not tj4d_real.is_dir():
        print(f"synthetic_stats.py: error: real sample frames not found under {shared}", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        generate_dataset("vod", tmp / "vod", args.frames, args.seed, radar_scans=5,
                         calib_file=shared / get_profile("vod").calib_sample)
        generate_dataset("tj4d", tmp / "tj4d", args.frames, args.seed,
                         calib_file=shared / get_profile("tj4d").calib_sample)
        ids_vod = [f"{i:05d}" for i in range(args.frames)]
        ids_tj4d = [f"{i:06d}" for i in range(args.frames)]
        columns = [
            ("VoD real (3 frames, 1 scan)", "vod",
             frame_stats(vod_real / "training", "vod", read_split(str(vod_real / "ImageSets" / "full.txt")))),
            (f"VoD synthetic ({args.frames}, 1 scan)", "vod", frame_stats(tmp / "vod/radar/training", "vod", ids_vod)),
            (f"VoD synthetic ({args.frames}, 5 scans)", "vod",
             frame_stats(tmp / "vod/radar_5_scans/training", "vod", ids_vod)),
            ("TJ4D real (41 frames)", "tj4d",
             frame_stats(tj4d_real / "training", "tj4d", read_split(str(tj4d_real / "ImageSets" / "full.txt")))),
            (f"TJ4D synthetic ({args.frames})", "tj4d", frame_stats(tmp / "tj4d/training", "tj4d", ids_tj4d)),
        ]
    print(table(columns))
    return 0


if __name__ == "__main__":
    sys.exit(main())

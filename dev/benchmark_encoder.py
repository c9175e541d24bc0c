"""Times PGE + splat against voxelize + PillarFeatureNet + PointPillarsScatter, and radius_neighbors vs N x N.

Encoder pairs: forward only (inference, eval mode, no grad), batch 1, the authors' encoder config against the
CenterPoint-Pillar baseline's (pillars 0.16 m, max 10 points, legacy=False), on
  - VoD 1-scan: the three real frames of ../shared/data/vod_example (normalised, range-filtered);
  - VoD 5-scan density: each frame plus four copies jittered by N(0, 0.2 m) in x, y (time −1 … −4), which
    stands in for the accumulated 5-scan clouds that are not in the sample;
  - TJ4D 1-scan: three real frames; TJ4D 5-scan density: five consecutive real scans concatenated.
Each row is the median over the frames of per-frame fastest-of-7 times, pillar and PGE measured alternately
in this run. radius_neighbors: compiled CPU op at N = 2,000, 20,000, 100,000 uniform points at radar-like
constant density, time and peak memory (a fresh process per N; peak RSS above the baseline, from
/proc/self/status after resetting VmHWM), against the N x N approach (cdist + mask),
which is measured where it fits and otherwise reported with the memory it needs. Usage:

    python dev/benchmark_encoder.py [--json] [--quick] [--threads N] [--data ../shared/data]

With --json the last line is one JSON object with pge_over_pillar (the worst ratio),
radius_neighbors_s_per_point ({N: seconds per point}) and every row.
"""
import argparse
import json
import pathlib
import statistics
import subprocess
import sys

import numpy as np
import torch
from mmengine.config import Config

from rgd3d_plugin.models.encoders import PillarFeatureNet, PointGaussianEncoder
from rgd3d_plugin.models.scatters import GaussianSplatScatter, PointPillarsScatter
from rgd3d_plugin.models.voxelization import Voxelization
from rgd3d_plugin.profiling.timing import fastest
from rgd3d_plugin.runtime.shared_data import shared_data_dir
from rgd3d_plugin.structures.points import in_range_mask, normalise_columns

DEV = pathlib.Path(__file__).resolve().parent
CONFIGS = DEV.parent / "configs"
# name: (sub-folder of the frames, the dataset config (its point columns, normalisation and range), (H, W),
# pillar z size)
DATASETS = {
    "VoD": ("vod_example/radar/training/velodyne", "_base_/datasets/vod.py", (320, 320), 5.0),
    "TJ4D": ("tj4d_sample/training/velodyne", "_base_/datasets/tj4d.py", (496, 432), 6.0),
}
RADIUS_SIZES = (2_000, 20_000, 100_000)
NXN_LIMIT_BYTES = 4 << 30  # the N x N approach is run only where its matrices fit in this much memory


def dataset_facts(config: str):
    """(dims, (norm_mean, norm_std), point_cloud_range) of a dataset config, as its pipelines use them."""
    cfg = Config.fromfile(str(CONFIGS / config))
    load_points = cfg.load_points
    norm = (np.float32(load_points.norm_mean), np.float32(load_points.norm_std))
    return int(load_points.load_dim), norm, [float(v) for v in cfg.point_cloud_range]


def load(path, dims, norm, pcr):
    pts = normalise_columns(np.fromfile(path, dtype=np.float32).reshape(-1, dims), range(dims), *norm)
    return torch.from_numpy(pts[in_range_mask(pts, pcr)].copy())


def five_scan(frames, name, gen):
    """VoD: jittered copies with older time stamps; TJ4D: consecutive real scans concatenated."""
    if name == "TJ4D":
        return [torch.cat(frames[i:i + 5]) for i in range(0, len(frames) - 4, 5)][:3]
    out = []
    for frame in frames:
        copies = [frame]
        for age in range(1, 5):
            c = frame.clone()
            c[:, :2] += torch.randn(len(c), 2, generator=gen) * 0.2
            c[:, 6] = -age
            copies.append(c)
        out.append(torch.cat(copies))
    return out


def build_pairs(dims, pcr, shape, z_size):
    torch.manual_seed(0)
    pge = PointGaussianEncoder(dims, 64, point_cloud_range=pcr, output_shape=shape).eval()
    splat = GaussianSplatScatter(64, shape, pcr).eval()
    voxel_size = [0.16, 0.16, z_size]
    vox = Voxelization(voxel_size, pcr, max_num_points=10, max_voxels=(16000, 40000)).eval()
    pfn = PillarFeatureNet(dims, [64], voxel_size=voxel_size, point_cloud_range=pcr, legacy=False).eval()
    pps = PointPillarsScatter(64, shape).eval()

    def run_pge(points):
        return splat(pge(points=[points]), batch_size=1)

    def run_pillar(points):
        voxels, coors, num = vox(points)
        coors = torch.nn.functional.pad(coors, (1, 0))
        return pps(pfn(voxels, num, coors), coors, 1)

    return run_pge, run_pillar, pge, splat


def stage_times(pge, splat, points, reps):
    """Where PGE's time goes (one frame): neighbour search, LFA (incl. the search), GFA, attributes, splat, and
    the floor both pipelines share: zero-filling the [1, 64, H, W] output."""
    from rgd3d_plugin.models.encoders import frames as frame_layout
    from rgd3d_plugin.ops import radius_neighbors
    frames = frame_layout.from_list([points], pge.in_channels)
    xyz, batch = points[:, :3].contiguous(), frames.batch_idx
    lfa, gfa = pge.lfa(xyz, points, batch), pge.gfa(points, frames)
    gaussians = pge(points=[points])
    return {"radius_neighbors": fastest(lambda: radius_neighbors(xyz, batch, 0.32), reps),
            "lfa_total": fastest(lambda: pge.lfa(xyz, points, batch), reps),
            "gfa": fastest(lambda: pge.gfa(points, frames), reps),
            "attributes": fastest(lambda: pge.attributes(xyz, points, [lfa, gfa]), reps),
            "splat": fastest(lambda: splat(gaussians, batch_size=1), reps),
            "zero_fill": fastest(lambda: torch.zeros(1, 64, *splat.output_shape), reps)}


def bench_encoders(data, reps):
    rows = []
    gen = torch.Generator().manual_seed(0)
    for name, (sub, config, shape, z_size) in DATASETS.items():
        dims, norm, pcr = dataset_facts(config)
        paths = sorted((data / sub).glob("*.bin"))
        if not paths:
            print(f"skipping {name}: no frames under {data / sub}", file=sys.stderr)
            continue
        one = [load(p, dims, norm, pcr) for p in paths[:15 if name == "TJ4D" else 3]]
        run_pge, run_pillar, pge, splat = build_pairs(dims, pcr, shape, z_size)
        for density, frames in (("1-scan", one[:3]), ("5-scan", five_scan(one, name, gen))):
            pge_t, pillar_t = [], []
            with torch.no_grad():
                for points in frames:
                    pillar_t.append(fastest(lambda: run_pillar(points), reps))
                    pge_t.append(fastest(lambda: run_pge(points), reps))
                stages = stage_times(pge, splat, frames[0], reps)
            row = dict(dataset=name, density=density, points=int(statistics.median(len(f) for f in frames)),
                       pillar_ms=1e3 * statistics.median(pillar_t), pge_ms=1e3 * statistics.median(pge_t),
                       pge_stages_ms={k: 1e3 * v for k, v in stages.items()})
            row["pge_over_pillar"] = row["pge_ms"] / row["pillar_ms"]
            rows.append(row)
    return rows


_MEASURE = """
import sys, torch
from rgd3d_plugin.profiling.timing import fastest
from rgd3d_plugin.ops import radius_neighbors
n, mode, reps = int(sys.argv[1]), sys.argv[2], int(sys.argv[3])
torch.set_num_threads({threads})
gen = torch.Generator().manual_seed(0)
side = (n / 2000) ** (1 / 3)  # constant density: 2,000 points in 51.2 x 51.2 x 5 m
x = torch.rand(n, 3, generator=gen) * torch.tensor([51.2 * side, 51.2 * side, 5.0 * side])
def nxn():
    d = torch.cdist(x, x)
    return (d < 0.32).nonzero(as_tuple=True)
fn = (lambda: radius_neighbors(x, None, 0.32)) if mode == "op" else nxn
def status(field):
    for line in open("/proc/self/status"):
        if line.startswith(field):
            return int(line.split()[1]) / 1024
open("/proc/self/clear_refs", "w").write("5")  # resets the peak RSS (VmHWM)
base = status("VmRSS")
fn()
peak = status("VmHWM") - base
print(fastest(fn, reps, warmup=False), peak)
"""


def bench_radius(reps):
    rows = []
    script = _MEASURE.format(threads=torch.get_num_threads())
    for n in RADIUS_SIZES:
        row = dict(n=n)
        for mode in ("op", "nxn"):
            if mode == "nxn" and n * n * 5 > NXN_LIMIT_BYTES:  # float32 distances + bool mask
                row["nxn_s"], row["nxn_needs_gb"] = None, n * n * 5 / 2 ** 30
                continue
            runs = 1 if mode == "nxn" and n > 5_000 else reps  # seconds per call: one timing is enough
            out = subprocess.run([sys.executable, "-c", script, str(n), mode, str(runs)], capture_output=True,
                                 text=True, check=True, cwd=DEV)
            seconds, peak_mb = (float(v) for v in out.stdout.split())
            row[f"{mode}_s"], row[f"{mode}_peak_mb"] = seconds, peak_mb
        row["op_s_per_point"] = row["op_s"] / n
        rows.append(row)
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    parser.add_argument("--data", type=pathlib.Path, default=shared_data_dir(DEV.parent),
                        help="the real sample frames (default $RGD3D_SHARED_DATA, else ../shared/data)")
    parser.add_argument("--threads", type=int, default=None,
                        help="torch threads (default: torch's choice); 1 is steadier on a shared machine")
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    reps = 3 if args.quick else 7
    enc_rows = bench_encoders(args.data, reps)
    rad_rows = bench_radius(reps)
    print(f"{'dataset':8s} {'density':8s} {'points':>7s} {'pillar ms':>10s} {'PGE ms':>8s} {'ratio':>6s}  "
          "PGE stages ms")
    for r in enc_rows:
        stages = ", ".join(f"{k} {v:.2f}" for k, v in r["pge_stages_ms"].items())
        print(f"{r['dataset']:8s} {r['density']:8s} {r['points']:7d} {r['pillar_ms']:10.2f} {r['pge_ms']:8.2f} "
              f"{r['pge_over_pillar']:6.2f}  {stages}")
    print(f"{'N':>7s} {'op s':>9s} {'op MB':>7s} {'s/point':>9s} {'NxN s':>9s} {'NxN MB':>8s}")
    for r in rad_rows:
        nxn = (f"{r['nxn_s']:9.4f} {r['nxn_peak_mb']:8.0f}" if r["nxn_s"] is not None
               else f"{'skipped':>9s} {r['nxn_needs_gb']:6.0f}GB")
        print(f"{r['n']:7d} {r['op_s']:9.4f} {r['op_peak_mb']:7.1f} {r['op_s_per_point']:9.2e} {nxn}")
    if args.json:
        worst = max((r["pge_over_pillar"] for r in enc_rows), default=None)
        print(json.dumps(dict(pge_over_pillar=worst,
                              radius_neighbors_s_per_point={str(r["n"]): r["op_s_per_point"] for r in rad_rows},
                              encoder_rows=enc_rows, radius_rows=rad_rows)))


if __name__ == "__main__":
    main()

"""The main job: the whole method on a laptop CPU, with no dataset downloaded (README's first command).

    python tools/demo.py [--quick] [--work-dir work_dirs/demo] [--seed 0]

Steps, all under the work dir:
1. a synthetic View-of-Delft train/val set at 5-scan density (tools/make_synthetic.py);
2. its info files and FOV-cropped points (tools/create_data.py);
3. training of configs/demo/rgd3d_demo.py on the CPU (tools/train.py), planned to a wall-clock budget
   (TrainTimeBudgetHook: as many epochs as fit, the learning-rate schedule fitted to them);
4. evaluation with the VoD protocol (tools/test.py): entire-area and driving-corridor tables printed,
   the evaluator's output dict in metrics.json, KITTI result files in kitti/;
5. BEV pictures (and camera projections) of the trained model on the three real VoD frames of
   ../shared/data/vod_example ($RGD3D_SHARED_DATA) when present, else on synthetic val frames
   (tools/visualize.py).
The full run takes at most 15 minutes on 2 CPU cores, idle or shared with another job, and must reach
Car 3D AP >= 50 (entire area) on the synthetic val set; `--quick` runs the same steps on a smaller budget
(a couple of minutes, for CI). The steps run under the OpenMP thread policy of rgd3d_plugin.runtime.threads.
"""
import argparse
import json
import os.path as osp
import subprocess
import sys
import time

from rgd3d_plugin.cli.errors import run_tool
from rgd3d_plugin.runtime.shared_data import shared_data_dir
from rgd3d_plugin.runtime.threads import apply_thread_policy

REPO = osp.dirname(osp.dirname(osp.abspath(__file__)))
CONFIG = osp.join(REPO, "configs", "demo", "rgd3d_demo.py")
PILLAR_CONFIG = osp.join(REPO, "configs", "demo", "pillar_demo.py")
CAR_AP_KEY = "vod/entire_area/Car_3d"
CAR_AP_TARGET = 50.0

# frames: synthetic labelled frames (a fifth are val); epochs and train_budget_s: the most epochs, and the
# wall-clock budget the training step is planned to (the rest of the 15 minutes goes to the other steps).
MODES = dict(full=dict(frames=600, epochs=10, train_budget_s=600),
             quick=dict(frames=60, epochs=2, train_budget_s=90))


def run(step: str, args) -> None:
    """Runs one tool as a subprocess (the same commands a user types), failing loudly."""
    print(f"\n==> {step}: {' '.join(args)}", flush=True)
    subprocess.run([sys.executable, *args], check=True, cwd=REPO)


def data_roots(root: str, ann_file: str = None) -> list:
    opts = [f"{loader}.dataset.data_root={root}" for loader in ("train_dataloader", "test_dataloader")]
    return opts + ([f"test_dataloader.dataset.ann_file={ann_file}"] if ann_file else [])


def last_checkpoint(work_dir: str) -> str:
    with open(osp.join(work_dir, "last_checkpoint")) as f:
        return f.read().strip()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="the same steps on a small budget (CI)")
    parser.add_argument("--work-dir", default=osp.join(REPO, "work_dirs", "demo"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--train-budget", type=float,
                        help="training wall-clock budget in seconds (default: the mode's)")
    args = parser.parse_args(argv)
    mode = dict(MODES["quick" if args.quick else "full"])
    if args.train_budget is not None:
        mode["train_budget_s"] = args.train_budget
    wd = osp.abspath(args.work_dir)
    data = osp.join(wd, "data", "synthetic_vod")
    start = time.perf_counter()

    run("1/5 synthetic VoD data (5-scan density)",
        [osp.join(REPO, "tools", "make_synthetic.py"), "--format", "vod", "--out", data, "--frames",
         str(mode["frames"]), "--seed", str(args.seed), "--radar-scans", "5"])
    run("2/5 prepare (info files, FOV crop)",
        [osp.join(REPO, "tools", "create_data.py"), "vod", "--root-path", data, "--out-dir", data,
         "--radar-scans", "5"])
    train_dir = osp.join(wd, "train")
    run("3/5 train on the CPU",
        [osp.join(REPO, "tools", "train.py"), CONFIG, "--work-dir", train_dir, "--seed", str(args.seed),
         "--cfg-options", *data_roots(data), f"train_cfg.max_epochs={mode['epochs']}",
         f"custom_hooks.0.max_seconds={mode['train_budget_s']}"])
    checkpoint = last_checkpoint(train_dir)
    run("4/5 evaluate (VoD protocol, synthetic val set)",
        [osp.join(REPO, "tools", "test.py"), CONFIG, checkpoint, "--work-dir", osp.join(wd, "test"), "--out", wd,
         "--cfg-options", *data_roots(data)])

    real = osp.join(shared_data_dir(REPO), "vod_example")
    pictures = osp.join(wd, "pictures")
    if osp.isdir(real):
        prepared = osp.join(wd, "data", "vod_example")
        run("5/5 the real VoD frames: prepare", [osp.join(REPO, "tools", "create_data.py"), "vod", "--root-path",
                                                 real, "--out-dir", prepared, "--radar-scans", "1"])
        frames_opts = data_roots(prepared, "vod_radar_infos_val.pkl")
        image_dir = osp.join(real, "radar", "training", "image_2")
        what = "the three real VoD frames"
    else:
        frames_opts, image_dir, what = data_roots(data), None, f"synthetic val frames (no {real})"
    run(f"5/5 pictures of {what}",
        [osp.join(REPO, "tools", "visualize.py"), CONFIG, checkpoint, "--out-dir", pictures, "--max-frames", "3",
         "--pillar-config", PILLAR_CONFIG, *(["--image-dir", image_dir] if image_dir else []),
         "--cfg-options", *frames_opts])

    with open(osp.join(wd, "metrics.json")) as f:
        car_ap = json.load(f)[CAR_AP_KEY]
    minutes = (time.perf_counter() - start) / 60
    print(f"\nDemo finished in {minutes:.1f} min. Car 3D AP (entire area, synthetic val): {car_ap:.2f}")
    print(f"metrics: {osp.join(wd, 'metrics.json')}\ncheckpoint: {checkpoint}\npictures: {pictures}")
    if not args.quick and car_ap < CAR_AP_TARGET:
        print(f"FAILED: Car 3D AP {car_ap:.2f} is below the demo's target {CAR_AP_TARGET}")
        return 1
    return 0


if __name__ == "__main__":
    apply_thread_policy()
    run_tool(main)

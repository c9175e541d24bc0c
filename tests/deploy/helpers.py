"""Helpers of the deployment tests: paths, running a tool, frames, and the parity check against eager."""
import os
import subprocess
import sys

import numpy as np
import torch

from tests import REPO_ROOT

DEMO_CONFIG = REPO_ROOT / "configs" / "demo" / "rgd3d_demo.py"
PILLAR_CONFIG = REPO_ROOT / "configs" / "demo" / "pillar_demo.py"
REAL_FRAMES = ("00549", "01047", "01201")


def run_tool(name, *args, timeout=1200):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO_ROOT), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run([sys.executable, str(REPO_ROOT / "tools" / name), *map(str, args)], env=env,
                          capture_output=True, text=True, timeout=timeout, cwd=REPO_ROOT)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return proc.stdout


def raw_frame(path) -> torch.Tensor:
    return torch.from_numpy(np.fromfile(path, dtype=np.float32).reshape(-1, 7))


def real_frames(vod_example):
    """The point files of the three real VoD frames; `vod_example` is the fixture (it skips without them)."""
    files = [vod_example / "radar" / "training" / "velodyne" / f"{frame}.bin" for frame in REAL_FRAMES]
    missing = [str(f) for f in files if not f.is_file()]
    assert not missing, f"the VoD sample folder lacks point files: {missing}"
    return files


def synthetic_frames(demo_dir, count=20):
    """Raw (uncropped) point files of the demo's synthetic VoD set."""
    folder = demo_dir / "data" / "synthetic_vod" / "radar_5_scans" / "training" / "velodyne"
    files = sorted(folder.glob("*.bin"))[:count]
    assert len(files) == count, folder
    return files


def canonical(boxes, scores, labels):
    """Predictions sorted by (label, score descending, x, y), as numpy (the order of equal scores is the kernels')."""
    boxes, scores, labels = (np.asarray(t.detach().cpu() if torch.is_tensor(t) else t) for t in (boxes, scores, labels))
    order = np.lexsort((boxes[:, 1], boxes[:, 0], -scores, labels))
    return boxes[order], scores[order], labels[order]


def matched(got, want):
    """`got` and `want` predictions paired box by box: within each label, every box of `got` with the box of
    `want` nearest in BEV centre, which must be mutual. Kept boxes of one label are at least the NMS radius
    apart, so a pairing within the tolerances is unique, and near-equal scores may come in any order (as
    they do between kernels that round differently).

    Returns:
        (boxes, scores, labels) of got and of want, as numpy, in the same pair order.
    """
    (b, s, lab), (wb, ws, wl) = canonical(*got), canonical(*want)
    assert len(b) == len(wb), f"{len(b)} boxes vs {len(wb)}"
    assert np.array_equal(np.sort(lab), np.sort(wl)), "labels differ"
    pairs = []
    for label in np.unique(lab):
        mine, theirs = np.nonzero(lab == label)[0], np.nonzero(wl == label)[0]
        dist = np.linalg.norm(b[mine, None, :2] - wb[None, theirs, :2], axis=-1)
        nearest, back = dist.argmin(axis=1), dist.argmin(axis=0)
        assert np.array_equal(back[nearest], np.arange(len(mine))), f"label {label}: no one-to-one pairing"
        pairs += [(i, theirs[j]) for i, j in zip(mine, nearest)]
    i, j = (np.array([p[k] for p in pairs], dtype=np.int64) for k in (0, 1))
    return (b[i], s[i], lab[i]), (wb[j], ws[j], wl[j])


def assert_parity(got, want, where):
    """The parity tolerances: the same boxes, centres and sizes within 1e-4 m, yaw within 1e-4 rad, scores
    within 1e-5, the same labels (boxes paired by `matched`)."""
    try:
        (b, s, lab), (wb, ws, wl) = matched(got, want)
    except AssertionError as err:
        raise AssertionError(f"{where}: {err}") from None
    np.testing.assert_allclose(b[:, :6], wb[:, :6], rtol=0, atol=1e-4, err_msg=where)
    yaw = (b[:, 6] - wb[:, 6] + np.pi) % (2 * np.pi) - np.pi
    assert np.abs(yaw).max(initial=0) <= 1e-4, where
    np.testing.assert_allclose(s, ws, rtol=0, atol=1e-5, err_msg=where)


def eager(model, points):
    from rgd3d_plugin.apis import inference_detector

    inst = inference_detector(model, points)[0].pred_instances_3d
    return inst.bboxes_3d, inst.scores_3d, inst.labels_3d


def parse_detect_output(stdout: str):
    """(boxes [K, 7], scores [K], labels [K]) of the C++ examples' output: `points N boxes K`, then one
    `box <label> <class> <score> <x> <y> <z_bottom> <dx> <dy> <dz> <yaw>` line per box."""
    lines = stdout.splitlines()
    count = int(lines[0].split()[3])
    rows = [line.split() for line in lines[1:]]
    assert len(rows) == count and all(r[0] == "box" for r in rows)
    boxes = np.array([[float(v) for v in r[4:11]] for r in rows], np.float32).reshape(-1, 7)
    return boxes, np.array([float(r[3]) for r in rows], np.float32), np.array([int(r[1]) for r in rows])

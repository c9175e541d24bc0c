"""tools/train.py end to end on the toy config: determinism, resume after SIGKILL, kill during saving, DDP.

Each run is a subprocess (6 s each on 2 cores); independent runs go two at a time.
"""
import json
import os
import subprocess
import sys

import pytest
import torch

from tests import REPO_ROOT
from tests.toy import TOY_RUNTIME_CONFIG as TOY

pytestmark = pytest.mark.slow  # subprocess training runs, 5-10 s each

# 16 samples at batch 2 -> 8 iterations per epoch; 7 epochs = 56 iterations.
OPTS = ["--seed", "5", "--deterministic", "--cfg-options", "train_dataloader.batch_size=2",
        "train_cfg.max_epochs=7"]


def _env(**extra):
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO_ROOT), env.get("PYTHONPATH", "")])
    env["OMP_NUM_THREADS"] = "1"  # two runs share the 2 cores; spin-waiting threads would slow both
    env.update(extra)
    return env


def _start(work_dir, *args, **env):
    cmd = [sys.executable, str(REPO_ROOT / "tools" / "train.py"), str(TOY), "--work-dir", str(work_dir), *args, *OPTS]
    return subprocess.Popen(cmd, env=_env(**env), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _wait(*procs):
    """Waits for every process; returns their exit codes and logs."""
    return [(p.wait(timeout=120), p.stdout.read()) for p in procs]


def _losses(work_dir, rank=0):
    rows = [json.loads(line) for line in (work_dir / f"losses_rank{rank}.jsonl").read_text().splitlines()]
    return {r["iter"]: {k: v for k, v in r.items() if k.startswith("loss")} for r in rows}


@pytest.fixture(scope="module")
def reference_runs(tmp_path_factory):
    """Two uninterrupted deterministic runs with the same seed."""
    a, b = tmp_path_factory.mktemp("run_a"), tmp_path_factory.mktemp("run_b")
    for rc, log in _wait(_start(a), _start(b)):
        assert rc == 0, log[-3000:]
    return a, b


def test_deterministic_runs_are_bit_identical(reference_runs):
    a, b = (_losses(d) for d in reference_runs)
    assert sorted(a) == list(range(1, 57))
    assert a == b  # float.hex strings: bit-identical
    assert a[1] != a[56]  # it trained


def test_kills_then_resume_reproduce_the_uninterrupted_losses(reference_runs, tmp_path):
    ref = _losses(reference_runs[0])
    mid_epoch, in_save = tmp_path / "mid_epoch", tmp_path / "in_save"
    # SIGKILL at iteration 30 (epoch 4 of 7, iteration 6 of 8); and halfway through writing epoch_2.pth.
    (rc1, _), (rc2, _) = _wait(_start(mid_epoch, RGD3D_TEST_KILL_AT_ITER="30"),
                               _start(in_save, RGD3D_TEST_KILL_IN_SAVE="epoch_2"))
    assert rc1 == rc2 == -9
    # The kill during saving left no epoch_2.pth, only the hidden partial file; the record still names
    # epoch_1.pth, which loads.
    assert not (in_save / "epoch_2.pth").exists() and (in_save / ".epoch_2.pth.partial").exists()
    assert (in_save / "last_checkpoint").read_text().strip().endswith("epoch_1.pth")
    assert torch.load(in_save / "epoch_1.pth", weights_only=False)["meta"]["epoch"] == 1
    assert max(_losses(mid_epoch)) == 30

    for (rc, log), work_dir, first in zip(_wait(_start(mid_epoch, "--resume"), _start(in_save, "--resume")),
                                          (mid_epoch, in_save), (25, 9)):
        assert rc == 0, log[-3000:]
        assert f"epoch_{(first - 1) // 8}.pth" in log  # resumed from the last complete checkpoint
        iters = [json.loads(line)["iter"] for line in (work_dir / "losses_rank0.jsonl").read_text().splitlines()]
        restart = next(i for i in range(1, len(iters)) if iters[i] <= iters[i - 1])
        assert iters[restart] == first and iters[-1] == 56
        losses = _losses(work_dir)  # later rows (the resumed run) overwrite the killed run's
        assert losses == ref, f"{work_dir.name}: resumed losses differ from the uninterrupted run"


def test_dist_train_two_cpu_processes_hold_identical_parameters(tmp_path):
    cmd = ["bash", str(REPO_ROOT / "tools" / "dist_train.sh"), str(TOY), "2", "--work-dir", str(tmp_path),
           "--seed", "0", "--cfg-options", "train_cfg.max_epochs=2", "env_cfg.dist_cfg.timeout=120"]
    proc = subprocess.run(cmd, env=_env(PORT="29517"), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    p0, p1 = (torch.load(tmp_path / f"params_rank{r}.pt") for r in (0, 1))
    assert p0.keys() == p1.keys() and all(torch.equal(p0[k], p1[k]) for k in p0)
    # Each rank saw its own half of the data (different losses), and all-reduced gradients kept them equal.
    l0, l1 = _losses(tmp_path, 0), _losses(tmp_path, 1)
    assert sorted(l0) == sorted(l1) == [1, 2, 3, 4] and l0[1] != l1[1]


def test_test_script_metrics_match_an_independent_evaluation(reference_runs, tmp_path):
    ckpt = reference_runs[0] / "epoch_7.pth"
    cmd = [sys.executable, str(REPO_ROOT / "tools" / "test.py"), str(TOY), str(ckpt), "--work-dir", str(tmp_path / "w"),
           "--out", str(tmp_path / "out")]
    proc = subprocess.run(cmd, env=_env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    # Independent: the saved weights, the clean (noise-free) toy data, mean absolute error by hand.
    from tests.toy.components import ToolsToyDataset, ToolsToyModel

    model = ToolsToyModel().eval()
    model.load_state_dict(torch.load(ckpt, weights_only=False)["state_dict"])
    data = ToolsToyDataset(noise=0.0)
    with torch.no_grad():
        pred = model.net(torch.from_numpy(data.x)).double()
    expected = (pred - torch.from_numpy(data.y).double()).abs().mean().item()
    assert metrics == pytest.approx({"toy/mae": expected}, rel=1e-5)


def test_train_script_rejects_bad_arguments(tmp_path):
    cmd = [sys.executable, str(REPO_ROOT / "tools" / "train.py")]
    missing = subprocess.run(cmd + [str(tmp_path / "nope.py")], env=_env(), capture_output=True, text=True)
    assert missing.returncode != 0 and "config" in missing.stderr and "nope.py does not exist" in missing.stderr
    bad_resume = subprocess.run(cmd + [str(TOY), "--resume", str(tmp_path / "x.pth")], env=_env(),
                                capture_output=True, text=True)
    assert bad_resume.returncode != 0 and "--resume: checkpoint" in bad_resume.stderr


def test_distributed_test_collects_every_frame_on_rank_0(reference_runs, tmp_path):
    ckpt = reference_runs[0] / "epoch_7.pth"
    single = subprocess.run([sys.executable, str(REPO_ROOT / "tools" / "test.py"), str(TOY), str(ckpt), "--work-dir",
                             str(tmp_path / "w1"), "--out", str(tmp_path / "one")],
                            env=_env(), capture_output=True, text=True, timeout=120)
    cmd = [sys.executable, "-m", "torch.distributed.run", "--nproc_per_node", "2", "--master_port", "29523",
           str(REPO_ROOT / "tools" / "test.py"), str(TOY), str(ckpt), "--launcher", "pytorch", "--work-dir",
           str(tmp_path / "w2"), "--out", str(tmp_path / "two")]
    dist = subprocess.run(cmd, env=_env(), capture_output=True, text=True, timeout=120)
    assert single.returncode == dist.returncode == 0, dist.stdout[-2000:] + dist.stderr[-2000:]
    one, two = (json.loads((tmp_path / d / "metrics.json").read_text()) for d in ("one", "two"))
    # Two ranks of 8 frames each, gathered on rank 0: the same mean over all 16 frames.
    assert two == pytest.approx(one, rel=1e-6)

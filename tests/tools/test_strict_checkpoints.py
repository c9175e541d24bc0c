"""A checkpoint that is not this model's never gives results, through the real tools: a file that is no
checkpoint (empty, truncated, text, other bytes) and one whose weights do not fit the model (another model's, a
weight missing or of another shape) end tools/test.py, infer.py, export.py, benchmark.py and visualize.py with one
`error:` line naming the file, exit 2, nothing written; `--allow-partial-checkpoint` accepts a partial fit.
Training's `load_from` stays lenient and logs what it skipped.

The tools' `main(argv)` is called in-process for most cases (their diagnosis is `cli.errors.diagnosed_message`
of what they raise) and run as a subprocess for the exit code and stderr once per tool kind.
"""
import os
import random
import subprocess
import sys

import pytest
import torch

from rgd3d_plugin.cli.errors import diagnosed_message
from rgd3d_plugin.testing.scripts import load_script
from tests import REPO_ROOT
from tests.toy import TOY_RUNTIME_CONFIG as TOY

pytestmark = pytest.mark.slow  # model builds and tool subprocesses, seconds each

DEMO = REPO_ROOT / "configs" / "demo" / "rgd3d_demo.py"


def _tool(name):
    return load_script(REPO_ROOT / "tools" / f"{name}.py", f"{name}_strict_tool")


def _env():
    env = dict(os.environ, OMP_NUM_THREADS="1")
    env["PYTHONPATH"] = os.pathsep.join([str(REPO_ROOT), env.get("PYTHONPATH", "")])
    return env


def _error_line(proc) -> str:
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stdout[-2000:] + proc.stderr[-3000:]
    line = proc.stderr.strip().splitlines()[-1]
    assert line.startswith("error: "), proc.stderr
    return line


def _test_argv(checkpoint, tmp_path, *more):
    """tools/test.py on the toy config, in its own work dir and experiment (several Runners a second in-process)."""
    work_dir = tmp_path / f"w{len(list(tmp_path.glob('w*')))}"
    return [TOY, checkpoint, "--work-dir", work_dir, "--cfg-options",
            f"experiment_name={tmp_path.name}_{work_dir.name}", *more]


def _diagnosis(tool, argv, path) -> str:
    """What `tool.main(argv)` raises, as the tool reports it: one line naming `path`."""
    with pytest.raises(Exception) as raised:
        tool.main([str(a) for a in argv])
    message = diagnosed_message(raised.value, tool.__file__)
    assert message is not None, f"not a diagnosis: {raised.value!r}"
    assert str(path) in message, message
    return message


def _not_checkpoints(folder, real: bytes):
    """The files that are no checkpoint: empty, a truncated download, text, other bytes."""
    files = dict(empty=b"", truncated=real[: len(real) // 3], text=b"weights: see the README\n",
                 junk=random.Random(0).randbytes(4096))
    paths = {}
    for name, data in files.items():
        paths[name] = folder / f"{name}.pth"
        paths[name].write_bytes(data)
    return paths


def _misfits(folder, state: dict):
    """Checkpoints that do not fit the model whose `state` it is: another model's, one weight missing, one of
    another shape."""
    first, last = next(iter(state)), list(state)[-1]
    variants = dict(other_model={"encoder.weight": torch.zeros(3, 3)},
                    missing={k: v for k, v in state.items() if k != last},
                    reshaped=dict(state, **{first: torch.zeros(*state[first].shape[:-1], state[first].shape[-1] + 1)}))
    paths = {}
    for name, weights in variants.items():
        paths[name] = folder / f"{name}.pth"
        torch.save(dict(state_dict=weights, meta=dict(epoch=1)), paths[name])
    return paths, first, last


@pytest.fixture(scope="module")
def toy_checkpoints(tmp_path_factory):
    from tests.toy.components import ToolsToyModel

    folder = tmp_path_factory.mktemp("toy_ckpts")
    state = ToolsToyModel().state_dict()
    good = folder / "good.pth"
    torch.save(dict(state_dict=state, meta=dict(epoch=1)), good)
    misfits, first, last = _misfits(folder, state)
    return dict(good=good, **_not_checkpoints(folder, good.read_bytes()), **misfits), first, last


@pytest.fixture(scope="module")
def demo_checkpoints(tmp_path_factory):
    from rgd3d_plugin.apis import init_detector

    folder = tmp_path_factory.mktemp("demo_ckpts")
    state = init_detector(str(DEMO)).state_dict()
    good = folder / "good.pth"
    torch.save(dict(state_dict=state, meta=dict(epoch=1)), good)
    misfits, first, last = _misfits(folder, state)
    return dict(good=good, **_not_checkpoints(folder, good.read_bytes()), **misfits), first, last


@pytest.mark.parametrize("case", ["empty", "truncated", "text", "junk"])
def test_test_tool_refuses_a_file_that_is_no_checkpoint(toy_checkpoints, tmp_path, case):
    path = toy_checkpoints[0][case]
    message = _diagnosis(_tool("test"), _test_argv(path, tmp_path, "--out", tmp_path / "out"), path)
    assert message.startswith(f"checkpoint {path} is not a readable torch checkpoint")
    assert not (tmp_path / "out").exists()


def test_test_tool_refuses_weights_that_do_not_fit_and_allows_them_when_asked(toy_checkpoints, tmp_path):
    paths, first, last = toy_checkpoints
    test = _tool("test")
    message = _diagnosis(test, _test_argv(paths["other_model"], tmp_path, "--out", tmp_path / "o"),
                         paths["other_model"])
    assert "does not fit the model (ToolsToyModel): 8 of the model's weights missing (net.0.weight, net.0.bias, " \
           "net.1.weight, ...); 1 unexpected (encoder.weight)." in message
    assert message.endswith("so nothing was made from it. None of its weights fits this model")
    message = _diagnosis(test, _test_argv(paths["reshaped"], tmp_path, "--out", tmp_path / "o"), paths["reshaped"])
    assert f"1 of another shape ({first}: [16, 9] in the checkpoint, [16, 8] in the model)" in message
    assert not (tmp_path / "o").exists()
    metrics = test.main([str(a) for a in _test_argv(paths["missing"], tmp_path, "--out", tmp_path / "o",
                                                    "--allow-partial-checkpoint")])
    assert set(metrics) == {"toy/mae"} and (tmp_path / "o" / "metrics.json").is_file()
    assert test.main([str(a) for a in _test_argv(paths["good"], tmp_path)]).keys() == {"toy/mae"}
    # As a command: one line on stderr, exit 2.
    proc = subprocess.run([sys.executable, str(REPO_ROOT / "tools" / "test.py"), str(TOY), str(paths["missing"]),
                           "--work-dir", str(tmp_path / "w2"), "--out", str(tmp_path / "o2")], env=_env(),
                          capture_output=True, text=True, timeout=120)
    assert _error_line(proc) == (
        f"error: checkpoint {paths['missing']} does not fit the model (ToolsToyModel): 1 of the model's weights "
        f"missing ({last}). It is not this model's checkpoint, so nothing was made from it. To use the 8 weights "
        f"that fit anyway (the rest keep their random initialisation), pass --allow-partial-checkpoint")
    assert not (tmp_path / "o2").exists()


def test_infer_tool_refuses_checkpoints_that_are_not_this_models(demo_checkpoints, tmp_path):
    paths, first, _ = demo_checkpoints
    frame = tmp_path / "frame.npy"
    import numpy as np

    np.save(frame, np.zeros((4, 7), dtype=np.float32))
    infer = _tool("infer")
    for case in ("text", "empty", "other_model"):
        _diagnosis(infer, [DEMO, paths[case], frame, "--out-dir", tmp_path / "out"], paths[case])
    proc = subprocess.run([sys.executable, str(REPO_ROOT / "tools" / "infer.py"), str(DEMO), str(paths["reshaped"]),
                           str(frame), "--out-dir", str(tmp_path / "out")], env=_env(), capture_output=True,
                          text=True, timeout=180)
    line = _error_line(proc)
    assert line.startswith(f"error: checkpoint {paths['reshaped']} does not fit the model (RadarGaussianDet3D): 1 of "
                           f"another shape ({first}: ")
    assert not (tmp_path / "out").exists()


def test_export_benchmark_and_visualize_refuse_checkpoints_that_are_not_this_models(demo_checkpoints, tmp_path):
    paths, _, last = demo_checkpoints
    message = _diagnosis(_tool("export"), [DEMO, paths["missing"], "--out", tmp_path / "m.pt2"], paths["missing"])
    assert f"1 of the model's weights missing ({last})" in message
    assert not (tmp_path / "m.pt2").exists()
    _diagnosis(_tool("export"), [DEMO, paths["truncated"], "--out", tmp_path / "m.pt2"], paths["truncated"])
    _diagnosis(_tool("benchmark"), [DEMO, paths["other_model"], "--samples", "1"], paths["other_model"])
    _diagnosis(_tool("benchmark"), [DEMO, paths["junk"], "--samples", "1"], paths["junk"])
    _diagnosis(_tool("visualize"), [DEMO, paths["reshaped"], "--out-dir", tmp_path / "pics"], paths["reshaped"])
    assert not (tmp_path / "pics").exists()


def test_training_load_from_stays_lenient_and_logs_what_it_skipped(toy_checkpoints, tmp_path):
    paths, first, _ = toy_checkpoints
    proc = subprocess.run([sys.executable, str(REPO_ROOT / "tools" / "train.py"), str(TOY), "--work-dir",
                           str(tmp_path), "--cfg-options", f"load_from={paths['reshaped']}", "train_cfg.max_epochs=1"],
                          env=_env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert f"size mismatch for {first}" in proc.stdout + proc.stderr and (tmp_path / "epoch_1.pth").is_file()

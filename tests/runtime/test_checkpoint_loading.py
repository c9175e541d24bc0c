"""Checkpoints load with weights_only=True and an explicit allow-list; a pickle that would run code never runs.

The allow-list is checked against real checkpoints of mmengine Runners (message hub, HistoryBuffer, numpy
scalars and arrays), written under numpy 2 names and rewritten to numpy 1 names.
"""
import io
import os
import pathlib
import subprocess
import sys
import textwrap
import zipfile
from unittest import mock

import numpy as np
import pytest
import torch
from mmengine.logging import HistoryBuffer
from mmengine.runner.checkpoint import CheckpointLoader

from rgd3d_plugin.runtime import checkpoint_loading
from rgd3d_plugin.runtime.checkpoint_loading import UNSAFE_ENV, UnsafeCheckpointError, load_from_local_safe
from tests import REPO_ROOT
from tests.toy import TOY_RUNTIME_CONFIG

# A plain mmengine Runner (no RGD3DRunner, no rgd3d_plugin.engine): a model and a dataset of its own,
# `custom_imports=['rgd3d_plugin']` as an mmdet3d config would say, and `load_from` / resume / a save.
RUNNER_SCRIPT = textwrap.dedent('''
    import sys
    import torch
    from mmengine.config import Config
    from mmengine.model import BaseModel
    from mmengine.registry import DATASETS, MODELS
    from mmengine.runner import Runner

    @MODELS.register_module()
    class PlainToyModel(BaseModel):
        def __init__(self):
            super().__init__()
            self.linear = torch.nn.Linear(4, 1)

        def forward(self, inputs, target=None, mode="tensor"):
            out = self.linear(torch.stack(inputs))
            if mode == "loss":
                return dict(loss=((out - torch.stack(target)) ** 2).mean())
            return out

    @DATASETS.register_module()
    class PlainToyDataset(torch.utils.data.Dataset):
        def __len__(self):
            return 8

        def __getitem__(self, i):
            return dict(inputs=torch.full((4,), float(i)), target=torch.tensor([i / 8.0]))

    work_dir, mode, path = sys.argv[1], sys.argv[2], sys.argv[3]
    open(path + ".cfg.py", "w").write(
        "custom_imports = dict(imports=['rgd3d_plugin'], allow_failed_imports=False)\\n")
    cfg = Config.fromfile(path + ".cfg.py")
    cfg.merge_from_dict(dict(
        default_scope="mmengine", work_dir=work_dir, model=dict(type="PlainToyModel"),
        train_dataloader=dict(dataset=dict(type="PlainToyDataset"), batch_size=4, num_workers=0,
                              sampler=dict(type="DefaultSampler", shuffle=False),
                              collate_fn=dict(type="pseudo_collate")),
        train_cfg=dict(by_epoch=True, max_epochs=2 if mode == "resume" else 1),
        optim_wrapper=dict(optimizer=dict(type="SGD", lr=0.01)),
        param_scheduler=[dict(type="CosineAnnealingLR", T_max=2, by_epoch=True)],
        randomness=dict(seed=0),
        load_from=None if mode == "train" else path, resume=mode == "resume"))
    runner = Runner.from_cfg(cfg)
    if mode == "load_from":
        runner.load_or_resume()
    else:
        runner.train()
    assert "rgd3d_plugin.engine" not in sys.modules, "the test must not reach rgd3d_plugin.engine"
    print("epoch", runner.epoch, "iter", runner.iter)
''')


def _run(*args, env=None, **kwargs):
    return subprocess.run([sys.executable, *map(str, args)], capture_output=True, text=True, timeout=180,
                          env=dict(os.environ, **(env or {})), **kwargs)


@pytest.fixture(scope="module")
def runner_checkpoint(tmp_path_factory):
    """epoch_1.pth of a plain mmengine Runner's one-epoch run (written under this numpy: 2.x here)."""
    tmp = tmp_path_factory.mktemp("plain_runner")
    script = tmp / "plain_runner.py"
    script.write_text(RUNNER_SCRIPT)
    proc = _run(script, tmp / "train", "train", tmp / "unused", cwd=tmp)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    return script, tmp / "train" / "epoch_1.pth"


def _renamed_numpy(src: pathlib.Path, dst: pathlib.Path, old: bytes, new: bytes) -> pathlib.Path:
    """The same checkpoint with its pickle's numpy module names rewritten (as another numpy writes them)."""
    with zipfile.ZipFile(src) as z, zipfile.ZipFile(dst, "w", zipfile.ZIP_STORED) as out:
        for name in z.namelist():
            data = z.read(name)
            if name.endswith("data.pkl"):
                assert old in data
                data = data.replace(old, new)
            out.writestr(name, data)
    return dst


def test_runner_checkpoint_needs_exactly_the_allow_list(runner_checkpoint):
    _, ckpt = runner_checkpoint
    needed = set(torch.serialization.get_unsafe_globals_in_checkpoint(str(ckpt)))
    # What mmengine and numpy 2 put into the checkpoint: nothing else.
    assert needed == {"mmengine.logging.history_buffer.HistoryBuffer", "builtins.getattr", "numpy.ndarray",
                      "numpy.dtype", "numpy._core.multiarray._reconstruct", "numpy._core.multiarray.scalar"}
    with pytest.raises(Exception, match="(?i)weights_only"):
        torch.load(ckpt)  # torch's default refuses it: the reason for the allow-list
    names = {g[1] if isinstance(g, tuple) else f"{g.__module__}.{g.__qualname__}"
             for g in checkpoint_loading.checkpoint_globals()}
    assert needed <= names
    extra = {n for n in names - needed if not n.startswith("numpy.dtypes.")}
    assert extra == {"numpy.core.multiarray._reconstruct", "numpy.core.multiarray.scalar"}  # numpy 1's names


@pytest.mark.parametrize("numpy_names", ["numpy 2", "numpy 1"])
def test_runner_checkpoint_loads_with_its_message_hub(runner_checkpoint, tmp_path, numpy_names):
    _, ckpt = runner_checkpoint
    if numpy_names == "numpy 1":
        ckpt = _renamed_numpy(ckpt, tmp_path / "numpy1.pth", b"numpy._core.multiarray", b"numpy.core.multiarray")
        assert "numpy.core.multiarray._reconstruct" in torch.serialization.get_unsafe_globals_in_checkpoint(
            str(ckpt))
    got = CheckpointLoader.load_checkpoint(str(ckpt), map_location="cpu")
    want = torch.load(ckpt, weights_only=False)  # the reference: full unpickling of our own file
    assert got["meta"]["epoch"] == want["meta"]["epoch"] == 1
    for key, value in want["state_dict"].items():
        assert torch.equal(got["state_dict"][key], value)
    for name, buffer in want["message_hub"]["log_scalars"].items():
        loaded = got["message_hub"]["log_scalars"][name]
        assert isinstance(loaded, HistoryBuffer)
        np.testing.assert_array_equal(loaded.data[0], buffer.data[0])
        assert loaded.mean() == buffer.mean() and loaded.current() == buffer.current()


def test_scoped_allow_list_leaves_the_process_allow_list_as_it_was(runner_checkpoint):
    _, ckpt = runner_checkpoint
    before = set(torch.serialization.get_safe_globals())  # torch itself registers a few
    load_from_local_safe(str(ckpt))
    assert set(torch.serialization.get_safe_globals()) == before
    torch.serialization.add_safe_globals([HistoryBuffer])  # a user's own entry survives our load
    try:
        load_from_local_safe(str(ckpt))
        assert HistoryBuffer in torch.serialization.get_safe_globals()
    finally:
        torch.serialization.clear_safe_globals()
        torch.serialization.add_safe_globals(list(before))


@pytest.mark.slow
def test_plain_mmengine_runner_with_only_custom_imports_loads_and_resumes(runner_checkpoint, tmp_path):
    script, ckpt = runner_checkpoint
    for mode, expected in (("load_from", "epoch 0 iter 0"), ("resume", "epoch 2 iter 4")):
        proc = _run(script, tmp_path / mode, mode, ckpt, cwd=tmp_path)
        assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
        assert expected in proc.stdout
        assert "local_safe backend" in proc.stdout + proc.stderr  # mmengine used our loader
    # resume: epoch 1 came from the checkpoint, epoch 2 was trained and saved.
    assert (tmp_path / "resume" / "epoch_2.pth").is_file()


def test_importing_the_package_first_installs_the_loader_when_mmengine_loads(runner_checkpoint):
    _, ckpt = runner_checkpoint
    code = ("import sys, rgd3d_plugin\n"
            "assert 'torch' not in sys.modules and 'mmengine' not in sys.modules\n"
            "from mmengine.runner import load_checkpoint, CheckpointLoader\n"
            f"ckpt = CheckpointLoader.load_checkpoint({str(ckpt)!r})\n"
            "print(CheckpointLoader._schemes[''].__name__, ckpt['meta']['epoch'])\n")
    proc = _run("-c", code)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split()[-2:] == ["load_from_local_safe", "1"]


class _ShellPayload:
    """What a crafted checkpoint carries: unpickling it would run `touch MARKER`."""

    def __init__(self, marker, how):
        self.marker, self.how = str(marker), how

    def __reduce__(self):
        if self.how == "os.system":
            return os.system, (f"touch {self.marker}",)
        return subprocess.check_call, (["touch", self.marker],)


def _crafted_checkpoint(path, marker, how):
    state = dict(meta=dict(epoch=1), state_dict=dict(w=torch.zeros(2)), message_hub=_ShellPayload(marker, how))
    torch.save(state, path)
    return path


@pytest.mark.parametrize("how, named", [("os.system", "posix.system"), ("subprocess", "subprocess.check_call")])
def test_a_checkpoint_that_would_run_a_command_is_refused_before_it_runs(tmp_path, how, named):
    marker = tmp_path / "payload_ran"
    ckpt = _crafted_checkpoint(tmp_path / "epoch_3.pth", marker, how)
    for load in (lambda: load_from_local_safe(str(ckpt)),
                 lambda: CheckpointLoader.load_checkpoint(str(ckpt), map_location="cpu")):
        with pytest.raises(UnsafeCheckpointError, match=rf"epoch_3\.pth is not a plain checkpoint: its pickle needs "
                                                        rf"`{named}`.*Nothing was loaded.*{UNSAFE_ENV}=1"):
            load()
    assert not marker.exists()


def test_tools_test_refuses_the_crafted_checkpoint(tmp_path):
    marker = tmp_path / "payload_ran"
    ckpt = _crafted_checkpoint(tmp_path / "crafted.pth", marker, "subprocess")
    proc = _run(REPO_ROOT / "tools" / "test.py", TOY_RUNTIME_CONFIG, ckpt,
                "--work-dir", tmp_path / "w", env=dict(PYTHONPATH=str(REPO_ROOT)))
    assert proc.returncode != 0
    assert "crafted.pth is not a plain checkpoint" in proc.stderr and "--allow-unsafe-checkpoints" in proc.stderr
    assert not marker.exists()


def test_opting_out_loads_it_with_a_warning(tmp_path, monkeypatch):
    marker = tmp_path / "payload_ran"
    ckpt = _crafted_checkpoint(tmp_path / "trusted.pth", marker, "subprocess")
    with mock.patch("rgd3d_plugin.runtime.checkpoint_loading.print_log") as log:
        loaded = load_from_local_safe(str(ckpt), allow_unsafe=True)
    assert marker.exists() and loaded["meta"]["epoch"] == 1  # full unpickling: the payload ran, as opted for
    assert "trusted.pth is not a plain checkpoint (its pickle needs `subprocess.check_call`)" in log.call_args.args[0]
    assert "loading it with full unpickling, as allowed" in log.call_args.args[0]
    marker.unlink()
    monkeypatch.setenv(UNSAFE_ENV, "1")  # the environment variable does the same
    with mock.patch("rgd3d_plugin.runtime.checkpoint_loading.print_log"):
        CheckpointLoader.load_checkpoint(str(ckpt))
    assert marker.exists()
    marker.unlink()
    with pytest.raises(UnsafeCheckpointError):  # an explicit False wins over the variable
        load_from_local_safe(str(ckpt), allow_unsafe=False)
    monkeypatch.setenv(UNSAFE_ENV, "maybe")
    with pytest.raises(ValueError, match=rf"{UNSAFE_ENV}='maybe': expected 1 or 0"):
        load_from_local_safe(str(ckpt))
    assert not marker.exists()


class _OtherAttribute:
    def __reduce__(self):
        return getattr, (HistoryBuffer, "__init__")


def test_getattr_is_allowed_only_for_the_history_buffer_statistics(tmp_path):
    path = tmp_path / "getattr.pth"
    torch.save(dict(meta={}, x=_OtherAttribute()), path)
    with pytest.raises(UnsafeCheckpointError, match=r"getattr\(<class 'mmengine.logging.history_buffer"
                                                    r".HistoryBuffer'>, '__init__'\) is not an attribute mmengine "
                                                    r"writes into checkpoints"):
        load_from_local_safe(str(path))


def test_missing_and_truncated_files_are_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.pth can not be found"):
        load_from_local_safe(str(tmp_path / "missing.pth"))
    path = tmp_path / "cut.pth"
    torch.save(dict(meta=dict(epoch=1), state_dict=dict(w=torch.arange(3.0))), path)
    path.write_bytes(path.read_bytes()[:40])
    with pytest.raises(RuntimeError, match="cut.pth is not a readable torch checkpoint"):
        load_from_local_safe(str(path))
    text = tmp_path / "notes.pth"  # no pickle at all: unreadable, not reported as unsafe
    text.write_bytes(b"not a checkpoint")
    with pytest.raises(RuntimeError, match="notes.pth is not a readable torch checkpoint"):
        load_from_local_safe(str(text))


def test_torch_only_checkpoints_need_no_allow_list(tmp_path):
    path = tmp_path / "weights.pth"
    state = dict(state_dict=dict(w=torch.arange(4.0).reshape(2, 2)), meta=dict(epoch=3, note="x"))
    torch.save(state, path)
    loaded = load_from_local_safe(str(path), map_location="cpu")
    assert torch.equal(loaded["state_dict"]["w"], state["state_dict"]["w"]) and loaded["meta"] == state["meta"]
    buffer = io.BytesIO()
    torch.save(dict(seed=np.int64(3), arr=np.arange(3, dtype=np.float32)), buffer)
    (tmp_path / "np.pth").write_bytes(buffer.getvalue())
    loaded = load_from_local_safe(str(tmp_path / "np.pth"))
    assert loaded["seed"] == 3 and loaded["arr"].dtype == np.float32


def _mmengine_style_checkpoint():
    # What mmengine writes: a HistoryBuffer and numpy objects, which weights_only=True alone rejects.
    return dict(meta=dict(epoch=1, seed=np.int64(3)), state_dict=dict(w=torch.arange(3.0)),
                message_hub=dict(log_scalars=dict(loss=HistoryBuffer([1.0, 2.0], [1, 1]))))


def test_mmengine_loader_reads_mmengine_checkpoints(tmp_path):
    path = tmp_path / "epoch_1.pth"
    torch.save(_mmengine_style_checkpoint(), path)
    with pytest.raises(Exception, match="(?i)weights_only"):
        torch.load(path)  # the failure the allow-list exists for
    ckpt = CheckpointLoader.load_checkpoint(str(path), map_location="cpu")
    assert ckpt["meta"]["seed"] == 3
    assert isinstance(ckpt["message_hub"]["log_scalars"]["loss"], HistoryBuffer)
    torch.testing.assert_close(ckpt["state_dict"]["w"], torch.arange(3.0))


def test_files_that_are_no_checkpoint_are_named(tmp_path):
    good = tmp_path / "good.pth"
    torch.save(dict(meta=dict(epoch=1), state_dict=dict(w=torch.arange(50.0))), good)
    cases = {"empty.pth": (b"", "it is empty"),
             "cut.pth": (good.read_bytes()[:300], "(300 bytes, truncated or another kind of file): RuntimeError: "
                                                  "PytorchStreamReader failed reading zip archive"),
             # Text whose first byte is a pickle opcode: torch raised IndexError (pop from empty list) / KeyError.
             "dots.pth": (b"...\n", "(4 bytes, truncated or another kind of file): "),
             "notes.pth": (b"hello world\n", "(12 bytes, truncated or another kind of file): "),
             "readme.pth": (b"weights: see the README\n", "UnpicklingError: Unsupported operand"),
             "junk.pth": (bytes(range(256)) * 4, "(1024 bytes, truncated or another kind of file)")}
    for name, (data, reason) in cases.items():
        (tmp_path / name).write_bytes(data)
        with pytest.raises(checkpoint_loading.UnreadableCheckpointError) as unreadable:
            load_from_local_safe(str(tmp_path / name))
        message = str(unreadable.value)
        assert message.startswith(f"checkpoint {tmp_path / name} is not a readable torch checkpoint") and \
            reason in message, message
        assert isinstance(unreadable.value, ValueError) and isinstance(unreadable.value, RuntimeError)
    listed = tmp_path / "list.pth"
    torch.save([torch.zeros(2)], listed)  # a readable pickle, but no checkpoint
    with pytest.raises(checkpoint_loading.UnreadableCheckpointError,
                       match=rf"checkpoint {listed} holds a list, not the dict a checkpoint is"):
        load_from_local_safe(str(listed))
    assert issubclass(UnsafeCheckpointError, ValueError)  # a diagnosed bad input for the tools, too

"""A toy model, dataset and metric, and hooks that record or break runs: the engine and tools tests' runs.

Imported by the training subprocesses through `custom_imports` (`tests.toy.components`; PYTHONPATH holds the
repository).
Fault injection is driven by environment variables so that a rerun of the same config runs clean:
- RGD3D_TEST_KILL_AT_ITER=k: SIGKILL after global iteration k (1-based);
- RGD3D_TEST_KILL_IN_SAVE=name: SIGKILL halfway through writing the checkpoint file whose name
  contains `name` (half the bytes are on disk), as a power cut would.
"""
import json
import os
import os.path as osp
import signal

import numpy as np
import torch
from mmengine.evaluator import BaseMetric
from mmengine.fileio import LocalBackend
from mmengine.hooks import Hook
from mmengine.model import BaseModel
from torch import nn
from torch.utils.data import Dataset

from rgd3d_plugin.registry import DATASETS, HOOKS, METRICS, MODELS


@DATASETS.register_module()
class ToolsToyDataset(Dataset):
    """y = w·x + 0.1 plus augmentation noise drawn from numpy's global generator (so seeding matters)."""

    def __init__(self, length: int = 16, dim: int = 8, noise: float = 0.1):
        rng = np.random.default_rng(1234)
        self.x = rng.normal(size=(length, dim)).astype(np.float32)
        self.y = (self.x @ np.linspace(-1, 1, dim, dtype=np.float32) + 0.1)[:, None]
        self.noise = noise
        self.metainfo = dict(classes=("toy",))

    def __len__(self) -> int:
        return len(self.x)

    def __getitem__(self, idx: int) -> dict:
        jitter = np.random.normal(scale=self.noise, size=self.x.shape[1]).astype(np.float32)
        return dict(inputs=torch.from_numpy(self.x[idx] + jitter), target=torch.from_numpy(self.y[idx]))


@MODELS.register_module()
class ToolsToyModel(BaseModel):
    """A two-layer regressor with BatchNorm and dropout; two loss terms."""

    def __init__(self, dim: int = 8, hidden: int = 16):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(dim, hidden), nn.BatchNorm1d(hidden), nn.ReLU(), nn.Dropout(0.2),
                                 nn.Linear(hidden, 1))

    def forward(self, inputs, target=None, mode="tensor"):
        x = torch.stack(inputs) if isinstance(inputs, (list, tuple)) else inputs
        out = self.net(x)
        if mode == "loss":
            y = torch.stack(target)
            return dict(loss_mse=((out - y) ** 2).mean(), loss_l1=(out - y).abs().mean() * 0.1)
        if mode == "predict":
            return [dict(pred=o, target=t) for o, t in zip(out, target)]
        return out


@METRICS.register_module()
class ToolsToyMetric(BaseMetric):
    default_prefix = "toy"

    def process(self, data_batch, data_samples) -> None:
        self.results.extend(float((s["pred"] - s["target"]).abs().sum()) for s in data_samples)

    def compute_metrics(self, results) -> dict:
        return dict(mae=float(np.mean(results)))


@HOOKS.register_module()
class ToolsLossRecorderHook(Hook):
    """Appends every iteration's loss terms (exact, as float.hex) to work_dir/losses_rank{R}.jsonl."""

    priority = "LOWEST"

    def after_train_iter(self, runner, batch_idx, data_batch=None, outputs=None) -> None:
        row = dict(iter=runner.iter + 1, epoch=runner.epoch,
                   **{k: float(v).hex() for k, v in outputs.items()})
        with open(osp.join(runner.work_dir, f"losses_rank{runner.rank}.jsonl"), "a") as f:
            f.write(json.dumps(row) + "\n")
        if os.environ.get("RGD3D_TEST_KILL_AT_ITER") == str(runner.iter + 1):
            os.kill(os.getpid(), signal.SIGKILL)

    def after_run(self, runner) -> None:
        model = runner.model.module if hasattr(runner.model, "module") else runner.model
        params = {k: v.detach().cpu() for k, v in model.named_parameters()}
        torch.save(params, osp.join(runner.work_dir, f"params_rank{runner.rank}.pt"))


if os.environ.get("RGD3D_TEST_KILL_IN_SAVE"):
    _put = LocalBackend.put

    def _put_then_die(self, obj, filepath):
        if os.environ["RGD3D_TEST_KILL_IN_SAVE"] in osp.basename(str(filepath)):
            with open(filepath, "wb") as f:
                f.write(obj[: len(obj) // 2])
                f.flush()
            os.kill(os.getpid(), signal.SIGKILL)
        _put(self, obj, filepath)

    LocalBackend.put = _put_then_die

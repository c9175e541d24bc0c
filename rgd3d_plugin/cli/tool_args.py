"""The command-line pieces the tools share: arguments, the run's config, its hold on the work dir, its runner."""
import argparse
import contextlib
import os
import os.path as osp
from typing import Iterator, Optional, Sequence

from mmengine.config import Config, DictAction

from rgd3d_plugin.apis.model_building import load_config
from rgd3d_plugin.engine.runner import RGD3DRunner
from rgd3d_plugin.engine.runner.cpu_distributed import launcher_rank
from rgd3d_plugin.registry import RUNNERS
from rgd3d_plugin.runtime.checkpoint_loading import UNSAFE_ENV
from rgd3d_plugin.runtime.work_dir_hold import hold_work_dir


def add_unsafe_checkpoint_argument(parser: argparse.ArgumentParser) -> None:
    """`--allow-unsafe-checkpoints`: the knowing opt-out of safe checkpoint loading (docs/reliability.md)."""
    parser.add_argument("--allow-unsafe-checkpoints", action="store_true",
                        help=f"load checkpoints that need full unpickling (weights_only=False), which can run "
                             f"code they hold: only for files you trust (the same as {UNSAFE_ENV}=1)")


def apply_unsafe_checkpoint_argument(args: argparse.Namespace) -> None:
    """Makes `--allow-unsafe-checkpoints` act on every checkpoint this process loads."""
    if args.allow_unsafe_checkpoints:
        os.environ[UNSAFE_ENV] = "1"


def add_partial_checkpoint_argument(parser: argparse.ArgumentParser) -> None:
    """`--allow-partial-checkpoint`: the knowing opt-out of strict checkpoint loading (docs/reliability.md)."""
    parser.add_argument("--allow-partial-checkpoint", action="store_true",
                        help="use a checkpoint whose weights do not all fit the model (missing, unexpected or of "
                             "another shape), with a logged warning: the weights it lacks keep their random "
                             "initialisation. Without it, such a checkpoint is an error")


def add_run_arguments(parser: argparse.ArgumentParser, cfg_example: str) -> None:
    """`--work-dir`, `--cfg-options`, `--launcher`, `--allow-unsafe-checkpoints` and torch.distributed's
    `--local-rank` (mmdet3d's names); the tool adds its positional arguments first."""
    parser.add_argument("--work-dir", help="where logs and checkpoints go (default work_dirs/<config name>)")
    parser.add_argument("--cfg-options", nargs="+", action=DictAction, default={},
                        help=f"override config entries, e.g. {cfg_example}")
    parser.add_argument("--launcher", choices=["none", "pytorch", "slurm"], default="none")
    add_unsafe_checkpoint_argument(parser)
    # torch.distributed.launch passes --local-rank; torchrun sets LOCAL_RANK.
    parser.add_argument("--local-rank", "--local_rank", type=int, default=0, help=argparse.SUPPRESS)


def parse_run_arguments(parser: argparse.ArgumentParser, argv: Optional[Sequence[str]]) -> argparse.Namespace:
    """Parses `argv` and applies what acts on the process: LOCAL_RANK, and the unsafe-checkpoint opt-out."""
    args = parser.parse_args(argv)
    os.environ.setdefault("LOCAL_RANK", str(args.local_rank))
    apply_unsafe_checkpoint_argument(args)
    return args


def load_run_config(args: argparse.Namespace) -> Config:
    """The config file with the command line applied (mmdet3d's precedence: command line > file > defaults).

    Raises:
        FileNotFoundError: if the config file does not exist.
    """
    cfg = load_config(args.config, args.cfg_options, log_level=None)
    cfg.launcher = args.launcher
    if args.work_dir is not None:
        cfg.work_dir = args.work_dir
    elif cfg.get("work_dir") is None:
        cfg.work_dir = osp.join("./work_dirs", osp.splitext(osp.basename(args.config))[0])
    return cfg


@contextlib.contextmanager
def hold_run_work_dir(cfg: Config) -> Iterator[Optional[str]]:
    """The run's hold on `cfg.work_dir` (`runtime.work_dir_hold`) for the `with` block: taken by rank 0 of a
    launcher's run (before any process group exists), shared by the other ranks, which take none.

    Raises:
        WorkDirBusyError: if another live run holds the work dir.
    """
    if launcher_rank(cfg.launcher) != 0:
        yield None
        return
    with hold_work_dir(cfg.work_dir) as lock:
        yield lock


def build_runner(cfg: Config):
    """The config's `runner_type`, or the project's RGD3DRunner."""
    return RUNNERS.build(cfg) if "runner_type" in cfg else RGD3DRunner.from_cfg(cfg)

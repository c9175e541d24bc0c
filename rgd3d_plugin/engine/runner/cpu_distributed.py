"""Process-group set-up for distributed training on CPUs (gloo), for the pytorch and slurm launchers, a
process's rank as its launcher gave it (readable before the group exists), and the orderly shutdown of a run's
process group (any backend)."""
import datetime
import os
import subprocess
from typing import Optional

import torch.distributed as dist


def init_cpu_process_group(launcher: str, timeout_s: Optional[float] = None) -> None:
    """Initialises a gloo process group from the launcher's environment.

    mmengine's `init_dist` always calls `torch.cuda.set_device`, which fails on a CPU build of torch.

    Args:
        launcher: 'pytorch' (torchrun sets RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT) or 'slurm'
            (srun sets SLURM_PROCID, SLURM_NTASKS, SLURM_NODELIST; MASTER_PORT defaults to 29500).
        timeout_s: collective timeout in seconds (mmengine's `dist_cfg.timeout`); torch's default if None.

    Raises:
        ValueError: for another launcher.
        RuntimeError: when the launcher's environment variables are missing.
    """
    if launcher == "slurm":
        _export_slurm_env()
    elif launcher != "pytorch":
        raise ValueError(f"launcher must be 'pytorch' or 'slurm' for CPU training, got {launcher!r}")
    missing = [k for k in ("RANK", "WORLD_SIZE", "MASTER_ADDR", "MASTER_PORT") if k not in os.environ]
    if missing:
        raise RuntimeError(f"launcher {launcher!r}: environment variables {missing} are not set; "
                           "start the job with tools/dist_train.sh (torchrun) or tools/slurm_train.sh")
    kwargs = {} if timeout_s is None else {"timeout": datetime.timedelta(seconds=timeout_s)}
    dist.init_process_group(backend="gloo", init_method="env://", **kwargs)


def launcher_rank(launcher: str) -> int:
    """This process's global rank as its launcher set it, readable before any process group exists.

    Args:
        launcher: 'none' (rank 0), 'pytorch' (torchrun's RANK) or 'slurm' (srun's SLURM_PROCID).

    Raises:
        ValueError: for another launcher, or a rank variable that is not an integer.
    """
    if launcher == "none":
        return 0
    if launcher not in ("pytorch", "slurm"):
        raise ValueError(f"launcher must be 'none', 'pytorch' or 'slurm', got {launcher!r}")
    variable = "RANK" if launcher == "pytorch" else "SLURM_PROCID"
    value = os.environ.get(variable, "0")
    try:
        return int(value)
    except ValueError:
        raise ValueError(f"launcher {launcher!r}: {variable}={value!r} is not an integer rank") from None


def _export_slurm_env() -> None:
    """Translates srun's variables into the env:// ones torch reads (the first node is the master)."""
    for key in ("SLURM_PROCID", "SLURM_NTASKS", "SLURM_NODELIST"):
        if key not in os.environ:
            raise RuntimeError(f"launcher 'slurm': {key} is not set; start the job with srun "
                               "(tools/slurm_train.sh)")
    if "MASTER_ADDR" not in os.environ:
        first = subprocess.run(["scontrol", "show", "hostnames", os.environ["SLURM_NODELIST"]],
                               check=True, capture_output=True, text=True).stdout.split()[0]
        os.environ["MASTER_ADDR"] = first
    os.environ.setdefault("MASTER_PORT", "29500")
    os.environ["RANK"] = os.environ["SLURM_PROCID"]
    os.environ["WORLD_SIZE"] = os.environ["SLURM_NTASKS"]
    os.environ.setdefault("LOCAL_RANK", os.environ.get("SLURM_LOCALID", "0"))


def shutdown_process_group() -> None:
    """Waits until every rank is done, then destroys the default process group; a no-op without one.

    A process group left for interpreter exit is torn down in whatever order the ranks get there: a rank
    whose peers already closed their connections can abort in the backend's destructor (SIGABRT with gloo),
    and torchrun then fails the whole job after every rank finished its work. Called by the tools at the end
    of a successful run (a failed one ends through torchrun, which stops the other ranks).
    """
    if dist.is_available() and dist.is_initialized():
        dist.barrier()
        dist.destroy_process_group()

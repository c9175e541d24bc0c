"""init_cpu_process_group: the errors that name the launcher or the missing environment variables."""
import pytest

from rgd3d_plugin.engine.runner.cpu_distributed import init_cpu_process_group


def test_cpu_process_group_errors(monkeypatch):
    with pytest.raises(ValueError, match="launcher must be 'pytorch' or 'slurm'"):
        init_cpu_process_group("mpi")
    for key in ("RANK", "WORLD_SIZE", "MASTER_ADDR", "MASTER_PORT", "SLURM_PROCID"):
        monkeypatch.delenv(key, raising=False)
    with pytest.raises(RuntimeError, match=r"\['RANK', 'WORLD_SIZE', 'MASTER_ADDR', 'MASTER_PORT'\]"):
        init_cpu_process_group("pytorch")
    with pytest.raises(RuntimeError, match="SLURM_PROCID is not set"):
        init_cpu_process_group("slurm")

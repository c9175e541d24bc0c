"""init_cpu_process_group: the errors that name the launcher or the missing environment variables; the rank a
launcher gives a process before any process group exists."""
import pytest

from rgd3d_plugin.engine.runner.cpu_distributed import init_cpu_process_group, launcher_rank


def test_cpu_process_group_errors(monkeypatch):
    with pytest.raises(ValueError, match="launcher must be 'pytorch' or 'slurm'"):
        init_cpu_process_group("mpi")
    for key in ("RANK", "WORLD_SIZE", "MASTER_ADDR", "MASTER_PORT", "SLURM_PROCID"):
        monkeypatch.delenv(key, raising=False)
    with pytest.raises(RuntimeError, match=r"\['RANK', 'WORLD_SIZE', 'MASTER_ADDR', 'MASTER_PORT'\]"):
        init_cpu_process_group("pytorch")
    with pytest.raises(RuntimeError, match="SLURM_PROCID is not set"):
        init_cpu_process_group("slurm")


def test_launcher_rank_reads_the_launchers_variable(monkeypatch):
    monkeypatch.setenv("RANK", "3")
    monkeypatch.setenv("SLURM_PROCID", "5")
    assert (launcher_rank("none"), launcher_rank("pytorch"), launcher_rank("slurm")) == (0, 3, 5)
    monkeypatch.delenv("RANK")
    assert launcher_rank("pytorch") == 0  # a single process started without torchrun
    monkeypatch.setenv("SLURM_PROCID", "x")
    with pytest.raises(ValueError, match="launcher 'slurm': SLURM_PROCID='x' is not an integer rank"):
        launcher_rank("slurm")
    with pytest.raises(ValueError, match="launcher must be 'none', 'pytorch' or 'slurm', got 'mpi'"):
        launcher_rank("mpi")

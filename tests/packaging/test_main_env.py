"""The project's .venv stays free of the OpenMMLab detection stack (it lives in .mmdet3d-venv)."""
import importlib.util
import pathlib
import sys

import pytest

from tests import REPO_ROOT


def test_project_venv_has_no_mmcv_mmdet_or_mmdet3d():
    if pathlib.Path(sys.prefix).resolve() != (REPO_ROOT / ".venv").resolve():
        pytest.skip(f"checks the project's .venv; this interpreter is {sys.prefix}")
    present = [name for name in ("mmcv", "mmdet", "mmdet3d") if importlib.util.find_spec(name) is not None]
    assert not present, f"{present} installed in .venv: install them in .mmdet3d-venv (tools/setup_mmdet3d_env.sh)"

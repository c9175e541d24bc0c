"""Where the devkit-equality tests find the VoD devkit, and what happens when it is missing."""
import os
import subprocess
import sys

import pytest

from rgd3d_plugin.testing.vod_devkit import DEVKIT_PYTHON_ENV, DEVKIT_REQUIRED_ENV, find_devkit_python, run_vod_devkit
from tests import REPO_ROOT
from tests.no_skip import NO_SKIP_ENV


def test_default_is_the_checkouts_devkit_venv_and_the_variable_overrides_it(tmp_path, monkeypatch):
    monkeypatch.delenv(DEVKIT_PYTHON_ENV, raising=False)
    assert find_devkit_python(tmp_path) == str(tmp_path / ".devkit-venv" / "bin" / "python")
    monkeypatch.setenv(DEVKIT_PYTHON_ENV, "/opt/other/python")
    assert find_devkit_python(tmp_path) == "/opt/other/python"


def test_a_missing_interpreter_is_named_with_the_setup_script(tmp_path):
    missing = tmp_path / "no-python"
    with pytest.raises(FileNotFoundError, match=rf"devkit python not found: {missing} .*tools/setup_devkit_env\.sh"):
        run_vod_devkit(str(missing), [(str(tmp_path), str(tmp_path))])


def _run_devkit_tests(tmp_path, **env):
    # Neither CI switch of this run reaches the inner one: it must see the devkit's own skip.
    run_env = {k: v for k, v in os.environ.items() if k not in (DEVKIT_REQUIRED_ENV, NO_SKIP_ENV)}
    run_env.update(env, **{DEVKIT_PYTHON_ENV: str(tmp_path / "absent" / "python")})
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-rs", "-p", "no:cacheprovider",
                           "tests/evaluation/test_devkit.py"],
                          cwd=REPO_ROOT, env=run_env, capture_output=True, text=True, timeout=600)


@pytest.mark.slow
def test_missing_devkit_skips_naming_the_script_and_fails_where_required(tmp_path):
    skipped = _run_devkit_tests(tmp_path)
    assert skipped.returncode == 0, skipped.stdout
    assert "7 skipped" in skipped.stdout
    assert "VoD devkit environment not found" in skipped.stdout and "tools/setup_devkit_env.sh" in skipped.stdout
    required = _run_devkit_tests(tmp_path, **{DEVKIT_REQUIRED_ENV: "1"})
    assert required.returncode == 1, required.stdout
    assert "7 errors" in required.stdout and "skipped" not in required.stdout
    assert f"{DEVKIT_REQUIRED_ENV}=1 requires it" in required.stdout

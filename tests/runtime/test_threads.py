"""The OpenMP thread policy: the environment it completes, and the re-exec before torch reads it."""
import os
import subprocess
import sys

import pytest

from rgd3d_plugin.runtime.threads import THREADS_ENV, shell_exports, thread_count_is_adaptive, thread_policy_env

_POLICY_VARS = ("OMP_NUM_THREADS", "OMP_WAIT_POLICY", "GOMP_SPINCOUNT", THREADS_ENV)


@pytest.mark.parametrize("env, added", [
    ({}, {"GOMP_SPINCOUNT": "10000"}),
    ({"OMP_NUM_THREADS": "2"}, {"GOMP_SPINCOUNT": "10000"}),
    ({"OMP_NUM_THREADS": "1"}, {}),  # one thread never waits for another
    ({"OMP_WAIT_POLICY": "PASSIVE"}, {}),  # the user's wait policy is kept
    ({"GOMP_SPINCOUNT": "300000"}, {}),
    ({THREADS_ENV: "3"}, {"OMP_NUM_THREADS": "3", "GOMP_SPINCOUNT": "10000"}),
    ({THREADS_ENV: "1"}, {"OMP_NUM_THREADS": "1"}),
    ({THREADS_ENV: "4", "OMP_NUM_THREADS": "2"}, {"GOMP_SPINCOUNT": "10000"}),  # OMP_NUM_THREADS wins
    ({THREADS_ENV: "off"}, {}),
    ({THREADS_ENV: " Auto "}, {"GOMP_SPINCOUNT": "10000"}),
])
def test_policy_completes_the_environment_and_keeps_the_users_settings(env, added):
    assert thread_policy_env(env) == added


def test_policy_bad_project_variable_and_adaptivity():
    with pytest.raises(ValueError, match=rf"{THREADS_ENV}='two': expected 'auto', 'off' or a positive thread count"):
        thread_policy_env({THREADS_ENV: "two"})
    with pytest.raises(ValueError, match=rf"{THREADS_ENV}='0'"):
        thread_policy_env({THREADS_ENV: "0"})
    assert thread_count_is_adaptive({}) and thread_count_is_adaptive({THREADS_ENV: "auto"})
    assert not thread_count_is_adaptive({"OMP_NUM_THREADS": "2"})
    assert not thread_count_is_adaptive({THREADS_ENV: "2"}) and not thread_count_is_adaptive({THREADS_ENV: "off"})
    assert shell_exports({}) == "export GOMP_SPINCOUNT=10000\n"
    assert shell_exports({THREADS_ENV: "2"}) == "export OMP_NUM_THREADS=2\nexport GOMP_SPINCOUNT=10000\n"


def _clean_env(**extra):
    env = {k: v for k, v in os.environ.items() if k not in _POLICY_VARS}
    env.update(extra)
    return env


def test_a_tool_that_imported_torch_reexecutes_once_with_the_policy():
    code = ("import os, sys, torch\n"
            "print('start', os.environ.get('GOMP_SPINCOUNT'), flush=True)\n"
            "from rgd3d_plugin.runtime.threads import apply_thread_policy\n"
            "apply_thread_policy()\n"
            "print('running', os.environ['GOMP_SPINCOUNT'], sys.argv[1:])\n")
    proc = subprocess.run([sys.executable, "-u", "-c", code, "a", "--b"], env=_clean_env(), capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    # The first start had no policy and torch loaded: one re-exec with the same arguments; then it runs.
    assert proc.stdout.splitlines() == ["start None", "start 10000", "running 10000 ['a', '--b']"]


def test_without_torch_loaded_the_policy_applies_in_place():
    code = ("import os, sys\n"
            "from rgd3d_plugin.runtime.threads import apply_thread_policy\n"
            "apply_thread_policy()\n"
            "assert 'torch' not in sys.modules\n"
            "print(os.environ['GOMP_SPINCOUNT'], os.environ.get('OMP_NUM_THREADS'))\n")
    for env, want in ((_clean_env(), "10000 None"), (_clean_env(**{THREADS_ENV: "2"}), "10000 2")):
        proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
        assert proc.returncode == 0 and proc.stdout.strip() == want, proc.stderr


def test_shell_form_for_the_entry_points():
    run = [sys.executable, "-m", "rgd3d_plugin.runtime.threads"]
    proc = subprocess.run(run, env=_clean_env(), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout == "export GOMP_SPINCOUNT=10000\n"
    proc = subprocess.run(run, env=_clean_env(OMP_NUM_THREADS="1"), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout == ""
    proc = subprocess.run(run, env=_clean_env(**{THREADS_ENV: "-1"}), capture_output=True, text=True, timeout=60)
    assert proc.returncode != 0 and f"{THREADS_ENV}='-1'" in proc.stderr

"""The OpenMP thread policy of the project's entry points, in one place (no torch import here).

torch's CPU build uses GNU OpenMP. Its threads spin-wait at the end of every parallel region (about
300,000 iterations by default) before they sleep; when another process holds a core, the region waits
for a descheduled thread, and a demo training step goes from 0.15 s to 7 s. The policy:

- `GOMP_SPINCOUNT=10000`: a thread sleeps after about 10,000 spins, so a busy machine costs a few
  times, not 45 times, the idle step; idle, the step keeps the default's speed (docs/benchmarks.md).
- the thread count stays torch's default (one per core) unless the user fixes it; CPU training then
  tunes it while it runs (`rgd3d_plugin.engine.AdaptiveThreadsHook`), since one thread beats two on a
  machine where another job holds a core.

OpenMP reads these variables once, when torch is imported: a shell entry point exports them
(`eval "$(python -m rgd3d_plugin.runtime.threads)"`), a Python tool calls `apply_thread_policy()` first
thing under `if __name__ == "__main__":`, which re-executes the process once if torch is already loaded.

The user overrides it: any of `OMP_WAIT_POLICY`, `GOMP_SPINCOUNT`, `OMP_NUM_THREADS` set by the user is
kept as it is; `RGD3D_THREADS=N` fixes the thread count at N (exported as `OMP_NUM_THREADS`);
`RGD3D_THREADS=off` leaves everything to OpenMP's and torch's defaults.
"""
import os
import shlex
import sys
from typing import Dict, Mapping, Optional

THREADS_ENV = "RGD3D_THREADS"
SPIN_COUNT = 10000
_WAIT_VARIABLES = ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT")


def _project_setting(env: Mapping[str, str]) -> str:
    """'auto', 'off' or a positive integer as a string; ValueError naming the variable otherwise."""
    value = env.get(THREADS_ENV, "").strip().lower() or "auto"
    if value in ("auto", "off") or (value.isdigit() and int(value) > 0):
        return value
    raise ValueError(f"{THREADS_ENV}={env[THREADS_ENV]!r}: expected 'auto', 'off' or a positive thread count")


def thread_policy_env(environ: Optional[Mapping[str, str]] = None) -> Dict[str, str]:
    """The variables the policy adds to `environ` (default `os.environ`); those already set are kept.

    Args:
        environ: the environment to complete.

    Returns:
        name -> value of each variable to set (empty when there is nothing to add).

    Raises:
        ValueError: if `RGD3D_THREADS` is neither 'auto', 'off' nor a positive integer.
    """
    env = os.environ if environ is None else environ
    setting = _project_setting(env)
    if setting == "off":
        return {}
    added = {}
    if setting != "auto" and "OMP_NUM_THREADS" not in env:
        added["OMP_NUM_THREADS"] = setting
    threads = env.get("OMP_NUM_THREADS", added.get("OMP_NUM_THREADS"))
    if threads != "1" and not any(name in env for name in _WAIT_VARIABLES):
        added["GOMP_SPINCOUNT"] = str(SPIN_COUNT)  # a single thread never waits: nothing to bound then
    return added


def thread_count_is_adaptive(environ: Optional[Mapping[str, str]] = None) -> bool:
    """Whether training may tune the thread count: neither `OMP_NUM_THREADS` nor `RGD3D_THREADS` fixes it."""
    env = os.environ if environ is None else environ
    return "OMP_NUM_THREADS" not in env and _project_setting(env) == "auto"


def apply_thread_policy() -> None:
    """Puts the policy into `os.environ`, before torch reads it.

    Call it first thing under a tool's `if __name__ == "__main__":`. When the tool has already imported
    torch (its module-level imports), OpenMP has read its variables, so the process re-executes itself
    once with the completed environment (the same interpreter, flags and arguments); the second start
    finds nothing to add.
    """
    added = thread_policy_env()
    if not added:
        return
    os.environ.update(added)
    if "torch" in sys.modules:
        sys.stdout.flush()
        sys.stderr.flush()
        os.execv(sys.executable, [sys.executable, *sys.orig_argv[1:]])


def shell_exports(environ: Optional[Mapping[str, str]] = None) -> str:
    """`export NAME=value` lines of the policy, for `eval "$(python -m rgd3d_plugin.runtime.threads)"`."""
    return "".join(f"export {name}={shlex.quote(value)}\n" for name, value in thread_policy_env(environ).items())


if __name__ == "__main__":
    try:
        sys.stdout.write(shell_exports())
    except ValueError as err:
        sys.exit(f"rgd3d_plugin.runtime.threads: {err}")

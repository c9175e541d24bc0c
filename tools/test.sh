#!/usr/bin/env bash
# Sets up the environment (first run only) and runs the test suite. Extra arguments go to pytest.
#
# Two phases: every test but those marked `alone` on $RGD3D_TEST_WORKERS pytest-xdist workers (default 2,
# tests/parallel.py says how they split), then the `alone` tests, which load the machine themselves, by
# themselves. RGD3D_TEST_WORKERS=0 runs the first phase in this process.
set -euo pipefail
REPO_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck disable=SC1091
source "$REPO_ROOT/tools/setup_env.sh"
cd "$REPO_ROOT"
# The OpenMP thread policy (rgd3d_plugin/runtime/threads.py), exported before torch is imported.
THREAD_POLICY="$(python -m rgd3d_plugin.runtime.threads)"
eval "$THREAD_POLICY"
WORKERS="${RGD3D_TEST_WORKERS:-2}"
python -m pytest tests -q -n "$WORKERS" --dist loadgroup -m "not alone" "$@"
# pytest's 5: the arguments selected no `alone` test.
python -m pytest tests -q -m alone "$@" || [ $? -eq 5 ]

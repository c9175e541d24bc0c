#!/usr/bin/env bash
# Sets up the environment (first run only) and runs the test suite. Extra arguments go to pytest.
set -euo pipefail
REPO_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck disable=SC1091
source "$REPO_ROOT/tools/setup_env.sh"
cd "$REPO_ROOT"
# The OpenMP thread policy (rgd3d_plugin/runtime/threads.py), exported before torch is imported.
THREAD_POLICY="$(python -m rgd3d_plugin.runtime.threads)"
eval "$THREAD_POLICY"
python -m pytest tests -q "$@"

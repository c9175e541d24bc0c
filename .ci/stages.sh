# Stage timing and the CI cache, sourced by .ci/run (docs/development.md lists the stages and their times).
#
#   stage NAME CMD ARGS...      runs CMD in the foreground; prints `[ci] NAME` and `[ci] NAME: <seconds> s`
#   stage_bg NAME CMD ARGS...   starts CMD in the background, its output in a log of its own
#   stage_wait NAME             waits for a background stage, prints its log and `[ci] NAME: <seconds> s`
#                               (the time from its start to its end), and fails as the stage failed
#   ci_total                    prints `[ci] total: <seconds> s`
#   ci_cache_dir NAME KEY...    prints a folder of the user's cache for NAME, keyed by a hash of KEY...

CI_START_S=$SECONDS
CI_BG_DIR="$(mktemp -d)"

stage() {
  local name="$1" start=$SECONDS
  shift
  echo "[ci] $name"
  "$@"
  echo "[ci] $name: $((SECONDS - start)) s"
}

stage_bg() {
  local name="$1" slug
  shift
  slug="$(printf '%s' "$name" | tr -c 'A-Za-z0-9' '_')"
  echo "[ci] $name (in the background)"
  (
    start=$SECONDS
    rc=0
    "$@" > "$CI_BG_DIR/$slug.log" 2>&1 || rc=$?
    echo "$rc $((SECONDS - start))" > "$CI_BG_DIR/$slug.done"
  ) &
  echo $! > "$CI_BG_DIR/$slug.pid"
}

stage_wait() {
  local name="$1" slug rc seconds
  slug="$(printf '%s' "$name" | tr -c 'A-Za-z0-9' '_')"
  wait "$(cat "$CI_BG_DIR/$slug.pid")" || true
  cat "$CI_BG_DIR/$slug.log"
  read -r rc seconds < "$CI_BG_DIR/$slug.done"
  echo "[ci] $name: $seconds s (in the background)"
  if [ "$rc" != 0 ]; then
    echo "[ci] $name failed with exit code $rc"
    return "$rc"
  fi
}

ci_total() {
  echo "[ci] total: $((SECONDS - CI_START_S)) s"
}

# Outside the clone, so a fresh clone finds it; RGD3D_CI_CACHE=DIR moves it, and an empty folder is a cold run.
CI_CACHE="${RGD3D_CI_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/rgd3d_plugin/ci}"

ci_cache_dir() {
  local name="$1" key
  shift
  key="$(printf '%s\n' "$(python3 -c 'import sys; print(sys.version)')" "$@" | sha256sum | cut -c1-16)"
  mkdir -p "$CI_CACHE"
  echo "$CI_CACHE/$name-$key"
}

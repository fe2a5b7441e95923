# Shared by scripts/run and scripts/test: step reporting and the build.
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD_DIR="${SCENIC_BUILD_DIR:-$ROOT/build}"
JOBS="${SCENIC_JOBS:-$(nproc)}"

step() {  # step NAME COMMAND...: prints the step, runs it, exits naming the step on failure
  local name="$1"; shift
  echo "==> [$name] $*"
  if ! "$@"; then
    echo "==> FAILED at step '$name'" >&2
    exit 1
  fi
}

configure_and_build() {  # configure_and_build [SETUP_ARGS...]
  step setup "$ROOT/scripts/setup" "$@"
  step configure cmake -S "$ROOT" -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release ${SCENIC_CMAKE_ARGS:-}
  step build cmake --build "$BUILD_DIR" -j"$JOBS"
}

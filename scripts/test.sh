#!/usr/bin/env bash
# README command two: set up the pinned environment (first run only), lint (ruff.toml),
# then run the whole test suite. Extra arguments go to pytest (e.g. -m "not slow", -k params, -x).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${VENV:-$ROOT/.venv}"
VENV="$VENV" bash "$ROOT/scripts/setup_venv.sh"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST  # nothing leaves loopback (test/conftest.py sets it too)
export AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
cd "$ROOT"
"$VENV/bin/ruff" check --quiet . || { echo "error: ruff check failed (see above; ruff.toml)" >&2; exit 1; }
exec "$VENV/bin/python" -m pytest "$@"

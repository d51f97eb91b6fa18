#!/usr/bin/env bash
# README command one: set up the pinned environment (first run only), then run the demo:
# planner_node + fake_perception on the paper's lane_end scenario, printing every decision
# with its per-maneuver values and the outcome. Extra arguments go to scripts/demo.py.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${VENV:-$ROOT/.venv}"
VENV="$VENV" bash "$ROOT/scripts/setup_venv.sh"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
cd "$ROOT"
exec "$VENV/bin/python" scripts/demo.py "$@"

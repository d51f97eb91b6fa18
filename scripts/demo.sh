#!/usr/bin/env bash
# README command one: set up the pinned environment (first run only), then run the demo:
# planner_node (its defaults: the vehicle profile) + fake_perception on the lane_end scenario,
# printing its decisions with their per-maneuver values and the outcome. Extra arguments go
# to scripts/demo.py.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${VENV:-$ROOT/.venv}"
VENV="$VENV" bash "$ROOT/scripts/setup_venv.sh"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
cd "$ROOT"
exec "$VENV/bin/python" scripts/demo.py "$@"

#!/usr/bin/env bash
# Create (or update) the project's virtual environment with pinned dependencies.
#   scripts/setup_venv.sh            -> .venv in the repository root
#   VENV=/path scripts/setup_venv.sh -> elsewhere
# Needs: Python >= 3.11 with venv (Debian/Ubuntu: apt-get install python3-venv). No ROS.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${VENV:-$ROOT/.venv}"
PYTHON="${PYTHON:-python3}"
STAMP="$VENV/.cormcts_ros_installed"
INPUTS=("$ROOT/setup.py" "$ROOT/requirements-ros.txt" "$ROOT/requirements-tools.txt" "$ROOT/constraints.txt" "$ROOT/requirements-commonroad.txt")

if ! "$PYTHON" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else 1)'; then
    echo "error: $PYTHON is $("$PYTHON" --version 2>&1); Python >= 3.11 is required (set PYTHON=...)" >&2
    exit 1
fi
wanted="$(cat "${INPUTS[@]}" | sha256sum | cut -d' ' -f1)"
if [[ -f "$STAMP" && "$(cat "$STAMP")" == "$wanted" && -x "$VENV/bin/python" ]]; then
    exit 0  # up to date
fi
echo "== creating $VENV (pinned dependencies from PyPI; about 1.9 GB on disk) =="
start=$(date +%s)
if [[ ! -x "$VENV/bin/python" ]]; then
    "$PYTHON" -m venv "$VENV" || {
        echo "error: '$PYTHON -m venv' failed; on Debian/Ubuntu: sudo apt-get install python3-venv" >&2
        exit 1
    }
fi
LOG="$VENV/pip-install.log"
pip_install() {  # quiet unless it fails: then show the end of the log
    "$VENV/bin/python" -m pip install --disable-pip-version-check "$@" >>"$LOG" 2>&1 || {
        tail -n 40 "$LOG" >&2
        echo "error: pip install failed (full log: $LOG)" >&2
        exit 1
    }
}
: > "$LOG"
pip_install --upgrade "pip==26.3"
pip_install -c "$ROOT/constraints.txt" -r "$ROOT/requirements-ros.txt" -r "$ROOT/requirements-tools.txt"
pip_install -c "$ROOT/constraints.txt" -e "$ROOT[test,eval,sumo,bag,fast,sweep,map,commonroad]"
# commonroad-io pins protobuf==3.20.2, ray needs >= 3.20.3: see requirements-commonroad.txt
pip_install -c "$ROOT/constraints.txt" --no-deps -r "$ROOT/requirements-commonroad.txt"
echo "$wanted" > "$STAMP"
echo "== environment ready in $(( $(date +%s) - start )) s =="

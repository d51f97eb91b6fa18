"""``python -m cormcts_ros.sumo_eval``: the evaluation runner with ``--world sumo`` (an alias)."""

import sys

from cormcts_ros.tools.evaluate.cli import sumo_main

if __name__ == "__main__":
    sys.exit(sumo_main())

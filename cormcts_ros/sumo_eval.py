"""``python -m cormcts_ros.sumo_eval``: the documented entry point of :mod:`cormcts_ros.tools.evaluate.sumo_world`."""

import sys

from cormcts_ros.tools.evaluate.sumo_world import main

if __name__ == "__main__":
    sys.exit(main())

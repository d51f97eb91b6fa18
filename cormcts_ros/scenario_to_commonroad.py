"""``python -m cormcts_ros.scenario_to_commonroad SCENARIO OUT_DIR``: a scenario file as
CommonRoad XML files (:mod:`cormcts_ros.worlds.commonroad.convert`)."""

import sys

from cormcts_ros.worlds.commonroad.convert import main

if __name__ == "__main__":
    sys.exit(main())

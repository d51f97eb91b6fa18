"""``python -m cormcts_ros.scenario_to_lanelet2 SCENARIO OUT.osm``: a scenario's road as a
Lanelet2 map (:mod:`cormcts_ros.maps.scenario_to_lanelet2`); prints the route's lanelet ids."""

import sys

from cormcts_ros.maps.scenario_to_lanelet2 import main

if __name__ == "__main__":
    sys.exit(main())

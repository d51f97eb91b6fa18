"""``python -m cormcts_ros.faults``: the documented entry point of
:mod:`cormcts_ros.tools.faults`."""

import sys

from cormcts_ros.tools.faults import main

if __name__ == "__main__":
    sys.exit(main())

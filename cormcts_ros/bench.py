"""``python -m cormcts_ros.bench``: the documented entry point of
:mod:`cormcts_ros.tools.bench`."""

import sys

from cormcts_ros.tools.bench import main

if __name__ == "__main__":
    sys.exit(main())

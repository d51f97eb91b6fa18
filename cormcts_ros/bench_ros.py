"""``python -m cormcts_ros.bench_ros``: the documented entry point of
:mod:`cormcts_ros.tools.bench_ros`."""

import sys

from cormcts_ros.tools.bench_ros import main

if __name__ == "__main__":
    sys.exit(main())

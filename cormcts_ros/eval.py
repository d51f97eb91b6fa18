"""``python -m cormcts_ros.eval``: the evaluation runner
(:mod:`cormcts_ros.tools.evaluate.cli`)."""

import sys

from cormcts_ros.tools.evaluate.cli import main

if __name__ == "__main__":
    sys.exit(main())

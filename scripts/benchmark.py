"""``kite-env benchmark``: see :mod:`agents.cli.benchmark` (``python scripts/benchmark.py --help``)."""

import sys

from agents.cli.benchmark import main

if __name__ == "__main__":
    sys.exit(main())

"""``kite-env benchmark``: see :mod:`agents.commands.benchmark` (``python scripts/benchmark.py --help``)."""

import sys

from agents.commands.benchmark import main

if __name__ == "__main__":
    sys.exit(main())

"""``kite-env tidal-cycle``: see :mod:`agents.cli.tidal_cycle` (``python scripts/tidal_cycle.py --help``)."""

import sys

from agents.cli.tidal_cycle import main

if __name__ == "__main__":
    sys.exit(main())

"""``kite-env tidal-cycle``: see :mod:`agents.commands.tidal_cycle` (``python scripts/tidal_cycle.py --help``)."""

import sys

from agents.commands.tidal_cycle import main

if __name__ == "__main__":
    sys.exit(main())

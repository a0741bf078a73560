"""``kite-env power-curve``: see :mod:`agents.cli.power_curve` (``python scripts/power_curve.py --help``)."""

import sys

from agents.cli.power_curve import main

if __name__ == "__main__":
    sys.exit(main())

"""``kite-env simulate``: see :mod:`agents.cli.simulate` (``python scripts/simulate.py --help``)."""

import sys

from agents.cli.simulate import main

if __name__ == "__main__":
    sys.exit(main())

"""``kite-env simulate``: see :mod:`agents.commands.simulate` (``python scripts/simulate.py --help``)."""

import sys

from agents.commands.simulate import main

if __name__ == "__main__":
    sys.exit(main())

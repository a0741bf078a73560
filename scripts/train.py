"""``kite-env train``: see :mod:`agents.commands.train` (``python scripts/train.py --help``)."""

import sys

from agents.commands.train import main

if __name__ == "__main__":
    sys.exit(main())

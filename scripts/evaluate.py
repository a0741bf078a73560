"""``kite-env evaluate``: see :mod:`agents.commands.evaluate` (``python scripts/evaluate.py --help``)."""

import sys

from agents.commands.evaluate import main

if __name__ == "__main__":
    sys.exit(main())

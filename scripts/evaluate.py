"""``kite-env evaluate``: see :mod:`agents.cli.evaluate` (``python scripts/evaluate.py --help``)."""

import sys

from agents.cli.evaluate import main

if __name__ == "__main__":
    sys.exit(main())

"""``kite-env rl-table``: see :mod:`agents.cli.rl_table` (``python scripts/rl_table.py --help``)."""

import sys

from agents.cli.rl_table import main

if __name__ == "__main__":
    sys.exit(main())

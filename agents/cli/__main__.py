"""``python -m agents.cli COMMAND``: the same as the ``kite-env`` console command."""

import sys

from agents.cli import main

sys.exit(main())

"""``kite-env COMMAND [ARGS]``: the project's command-line tools in one console command::

    kite-env simulate [--design ... --speed ... --rudder-deg ...]    one flight, thesis-style plots
    kite-env benchmark --agent baseline|constant|random|MODEL --suite quick|full [--compare A B ...]
    kite-env train --algo ppo|sac|td3|tqc|recurrentppo|ars --config configs/train/ALGO.toml
                   [--total-timesteps N] [--time-budget-min M] [--cpu K] ...
    kite-env evaluate MODEL [--suite full]                            a policy against the baseline
    kite-env rl-table [--algos ... --seeds ... --budget-min 10]       algorithms x seeds, equal wall clock
    kite-env zoo-config [--check]                                     RL Zoo's YAML from configs/train/
    kite-env power-curve --design D --agent A [--site example]         power curve and annual energy
    kite-env tidal-cycle --design D [--agent A] [--cycles N]           whole tides with slack water

``kite-env COMMAND --help`` describes each. train and evaluate need the ``[rl]`` extra.
"""

from __future__ import annotations

import importlib
import sys

COMMANDS = {
    "simulate": "agents.cli.simulate",
    "benchmark": "agents.cli.benchmark",
    "train": "agents.cli.train",
    "evaluate": "agents.cli.evaluate",
    "rl-table": "agents.cli.rl_table",
    "zoo-config": "agents.cli.zoo_config",
    "power-curve": "agents.cli.power_curve",
    "tidal-cycle": "agents.cli.tidal_cycle",
}


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0 if argv else 2
    command, rest = argv[0], argv[1:]
    if command not in COMMANDS:
        print(f"kite-env: unknown command {command!r}; one of {list(COMMANDS)}", file=sys.stderr)
        return 2
    return importlib.import_module(COMMANDS[command]).main(rest)


if __name__ == "__main__":
    sys.exit(main())

"""``kite-env COMMAND [ARGS]``: the project's command-line tools in one console command::

    kite-env simulate [--design ... --speed ... --rudder-deg ...]    one flight, thesis-style plots
    kite-env benchmark --agent baseline|constant|random|MODEL --suite quick|full|hard|headroom [--compare A B]
    kite-env train --algo ppo|sac|td3|tqc|recurrentppo|ars --config configs/train/ALGO.toml
                   [--total-timesteps N] [--time-budget-min M] [--cpu K] ...
    kite-env train --backend rllib --algo ppo [--total-timesteps N] [--env-runners K] ...   on Ray
    kite-env evaluate MODEL [--suite full]                            a policy against the baseline
    kite-env rl-table [--algos ... --seeds ... --budget-min 10]       algorithms x seeds, equal wall clock
    kite-env zoo-config [--check]                                     RL Zoo's YAML from configs/train/
    kite-env power-curve --design D --agent A [--site example]         power curve and annual energy
    kite-env tidal-cycle --design D [--agent A] [--cycles N]           whole tides with slack water
    kite-env ceiling --design D --speed V [--out DIR]                  the optimal periodic orbit (the ceiling)

``kite-env COMMAND --help`` describes each. train and evaluate need the ``[rl]`` extra, train
``--backend rllib`` the ``[rllib]`` one, ceiling the ``[hydro]`` one.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from agents.rl import MissingExtra

COMMANDS = {
    "simulate": "agents.cli.simulate",
    "benchmark": "agents.cli.benchmark",
    "train": "agents.cli.train",
    "evaluate": "agents.cli.evaluate",
    "rl-table": "agents.cli.rl_table",
    "zoo-config": "agents.cli.zoo_config",
    "power-curve": "agents.cli.power_curve",
    "tidal-cycle": "agents.cli.tidal_cycle",
    "ceiling": "agents.cli.ceiling",
}

#: the module of each ``kite-env train --backend``: Stable-Baselines3's (the default) or RLlib's
TRAIN_BACKENDS = {"sb3": "agents.cli.train", "rllib": "agents.cli.train_rllib"}


def command_module(command: str, rest: list[str]) -> str:
    """The module that runs a command (for ``train``, its ``--backend``'s)."""
    if command != "train":
        return COMMANDS[command]
    ap = argparse.ArgumentParser(prog="kite-env train", add_help=False)
    ap.add_argument("--backend", choices=tuple(TRAIN_BACKENDS), default="sb3")
    return TRAIN_BACKENDS[ap.parse_known_args(rest)[0].backend]


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0 if argv else 2
    command, rest = argv[0], argv[1:]
    if command not in COMMANDS:
        print(f"kite-env: unknown command {command!r}; one of {list(COMMANDS)}", file=sys.stderr)
        return 2
    try:
        return importlib.import_module(command_module(command, rest)).main(rest)
    except MissingExtra as exc:          # an optional extra the command needs: say which, no traceback
        print(f"kite-env {command}: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

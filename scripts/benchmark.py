"""Benchmark a controller on a suite of scenarios.

    python scripts/benchmark.py --agent baseline --suite full
    python scripts/benchmark.py --agent agents/pretrained/ppo_power/model.zip --suite quick
    python scripts/benchmark.py --compare baseline agents/pretrained/ppo_power/model.zip --suite full

``--agent`` is ``baseline``, ``constant``, ``random`` or the path of a saved SB3 model (with its
VecNormalize statistics beside it). Prints a markdown table per scenario and in aggregate,
writes ``results.csv``, ``results.json``, ``trajectories.png`` (each scenario's path on the
tether sphere against the reference figure eight, thesis fig 8.3) and ``power_tension.png``
under ``--out`` (default ``out/benchmark/<agent>_<suite>``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tqdm import tqdm

from agents import load_policy, make_agent
from kite_env.benchmark import aggregate, load_suite, run_episode
from kite_env.report import aggregate_table, table, write


def agent_factory(spec: str):
    """A callable design -> agent for a built-in name, or one loaded policy for a model path."""
    if spec in ("baseline", "constant", "random"):
        return lambda design: make_agent(spec, design=design)
    if not Path(spec).exists():
        raise SystemExit(f"--agent: {spec!r} is neither baseline, constant, random nor an existing model file")
    policy = load_policy(spec)
    return lambda design: policy


def label(spec: str) -> str:
    path = Path(spec)
    return (path.parent.name if path.suffix == ".zip" else path.name) if path.exists() else spec


def run(spec: str, suite: str) -> list[dict]:
    factory = agent_factory(spec)
    return [run_episode(factory, sc, keep_trajectory=True)
            for sc in tqdm(load_suite(suite), desc=f"{label(spec)} on {suite}", unit="scenario")]


def compare(specs: list[str], suite: str, out_root: Path) -> dict[str, dict]:
    """Run each agent on the suite, print and write its results; returns the aggregates."""
    named = {}
    for spec in specs:
        results = run(spec, suite)
        out = out_root / f"{label(spec)}_{Path(suite).stem}"      # a suite given as a path: its file name
        write(results, out, f"{label(spec)} on {suite}")
        print(f"\n## {label(spec)} on {suite}\n")
        print(table(results))
        named[label(spec)] = aggregate(results)
        print(f"\nwrote {out}/ (results.csv, results.json, trajectories.png, power_tension.png)")
    print(f"\n## aggregate over {suite}\n")
    print(aggregate_table(named))
    return named


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--agent", default="baseline")
    ap.add_argument("--compare", nargs=2, metavar=("A", "B"), help="two agents side by side")
    ap.add_argument("--suite", default="quick")
    ap.add_argument("--out", type=Path, default=Path("out/benchmark"))
    args = ap.parse_args(argv)
    compare(args.compare or [args.agent], args.suite, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())

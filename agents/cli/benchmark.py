"""Benchmark controllers on a suite of scenarios.

    kite-env benchmark --agent baseline --suite full
    kite-env benchmark --agent agents/pretrained/ppo_scratch --suite quick --out out/ppo_quick
    kite-env benchmark --compare baseline agents/pretrained/ppo_scratch --suite full

``--agent`` is ``baseline``, ``constant``, ``random`` or a saved policy (a ``model.zip``, the folder
holding one, or a checkpoint; loaded with the statistics of the same moment by
``agents.load_policy``). Prints a markdown table per scenario and in aggregate (the harness's
metrics, ``kite_env.evaluation.benchmark``: mean power over each episode's scheduled duration, zero
after an early end, with the energy, the early ends and the fraction of the time flown), and
writes ``results.csv``, ``results.json``, ``trajectories.png`` (each scenario's path on the
tether sphere against the reference figure eight, thesis fig 8.3) and ``power_tension.png`` into ``--out`` (default
``out/benchmark/<agent>_<suite>``); with ``--compare``, one such folder per agent under ``--out``
(default ``out/benchmark``) and ``comparison.md`` beside them.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tqdm import tqdm

from agents import BUILT_IN_AGENTS, make_agent
from agents.cli.resources import add_resource_options, use_resources
from kite_env._config import configs_dir
from kite_env.evaluation.benchmark import aggregate, load_suite, run_episode
from kite_env.evaluation.report import aggregate_table, table, write


def agent_factory(spec: str):
    """A callable design -> agent for a built-in name, or one loaded policy for a saved model."""
    if spec in BUILT_IN_AGENTS:
        return lambda design: make_agent(spec, design=design)
    try:
        return make_agent(spec)
    except ValueError as e:
        raise SystemExit(f"--agent: {e}") from None


def _labelled_path(spec: str) -> Path:
    """The path :func:`label` names: a ``model.zip``'s folder, else the path itself."""
    path = Path(spec)
    return path.parent if path.name == "model.zip" else path


def label(spec: str) -> str:
    """A name for an agent: a built-in's name, a model's folder (``model.zip``) or file stem."""
    if spec in BUILT_IN_AGENTS or not Path(spec).exists():
        return spec
    path = _labelled_path(spec)
    return path.name if path.is_dir() else path.stem


def distinct_labels(specs: list[str]) -> list[str]:
    """:func:`label` of each agent, with its parent folder's name before it where two would share
    one (``runs/s0/best`` and ``runs/s1/best`` are ``s0-best`` and ``s1-best``): each agent's
    results folder and column are its own. The same agent twice is refused."""
    names = [label(spec) for spec in specs]
    names = [f"{_labelled_path(spec).resolve().parent.name}-{name}"
             if names.count(name) > 1 and Path(spec).exists() else name
             for spec, name in zip(specs, names, strict=True)]
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise SystemExit(f"--compare: each agent once, got {', '.join(repeated)} more than once")
    return names


def run(spec: str, suite: str) -> list[dict]:
    factory = agent_factory(spec)
    return [run_episode(factory, sc, keep_trajectory=True)
            for sc in tqdm(load_suite(suite), desc=f"{label(spec)} on {suite}", unit="scenario")]


def benchmark(spec: str, suite: str, out: Path, name: str | None = None) -> dict:
    """Fly one agent on the suite, print its table and write its results into ``out``; returns the
    aggregate. ``name`` labels it (default :func:`label`)."""
    name = name or label(spec)
    results = run(spec, suite)
    write(results, out, f"{name} on {suite}")
    print(f"\n## {name} on {suite}\n")
    print(table(results))
    print(f"\nwrote {out}/ (results.csv, results.json, trajectories.png, power_tension.png)")
    return aggregate(results)


def compare(specs: list[str], suite: str, out_root: Path) -> dict[str, dict]:
    """Each agent on the suite into ``out_root/<agent>_<suite>/``, and the comparison table."""
    named = {name: benchmark(spec, suite, out_root / f"{name}_{Path(suite).stem}", name)
             for name, spec in zip(distinct_labels(specs), specs, strict=True)}
    out_root.mkdir(parents=True, exist_ok=True)
    text = f"## aggregate over {suite}\n\n{aggregate_table(named)}\n"
    (out_root / "comparison.md").write_text(text)
    print(f"\n{text}\nwrote {out_root / 'comparison.md'}")
    return named


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``kite-env benchmark`` (the docs' command-line page is generated from it)."""
    ap = argparse.ArgumentParser(prog="kite-env benchmark", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--agent", default="baseline")
    ap.add_argument("--compare", nargs="+", metavar="AGENT", help="agents side by side")
    suites = ", ".join(sorted(p.stem for p in (Path(configs_dir()) / "benchmark").glob("*.toml")))
    ap.add_argument("--suite", default="quick", help=f"a suite in configs/benchmark/ ({suites}) or a suite file")
    ap.add_argument("--out", type=Path, default=None)
    add_resource_options(ap)
    return ap


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    use_resources(args)
    if args.compare:
        compare(args.compare, args.suite, args.out or Path("out/benchmark"))
    else:
        benchmark(args.agent, args.suite,
                  args.out or Path("out/benchmark") / f"{label(args.agent)}_{Path(args.suite).stem}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The benchmark's metrics of the baseline and of each shipped policy on a suite, as JSON: run it
before and after a change that must not alter behaviour (a refactor, a move) and compare.

    python scripts/behaviour_check.py --out before.json            # on the old code
    python scripts/behaviour_check.py --out after.json --compare before.json

``--compare`` exits 1 and names every metric that differs; equality is exact (the JSON's floats
are written with ``repr`` precision, so any change in the last bit shows).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from tqdm import tqdm

import agents
from kite_env.evaluation.benchmark import run_suite

PRETRAINED = Path(agents.__file__).resolve().parent / "pretrained"


def agent_names() -> list[str]:
    return ["baseline", *sorted(str(p) for p in PRETRAINED.iterdir() if (p / "model.zip").exists())]


def measure(suite: str, executor: str | None) -> dict:
    out = {}
    for name in tqdm(agent_names(), desc=f"agents on {suite}"):
        agent = agents.make_agent(name)
        results = run_suite(agent, suite, executor=executor)
        key = Path(name).name
        out[key] = [{k: v for k, v in r.items() if not k.startswith("trajectory")} for r in results]
    return out


def differences(a, b, where: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        keys = sorted(set(a) | set(b))
        return [d for k in keys for d in differences(a.get(k), b.get(k), f"{where}/{k}")]
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True)) for d in differences(x, y, f"{where}[{i}]")]
    return [] if a == b else [f"{where}: {a!r} != {b!r}"]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--suite", default="full", help="benchmark suite (default: full)")
    p.add_argument("--out", type=Path, required=True, help="JSON file to write")
    p.add_argument("--compare", type=Path, help="a JSON file written before: exit 1 on any difference")
    p.add_argument("--executor", default=None, help="local (default), serial or ray")
    args = p.parse_args(argv)
    measured = measure(args.suite, args.executor)
    args.out.write_text(json.dumps(measured, indent=1, sort_keys=True, default=float))
    if args.compare is None:
        return 0
    diff = differences(json.loads(args.compare.read_text()), json.loads(args.out.read_text()))
    for line in diff:
        print(line)
    print(f"{len(diff)} differences against {args.compare}")
    return 1 if diff else 0


if __name__ == "__main__":
    sys.exit(main())

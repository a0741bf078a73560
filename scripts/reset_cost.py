"""What a kite's reset costs, alone and inside a long vector-env run, in process CPU time.

    python scripts/reset_cost.py [--kites 1024] [--steps 300] [--repeats 5] [--out out/reset_cost.json]

Alone: ``KiteBatch.reset_kite`` (drawing the scenario, building the flow and its turbulence, the
initial state and the path, the first observation) on kite after kite of a 64-kite vector env from
one generator, and two of its parts, the turbulence's modes (``draw_modes``) and their band table;
each the best of ``--repeats`` runs of 300 calls. In a run: ``--steps`` steps of
``gym.make_vec("TidalKite-v1", num_envs=--kites)`` with the rudder held at 0.25 (kites end and
reset on their own), the CPU time split into the compiled step kernel, the resets, and the rest
(the Python env layer), clocked around each call. Caches are cold between resets in a run, so a
reset costs more there than alone. Process CPU time leaves out the time other jobs take from a
shared machine; compare figures from one run, or before and after on the same machine.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import kite_env  # noqa: F401  (registers TidalKite-v1)
from kite_env.evaluation.report import write_measurement
from kite_env.flow.turbulence import _band_table, band_top, draw_modes

CLOCK = time.process_time
ACTION = 0.25


def best_us(call, repeats: int, calls: int = 300) -> float:
    """The best of ``repeats`` runs of ``calls`` calls, in microseconds per call."""
    call()
    best = float("inf")
    for _ in range(repeats):
        t0 = CLOCK()
        for _ in range(calls):
            call()
        best = min(best, (CLOCK() - t0) / calls)
    return 1e6 * best


def alone(repeats: int) -> dict[str, float]:
    env = gym.make_vec("TidalKite-v1", num_envs=64)
    env.reset(seed=0)
    batch, rng = env.unwrapped.batch, np.random.default_rng(1)
    kite = iter(range(10**9))
    y_hi = band_top(16.0, 12.0)                # an env-like field: L = 16 m, the kite's 12 m span
    return {"reset_kite": best_us(lambda: batch.reset_kite(next(kite) % 64, rng), repeats),
            "draw_modes": best_us(lambda: draw_modes(rng, 16.0, 12.0, 0.3), repeats),
            "band_table": best_us(lambda: _band_table(y_hi), repeats)}


def in_a_run(kites: int, steps: int) -> dict[str, float]:
    env = gym.make_vec("TidalKite-v1", num_envs=kites)
    env.reset(seed=0)
    batch = env.unwrapped.batch
    spent = {"kernel": 0.0, "resets": 0.0}
    resets = [0]

    def clocked(name, call):
        def run(*args, **kwargs):
            t0 = CLOCK()
            out = call(*args, **kwargs)
            spent[name] += CLOCK() - t0
            resets[0] += name == "resets"
            return out
        return run

    batch.reset_kite = clocked("resets", batch.reset_kite)
    batch.step = clocked("kernel", batch.step)
    action = np.full((kites, 1), ACTION, np.float32)
    t0 = CLOCK()
    for _ in tqdm(range(steps), desc=f"N = {kites}", unit="step"):
        env.step(action)
    total = CLOCK() - t0
    return {"kite_steps_per_cpu_s": steps * kites / total, "resets": resets[0],
            "us_per_reset": 1e6 * spent["resets"] / max(resets[0], 1),
            "share_kernel": spent["kernel"] / total, "share_resets": spent["resets"] / total,
            "share_rest": 1.0 - (spent["kernel"] + spent["resets"]) / total}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kites", type=int, default=1024)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", type=Path, default=Path("out/reset_cost.json"))
    args = ap.parse_args(argv)
    parts, run = alone(args.repeats), in_a_run(args.kites, args.steps)
    print("\n".join(["| alone | us CPU per call |", "|---|---|"] + [f"| {k} | {v:.0f} |" for k, v in parts.items()]))
    print(f"N = {args.kites}, {args.steps} steps: {run['kite_steps_per_cpu_s']:,.0f} kite-steps per CPU second; "
          f"{run['resets']} resets of {run['us_per_reset']:.0f} us; shares: kernel {run['share_kernel']:.2f}, "
          f"resets {run['share_resets']:.2f}, rest {run['share_rest']:.2f}")
    write_measurement(args.out, {"alone_us": parts, "run": {"kites": args.kites, "steps": args.steps, **run}}, argv)
    return 0


if __name__ == "__main__":
    sys.exit(main())

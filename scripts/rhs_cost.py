"""Cost of one compiled right-hand side (:func:`kite_env.plant.kernel.rhs`) by flow, in nanoseconds per call.

    python scripts/rhs_cost.py [--design deep_green] [--calls 200000] [--repeats 15] [--out out/rhs_cost.json]

The right-hand side is called in a compiled loop (no Python in between) at a crosswind-flight state
(the kite 50 m above the seabed, or 0.45 of the tether's reach where that is less, at 10 m/s along its
body x), its time advanced by 1 ms per call so that the flow is
evaluated afresh. Each configuration is timed in process CPU time (time sliced away to other
processes does not count) and keeps the best of ``--repeats`` interleaved runs; the machine is
shared, so ratios within one run are what count. Configurations: a steady flow, a steady turbulent
flow, and a sheared tidal turbulent flow; the difference between the steady and the turbulent rows
is the turbulence's cost per call.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from numba import njit
from tqdm import tqdm

from kite_env.evaluation.report import write_measurement
from kite_env.flow.tidal_flow import TidalFlow
from kite_env.plant.kernel import rhs
from kite_env.plant.kite_plant import KitePlant
from kite_env.plant.layout import A_SIZE, STATE_SIZE, W_RHS_SCRATCH, X_RATES, X_VELOCITY, rk4_work_size

FLOWS = {
    "steady 1.6 m/s": {"speed": 1.6, "direction_deg": 30.0},
    "steady 1.6 m/s, turbulence 8 %": {"speed": 1.6, "direction_deg": 30.0, "turbulence_intensity": 0.08,
                                        "turbulence_time_s": 10.0, "seed": 3},
    "tide, shear 1/7, turbulence 8 %": {"speed": 1.6, "amplitude": 0.5, "period_s": 44714.0,
                                         "direction_deg": 30.0, "shear_exponent": 1 / 7,
                                         "turbulence_intensity": 0.08, "turbulence_time_s": 10.0, "seed": 3},
}


# not cached: numba keys a cached kernel on its own file only, so after an edit of the package this
# loop would come back from the cache with the old right-hand side compiled into it (the package's
# guard, kite_env._numba.cache, clears the package's kernels, not the scripts')
@njit(nogil=True)
def _loop(calls, t0, x, delta, prm, surface, row, modes, site, xdot, aux, scratch):
    acc = 0.0
    for k in range(calls):
        rhs(t0 + 1e-3 * k, x, delta, prm, surface, row, modes, site, xdot, aux, False, scratch)
        acc += xdot[0]
    return acc


def configuration(design: str, flow_kwargs: dict, calls: int):
    flow = TidalFlow(water_depth_m=100.0, **flow_kwargs)
    plant = KitePlant(design, flow)
    height = min(50.0, 0.45 * plant.design.sphere_radius_m)     # within the tether's reach of every design
    x = plant.initial_state(flow.water_depth_m - height)
    x[X_VELOCITY] = 10.0
    x[X_RATES:X_RATES + 3] = [0.02, -0.01, 0.05]
    surface = plant.surface
    row, modes, site = plant.flow_arrays
    xdot = np.empty(STATE_SIZE)
    aux = np.zeros(A_SIZE)
    scratch = np.zeros(rk4_work_size(surface[0].shape[0]))[W_RHS_SCRATCH:]

    def run() -> float:
        t = time.process_time()
        _loop(calls, 1.0, x, 0.05, plant.prm, surface, row, modes, site, xdot, aux, scratch)
        return (time.process_time() - t) / calls

    run()                       # compile and warm up
    return run


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--design", default="deep_green")
    ap.add_argument("--calls", type=int, default=200_000)
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--out", type=Path, default=Path("out/rhs_cost.json"))
    args = ap.parse_args(argv)
    runs = {name: configuration(args.design, kw, args.calls) for name, kw in FLOWS.items()}
    best = dict.fromkeys(runs, float("inf"))
    for _ in tqdm(range(args.repeats), desc="timing rounds", unit="round"):
        for name, run in runs.items():
            best[name] = min(best[name], run())
    lines = [f"| flow ({args.design}) | ns per right-hand side |", "|---|---|"]
    lines += [f"| {name} | {1e9 * s:.0f} |" for name, s in best.items()]
    print("\n".join(lines))
    write_measurement(args.out, {"design": args.design, "ns_per_rhs": {k: 1e9 * v for k, v in best.items()}}, argv)
    return 0


if __name__ == "__main__":
    sys.exit(main())

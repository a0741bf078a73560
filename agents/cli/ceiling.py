"""The ceiling: the optimal periodic orbit of a design at a steady flow (docs: ceiling).

    kite-env ceiling --design deep_green --speed 1.3
    kite-env ceiling --design ncsu_fullscale --speed 1.4 --intervals 100 --out out/ceiling/ncsu_1.4

Flies the baseline at the steady, uniform flow until its figure eight repeats, cuts one cycle,
and from it solves the periodic optimal-control problem of the same plant by direct collocation
(CasADi and IPOPT, the ``[hydro]`` extra; IPOPT prints its iterations); then flies the optimum's
rudder history open loop on the compiled plant. Writes ``ceiling.json`` (the optimum's mean power,
its replay's, the baseline's, the period, the solver's status, iterations and time, the smooth
branch's margins), ``orbit.png`` (the orbit against the baseline's) and ``orbit.npz`` to ``--out``
(default ``out/ceiling/<design>_<speed>``). Exits with 1 if the optimum or its replay left the
smooth branch (a slack tether, the turbine at rated, seabed contact, outside the table).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from agents import make_agent
from kite_env.ceiling.api import ceiling, write_ceiling


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``kite-env ceiling``."""
    ap = argparse.ArgumentParser(prog="kite-env ceiling", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--design", default="deep_green")
    ap.add_argument("--speed", type=float, required=True, help="steady flow speed, m/s")
    ap.add_argument("--intervals", type=int, default=None,
                    help="collocation intervals (default: one per 0.4 s of the baseline's period)")
    ap.add_argument("--degree", type=int, default=3, help="Radau collocation degree")
    ap.add_argument("--max-iter", type=int, default=400, help="IPOPT's iteration limit")
    ap.add_argument("--quiet", action="store_true", help="no IPOPT iteration print")
    ap.add_argument("--out", type=Path, default=None)
    return ap


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if args.intervals is not None and not 4 <= args.intervals <= 2000:
        print(f"kite-env ceiling: --intervals {args.intervals} is outside the allowed range [4, 2000]", file=sys.stderr)
        return 2
    if not 1 <= args.degree <= 9:
        print(f"kite-env ceiling: --degree {args.degree} is outside the allowed range [1, 9]", file=sys.stderr)
        return 2
    print(f"flying the baseline on {args.design} at {args.speed:g} m/s until its figure eight repeats ...", flush=True)
    try:
        record = ceiling(make_agent("baseline", design=args.design), args.design, args.speed,
                         n_intervals=args.intervals, degree=args.degree, max_iter=args.max_iter,
                         print_level=0 if args.quiet else 5)
    except ImportError as exc:                 # casadi, the [hydro] extra's
        print(f"kite-env ceiling: {exc}", file=sys.stderr)
        return 2
    out = args.out or Path("out/ceiling") / f"{args.design}_{args.speed:g}"
    path = write_ceiling(record, out)
    keys = ("mean_power_w", "replay_mean_power_w", "baseline_mean_power_w", "period_s", "replay_error",
            "baseline_fraction_of_ceiling")
    print(json.dumps({**{k: record[k] for k in keys}, "solver": record["solver"]}, indent=1))
    print(f"wrote {path} and {out}/orbit.png")
    if not record["smooth_branch"]["holds"]:
        print("kite-env ceiling: the orbit or its replay left the smooth branch (slack tether, turbine at rated, "
              "seabed contact or outside the table): see smooth_branch in ceiling.json", file=sys.stderr)
        return 1
    if not record["solver"]["success"]:
        print(f"kite-env ceiling: IPOPT ended with {record['solver']['status']}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

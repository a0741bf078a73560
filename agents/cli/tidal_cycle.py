"""Fly a controller through whole tidal cycles, parked on the seabed through slack water.

    kite-env tidal-cycle --design deep_green
    kite-env tidal-cycle --design deep_green --cycles 28 --spring-neap 0.5      # a spring-neap cycle
    kite-env tidal-cycle --agent agents/pretrained/ppo_scratch --amplitude 2.0
    kite-env tidal-cycle --design deep_green --site example --site-start 86400   # a site's record

An M2 tide (``--amplitude``, ``--period``; with ``--spring-neap`` an S2 constituent of that
amplitude), flooding towards 30 deg and ebbing towards 210 deg, is flown end to end
(kite_env.evaluation.tidal): the agent flies while the tide runs,
agents.controllers.parking.SeabedParking parks the kite
on the seabed through slack water (or ``--site``: a site's record from ``--site-start`` s, e.g.
configs/sites/example), and each tide starts with a launch by the flow-dependent
initiation. The agent's power curve on the design (``--power-curve``, by default the file
scripts/power_curve.py writes, measured first if it is missing) sets the park speed (1.1 x its
cut-in speed) and predicts the energy from the time spent at each speed.

Writes under ``--out`` (default ``out/tidal_cycle/<design>_<agent>``): ``summary.json``
(``energy_kwh``, ``predicted_energy_kwh``, ``flights_ended_by_accident``, energy per cycle, time
flying, launches, events), ``cycle.npz`` (the time series) and ``cycle.png`` (flow, power, height
and energy over the cycle).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tqdm import tqdm

from agents.cli.benchmark import agent_factory, label
from agents.cli.power_curve import default_out as default_curve_path
from agents.cli.power_curve import main as measure_power_curve
from agents.controllers.parking import SeabedParking
from kite_env.evaluation.energy import PowerCurve
from kite_env.evaluation.tidal import run_tidal_cycle


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``kite-env tidal-cycle`` (the docs' command-line page is generated from it)."""
    ap = argparse.ArgumentParser(prog="kite-env tidal-cycle", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--design", default="deep_green")
    ap.add_argument("--agent", default="baseline", help="baseline, constant, random or a saved SB3 model")
    ap.add_argument("--cycles", type=float, default=1.0, help="tidal cycles (periods of M2)")
    ap.add_argument("--amplitude", type=float, default=2.2, help="M2 amplitude, m/s")
    ap.add_argument("--period", type=float, default=44714.0, help="M2 period, s")
    ap.add_argument("--spring-neap", type=float, default=0.0, metavar="S2_AMPLITUDE",
                    help="amplitude of an S2 constituent, m/s (0: none)")
    ap.add_argument("--site", default=None, help="a site (name in configs/sites/ or TOML path) instead of the tide")
    ap.add_argument("--site-start", type=float, default=None, help="s, the record's time at the start")
    ap.add_argument("--turbulence", type=float, default=0.05, help="turbulence intensity")
    ap.add_argument("--water-depth", type=float, default=None, help="m (default: the design's)")
    ap.add_argument("--power-curve", type=Path, default=None, help="power_curve.json of the agent on the design")
    ap.add_argument("--park-speed", type=float, default=None, help="m/s (default 1.1 x the curve's cut-in)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None)
    return ap


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)

    curve_path = args.power_curve or default_curve_path(args.design, args.agent) / "power_curve.json"
    if not curve_path.exists():
        print(f"{curve_path} is missing: measuring the power curve first")
        measure_power_curve(["--design", args.design, "--agent", args.agent, "--out", str(curve_path.parent)])
    curve = PowerCurve.from_json(curve_path)
    config = {"cycles": args.cycles, "seed": args.seed, "park_speed_m_s": args.park_speed,
              "site": args.site, "site_start_s": args.site_start,
              "tide": {"amplitude": args.amplitude, "period_s": args.period, "s2_amplitude": args.spring_neap,
                       "turbulence_intensity": args.turbulence, "water_depth_m": args.water_depth}}
    total_h = args.cycles * args.period / 3600.0
    with tqdm(total=round(total_h, 2), desc=f"{label(args.agent)} on {args.design} through the tide",
              unit="h", bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} h [{elapsed}<{remaining}]") as bar:
        def progress(t_s, total_s):
            bar.update(round(t_s / 3600.0, 2) - bar.n)

        cycle = run_tidal_cycle(agent_factory(args.agent), SeabedParking(args.design), args.design, config, curve,
                                progress, agent_name=label(args.agent))
    where = f"_{Path(args.site).stem}" if args.site else ""
    out = args.out or Path("out/tidal_cycle") / f"{Path(args.design).stem}_{label(args.agent)}{where}"
    cycle.save(out)
    s = cycle.summary()
    print(f"\n## {s['design']}, {s['agent']}: {s['cycles']:g} tidal cycle(s) of {s['period_s'] / 3600:.2f} h\n")
    rows = [("energy flown", f"{s['energy_kwh']:.0f} kWh (flood {s['flood_energy_kwh']:.0f}, ebb "
                             f"{s['ebb_energy_kwh']:.0f})"),
            ("power-curve prediction", f"{s['predicted_energy_kwh']:.0f} kWh (flown / predicted "
                                       f"{s['energy_over_predicted']:.3f})"),
            ("energy per cycle", ", ".join(f"{e:.0f}" for e in s["energy_per_cycle_kwh"]) + " kWh"),
            ("mean power, capacity factor", f"{s['mean_power_w'] / 1e3:.0f} kW, {s['capacity_factor']:.3f}"),
            ("time flying / parked / on the seabed (h)",
             " / ".join(f"{s[k] / 3600:.2f}" for k in ("time_flying_s", "time_parked_s", "time_on_seabed_s"))),
            ("launches, parks", f"{s['launches']}, {s['parks']} (park below {s['park_speed_m_s']:.2f} m/s, launch at "
                                f"{s['launch_speed_m_s']:.2f} m/s)"),
            ("flights ended by accident", f"{s['flights_ended_by_accident']} (parks: {s['parks_ended_by_accident']})"),
            ("deepest into the seabed", f"{s['deepest_into_seabed_m'] * 100:.1f} cm"),
            ("peak tension", f"{s['peak_tension_n'] / 1e3:.0f} kN")]
    print("| | |\n|---|---|\n" + "\n".join(f"| {a} | {b} |" for a, b in rows))
    for e in s["events"]:
        if e["kind"] != "touchdown":
            print(f"  {e['t'] / 3600:6.2f} h  {e['kind']}: {e['message']}")
    print(f"wrote {out}/ (summary.json, cycle.npz, cycle.png)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

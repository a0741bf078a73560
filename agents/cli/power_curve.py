"""Measure a controller's power curve on a design, and its annual energy at a site.

    kite-env power-curve --design deep_green --agent baseline
    kite-env power-curve --design ncsu_fullscale --agent agents/pretrained/ppo_scratch --executor ray
    kite-env power-curve --speeds 0.5 1.0 1.5 2.0 --seeds 0 --directions 30 --duration 120

At each flow speed the agent flies one episode per seed and direction (kite_env.evaluation.energy.power_curve,
run by the executor: local processes by default, ``ray`` for a Ray cluster, ``serial``). Prints the
curve, the cut-in and rated speeds and the annual energy at ``--site`` (a site in configs/sites/ or
a site TOML; ``none`` to skip), and writes under ``--out`` (default
``out/power_curve/<design>_<agent>``): ``power_curve.json`` (read back by ``PowerCurve.from_json``
and scripts/tidal_cycle.py), ``power_curve.csv``, ``power_curve.png`` (the curve with its spread,
the rated line and Loyd's limit) and ``annual_energy.json`` (with its assumptions).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from tqdm import tqdm

from agents.cli.benchmark import agent_factory, label
from kite_env.evaluation.energy import DEFAULT_SPEEDS_M_S, annual_energy, power_curve
from kite_env.flow.site import load_site


def default_out(design: str, agent: str) -> Path:
    return Path("out/power_curve") / f"{Path(design).stem}_{label(agent)}"


def speed_text(v: float | None) -> str:
    return "none" if v is None else f"{v:.2f} m/s"


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``kite-env power-curve`` (the docs' command-line page is generated from it)."""
    ap = argparse.ArgumentParser(prog="kite-env power-curve", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--design", default="deep_green")
    ap.add_argument("--agent", default="baseline", help="baseline, constant, random or a saved SB3 model")
    ap.add_argument("--speeds", type=float, nargs="+", default=None, help="flow speeds, m/s (default 0.3:2.5:0.1)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--directions", type=float, nargs="+", default=[30.0, 120.0, 210.0, 300.0], help="deg")
    ap.add_argument("--duration", type=float, default=300.0, help="episode length, s")
    ap.add_argument("--settle", type=float, default=60.0, help="launch left out of each episode's mean, s")
    ap.add_argument("--turbulence", type=float, default=0.05, help="turbulence intensity")
    ap.add_argument("--shear", type=float, default=0.0, help="power-law shear exponent")
    ap.add_argument("--executor", default="local", choices=("local", "serial", "ray"))
    ap.add_argument("--site", default="example", help="site for the annual energy, or 'none'")
    ap.add_argument("--out", type=Path, default=None)
    return ap


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)

    n = len(args.speeds or DEFAULT_SPEEDS_M_S) * len(args.seeds) * len(args.directions)
    with tqdm(total=n, desc=f"power curve of {label(args.agent)} on {args.design}", unit="episode") as bar:
        curve = power_curve(agent_factory(args.agent), args.design, args.speeds, args.seeds, args.directions,
                            args.duration, args.settle, args.turbulence, shear_exponent=args.shear,
                            executor=args.executor, progress=lambda i: bar.update(1), agent_name=label(args.agent))
    out = args.out or default_out(args.design, args.agent)
    out.mkdir(parents=True, exist_ok=True)
    curve.to_json(out / "power_curve.json")
    curve.to_csv(out / "power_curve.csv")
    curve.plot(out / "power_curve.png")
    print(f"\n## power curve of {curve.agent} on {curve.design}\n")
    print(curve.table())
    print(f"\ncut-in speed {speed_text(curve.cut_in_m_s)}, rated speed {speed_text(curve.rated_m_s)} "
          f"({curve.conditions['rated_fraction']:.0%} of {curve.rated_power_w / 1e3:.0f} kW)")
    if curve.rated_m_s is not None:
        above = [b["mean_power_w"] / curve.rated_power_w for b in curve.bins if b["speed_m_s"] >= curve.rated_m_s]
        print(f"above the rated speed the mean power stays between {min(above):.1%} and {max(above):.1%} of rated")
    if args.site != "none":
        site = load_site(args.site)
        aep = annual_energy(curve, site)
        (out / "annual_energy.json").write_text(json.dumps(aep, indent=1) + "\n")
        print(f"annual energy at {site.name}: {aep['annual_energy_mwh']:.0f} MWh (capacity factor "
              f"{aep['capacity_factor']:.3f}, flow at {aep['operating_height_m']:.0f} m above the seabed, above cut-in "
              f"{aep['time_above_cut_in']:.0%} of the time; assumptions in annual_energy.json)")
    print(f"wrote {out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())

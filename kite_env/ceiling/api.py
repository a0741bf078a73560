"""The ceiling of one design at one steady flow, end to end (:doc:`/ceiling`): the baseline's
orbit, the optimum from it, its open-loop replay on the compiled plant, ``ceiling.json`` and the
figures."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from kite_env.ceiling import require_casadi
from kite_env.ceiling.baseline_orbit import BaselineOrbit, fly_baseline_orbit
from kite_env.ceiling.collocation import limits_of, solve_orbit
from kite_env.ceiling.plots import orbit_figure
from kite_env.ceiling.replay import replay
from kite_env.design.kite_design import KiteDesign, load_design
from kite_env.envs.batch import depth_limits
from kite_env.envs.config import default_config
from kite_env.flow.tidal_flow import TidalFlow
from kite_env.plant.kite_plant import KitePlant
from kite_env.plant.layout import P_GENERATOR_EFFICIENCY, P_RATED_POWER, STATE_SIZE

REPLAY_SAMPLES = 4            # actuated steps per collocation interval in the replay


def plant_at(design: KiteDesign, speed_m_s: float, water_depth_m: float) -> tuple[KitePlant, tuple]:
    """The compiled plant in the steady, uniform flow the orbit is flown in, and that flow in NED."""
    flow = TidalFlow(speed=speed_m_s, direction_deg=0.0, water_depth_m=water_depth_m)
    return KitePlant(design, flow), (float(speed_m_s), 0.0, 0.0)


def ceiling(agent, design: str | KiteDesign, speed_m_s: float, n_intervals: int | None = None, degree: int = 3,
            max_iter: int = 400, print_level: int = 5, baseline: BaselineOrbit | None = None) -> dict:
    """Solve and replay the ceiling of ``design`` at a steady flow of ``speed_m_s``, starting from
    the orbit ``agent`` flies there (the baseline: ``agents.make_agent("baseline", design=...)``),
    or from ``baseline`` if given. ``n_intervals`` defaults to one interval per 0.4 s of the
    baseline's period. Returns the record of ``ceiling.json`` with the arrays for the figures
    under ``"series"``."""
    require_casadi()
    kite = design if isinstance(design, KiteDesign) else load_design(design)
    if not (math.isfinite(speed_m_s) and 0.2 <= speed_m_s <= 5.0):
        raise ValueError(f"speed_m_s: {speed_m_s} is outside the allowed range [0.2, 5] m/s")
    orbit = baseline if baseline is not None else fly_baseline_orbit(agent, kite, speed_m_s)
    plant, flow_ned = plant_at(kite, speed_m_s, orbit.water_depth_m)
    surface_m, seabed_m, _ = depth_limits(kite, default_config()["limits"])
    limits = limits_of(plant, seabed_m, surface_m)
    n = n_intervals or max(20, int(round(orbit.period_s / 0.4)))
    opt = solve_orbit(plant, flow_ned, orbit, limits, n_intervals=n, degree=degree, max_iter=max_iter,
                      print_level=print_level)
    flown = replay(plant, opt.x[0, :STATE_SIZE], opt.x[0, STATE_SIZE], opt.u, opt.period_s, REPLAY_SAMPLES)
    rated_shaft = float(plant.prm[P_RATED_POWER]) / float(plant.prm[P_GENERATOR_EFFICIENCY])
    margins = opt.points["least_margin"]
    closing = np.concatenate([flown["x"][-1, :9] - opt.x[0, :9]])
    record = {
        "design": kite.name, "flow_speed_m_s": float(speed_m_s), "water_depth_m": orbit.water_depth_m,
        "mean_power_w": opt.mean_power_w, "replay_mean_power_w": flown["mean_power_w"],
        "baseline_mean_power_w": orbit.mean_power_w, "period_s": opt.period_s,
        "baseline_period_s": orbit.period_s, "baseline_fraction_of_ceiling": orbit.mean_power_w / opt.mean_power_w,
        "replay_error": flown["mean_power_w"] / opt.mean_power_w - 1.0,
        "solver": opt.solver,
        "limits": vars(limits),
        "smooth_branch": {
            "least_margin_at_collocation_points": margins,
            "on_branch": opt.points["feasible"],
            "replay_least_tension_n": float(flown["tension_n"].min()),
            "replay_peak_shaft_power_over_rated": float(flown["shaft_power_w"].max() / rated_shaft),
            "replay_peak_contact_normal_n": float(flown["contact_normal_n"].max()),
            "replay_envelope_exceeded_fraction": float(np.mean(flown["hydro_envelope_exceeded"])),
            "replay_least_height_m": float(flown["height_m"].min()),
        },
        "replay_closing_gap": {"velocity_m_s": float(np.linalg.norm(closing[:3])),
                               "position_m": float(np.linalg.norm(closing[3:6])),
                               "rates_rad_s": float(np.linalg.norm(closing[6:9]))},
        "baseline_closing_gap": orbit.gap,
        "peak_tension_n": float(np.max(opt.points["tension_n"])),
        "baseline_peak_tension_n": float(np.max(orbit.tension_n)),
    }
    sb = record["smooth_branch"]
    # the optimum and its replay on the smooth branch: what makes the CasADi model the compiled plant
    sb["holds"] = bool(sb["on_branch"] and sb["replay_least_tension_n"] > 0.0
                       and sb["replay_peak_shaft_power_over_rated"] < 1.0 and sb["replay_peak_contact_normal_n"] == 0.0
                       and sb["replay_envelope_exceeded_fraction"] == 0.0)
    record["series"] = {"optimum": opt, "replay": flown, "baseline": orbit}
    return record


def write_ceiling(record: dict, out: str | Path) -> Path:
    """``ceiling.json`` and the figures (``orbit.png``) of a :func:`ceiling` record into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    data = {k: v for k, v in record.items() if k != "series"}
    (out / "ceiling.json").write_text(json.dumps(data, indent=1) + "\n")
    s = record["series"]
    fig = orbit_figure(s["optimum"], s["replay"], s["baseline"], record)
    fig.savefig(out / "orbit.png", dpi=110)
    opt = s["optimum"]
    np.savez(out / "orbit.npz", x=opt.x, u=opt.u, period_s=opt.period_s, t_points=opt.points["t"],
             power_points_w=opt.points["power_w"])
    return out / "ceiling.json"

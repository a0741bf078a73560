"""The baseline's periodic orbit at a steady flow: the ceiling's starting point and its yardstick
(:doc:`/ceiling`).

The baseline (:doc:`/baseline`) flies ``TidalKite-v1`` at a uniform, steady flow (no turbulence,
no shear) in the power curve's water depth and start height
(:func:`kite_env.evaluation.energy.default_conditions`) until its figure eight repeats; the last
full cycle, from one crossing of the flow's plane rightwards (azimuth from negative to positive)
to the next, is the orbit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kite_env.design.kite_design import KiteDesign, load_design
from kite_env.evaluation.benchmark import run_episode
from kite_env.evaluation.energy import default_conditions

FLOW_DIRECTION_DEG = 0.0      # towards north: the crosswind axis is east (NED y)


@dataclass
class BaselineOrbit:
    """One cycle of the baseline's flight: ``t (n,)`` from 0, states ``x (n, 13)``, the rudder
    ``rudder_rad (n,)`` and its command ``rudder_cmd_rad (n,)`` (held over each control period
    ``dt``), electrical power and tension (n,); ``gap`` the state's change over the cycle (how
    periodic it is) and ``cycles`` the full cycles flown before it."""

    design: str
    flow_speed_m_s: float
    water_depth_m: float
    dt: float
    t: np.ndarray
    x: np.ndarray
    rudder_rad: np.ndarray
    rudder_cmd_rad: np.ndarray
    power_w: np.ndarray
    tension_n: np.ndarray
    gap: dict
    cycles: int

    @property
    def period_s(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def mean_power_w(self) -> float:
        """The mean electrical power over the cycle (trapezoid over its samples)."""
        return float(np.trapezoid(self.power_w, self.t) / self.period_s)


def scenario(design: KiteDesign, speed_m_s: float, duration_s: float) -> dict:
    """The benchmark scenario of a steady, uniform flow at the power curve's conditions."""
    water, start_depth = default_conditions(design)
    return {"name": f"{design.name}_steady_{speed_m_s:g}", "design": design.name, "depth": start_depth,
            "duration_s": duration_s, "seed": 0,
            "flow": {"speed": speed_m_s, "direction_deg": FLOW_DIRECTION_DEG, "turbulence_intensity": 0.0,
                     "shear_exponent": 0.0, "water_depth_m": water, "amplitude": 0.0}}


def fly_baseline_orbit(agent, design: str | KiteDesign, speed_m_s: float, duration_s: float = 400.0) -> BaselineOrbit:
    """Fly ``agent`` (the baseline with its design's config: ``agents.make_agent("baseline",
    design=...)``) for ``duration_s`` and cut its last full cycle; a ``ValueError`` if the flight
    ends early or makes fewer than three cycles."""
    kite = design if isinstance(design, KiteDesign) else load_design(design)
    result = run_episode(agent, scenario(kite, speed_m_s, duration_s), keep_trajectory=True)
    tr = result["trajectory"]
    traj = tr["plant"]
    if result.get("terminated"):
        raise ValueError(f"speed_m_s: the baseline's flight of {kite.name} at {speed_m_s} m/s ended early "
                         f"({result.get('termination_reason')}); no periodic orbit to start from")
    east = traj.x[:, 4]
    rightwards = np.flatnonzero((east[:-1] < 0.0) & (east[1:] >= 0.0)) + 1
    if rightwards.size < 4:
        raise ValueError(f"duration_s: {duration_s} s gave {rightwards.size} rightward crossings of the flow's "
                         "plane; at least 4 are needed (three cycles, the last one cut)")
    k0, k1 = int(rightwards[-2]), int(rightwards[-1])
    x = traj.x[k0:k1 + 1]
    gap = {"position_m": float(np.linalg.norm(x[-1, 3:6] - x[0, 3:6])),
           "velocity_m_s": float(np.linalg.norm(x[-1, 0:3] - x[0, 0:3])),
           "rates_rad_s": float(np.linalg.norm(x[-1, 6:9] - x[0, 6:9]))}
    loads = traj.loads
    return BaselineOrbit(kite.name, float(speed_m_s), float(traj.water_depth_m), float(traj.t[1] - traj.t[0]),
                         traj.t[k0:k1 + 1] - traj.t[k0], x.copy(), traj.rudder[k0:k1 + 1].copy(),
                         traj.rudder_cmd[k0:k1 + 1].copy(), loads["power_w"][k0:k1 + 1].copy(),
                         loads["tension_n"][k0:k1 + 1].copy(), gap, int(rightwards.size - 1))

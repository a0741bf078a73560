"""The benchmark's metrics (:doc:`/benchmark`): of one recorded episode, and their aggregate over a
suite. What each one means is in :mod:`kite_env.evaluation.benchmark`'s docstring."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from kite_env.design.trim import glide_figures, loyd_power_w
from kite_env.envs.figure_eight import FigureEight
from kite_env.flow.tidal_flow import TidalFlow, mean_flow_t
from kite_env.plant.simulation import Trajectory

SWING_RAD = math.radians(150.0)     # a turn of the course must exceed this to count as a lobe


def count_cycles(course_rad: np.ndarray, swing_rad: float = SWING_RAD) -> int:
    """Complete figure-eight cycles in a course history.

    A figure eight turns one way round one lobe and the other way round the other, so its
    unwrapped course swings back and forth (by about 270 deg per lobe for a lemniscate). A swing
    ends where the course reverses and then moves back by at least ``swing_rad``; two swings make
    a cycle, and the last swing counts once it has gone ``swing_rad`` past its start. A circle
    (always the same way round) makes no cycle.
    """
    u = np.unwrap(np.asarray(course_rad, dtype=float))
    if u.size < 2:
        return 0
    reversals = 0
    trend = 0
    hi = lo = ext = u[0]
    for v in u[1:]:
        if trend == 0:
            hi, lo = max(hi, v), min(lo, v)
            if v - lo > swing_rad:
                trend, ext = 1, v
            elif hi - v > swing_rad:
                trend, ext = -1, v
        elif trend == 1:
            if v > ext:
                ext = v
            elif ext - v > swing_rad:
                reversals, trend, ext = reversals + 1, -1, v
        else:
            if v < ext:
                ext = v
            elif v - ext > swing_rad:
                reversals, trend, ext = reversals + 1, 1, v
    return (reversals + 1) // 2 if trend != 0 else 0


def path_error_deg(azimuth: np.ndarray, elevation: np.ndarray, path: FigureEight, samples: int = 3600) -> np.ndarray:
    """Great-circle distance (deg) from each sample to the nearest of ``samples`` points of the path
    (resolution: half their spacing, under 0.03 deg for a 60 x 24 deg figure eight)."""
    p = path.points(samples)
    sp, cp = np.sin(p[:, 1]), np.cos(p[:, 1])
    az, el = np.asarray(azimuth, dtype=float), np.asarray(elevation, dtype=float)
    out = np.empty(az.shape)
    for i in range(0, az.size, 256):
        lam, phi = az[i:i + 256, None], el[i:i + 256, None]
        c = np.sin(phi) * sp + np.cos(phi) * cp * np.cos(lam - p[None, :, 0])
        out[i:i + 256] = np.arccos(np.clip(c, -1.0, 1.0)).min(axis=1)
    return np.degrees(out)


def trajectory_record(traj: Trajectory, flow: TidalFlow) -> dict[str, np.ndarray]:
    """The record :func:`episode_metrics` takes, of a plant :class:`Trajectory` in ``flow`` (the
    mean flow speed at the kite from the flow itself; no rewards)."""
    sphere = traj.sphere
    loads = traj.loads
    row, _, sv, st, sh = flow.arrays()
    speed = np.array([mean_flow_t(float(t), float(z), row, sv, st, sh)[6] for t, z in zip(traj.t, traj.x[:, 5],
                                                                                          strict=True)])
    return {"t_s": traj.t, "azimuth": sphere["azimuth"], "elevation": sphere["elevation"], "course": sphere["course"],
            "power_w": loads["power_w"], "tension_n": loads["tension_n"], "rudder_rad": traj.rudder,
            "depth_m": loads["depth_m"], "flow_speed_m_s": speed, "reward": np.zeros(len(traj.t)),
            "envelope": loads["hydro_envelope_exceeded"].astype(float)}


def episode_metrics(rec: dict[str, np.ndarray], design, path: FigureEight, dt: float, water_depth_m: float,
                    terminated: bool, truncated: bool, reason: str) -> dict[str, Any]:
    """The metrics of a recorded episode (:mod:`kite_env.evaluation.benchmark`): ``rec`` holds per-sample
    ``t_s``, ``azimuth``, ``elevation``, ``course`` (rad), ``power_w``, ``tension_n``, ``rudder_rad``,
    ``depth_m``, ``flow_speed_m_s``, ``reward`` and ``envelope`` (1 where the response surface was
    clamped); sample 0 is the reset."""
    steps = len(rec["t_s"]) - 1
    flown = slice(1, None)
    power = rec["power_w"][flown]
    mean_power = float(np.mean(power)) if steps else 0.0
    v_cube = float(np.mean(rec["flow_speed_m_s"][flown] ** 3)) ** (1.0 / 3.0) if steps else 0.0
    loyd = float(loyd_power_w(design, v_cube, glide_figures(design)))
    errors = path_error_deg(rec["azimuth"][flown], rec["elevation"][flown], path)
    return {
        "design": design.name,
        "flow_speed_m_s": v_cube,
        "duration_s": float(rec["t_s"][-1]),
        "mean_power_w": mean_power,
        "energy_kwh": float(np.sum(power) * dt / 3.6e6),
        "loyd_power_w": loyd,
        "loyd_efficiency": mean_power / loyd if loyd > 0 else 0.0,
        "cycles": count_cycles(rec["course"]),
        "path_error_rms_deg": float(np.sqrt(np.mean(errors**2))) if steps else 0.0,
        "peak_tension_n": float(rec["tension_n"].max()),
        "breaking_load_n": design.tether.breaking_load_n,
        "rudder_travel_rad": float(np.sum(np.abs(np.diff(rec["rudder_rad"])))),
        "min_depth_m": float(rec["depth_m"].min()),
        "max_depth_m": float(rec["depth_m"].max()),
        "water_depth_m": float(water_depth_m),
        "envelope_exceeded_fraction": float(np.mean(rec["envelope"][flown])) if steps else 0.0,
        "return": float(np.sum(rec["reward"])),
        "terminated": bool(terminated),
        "truncated": bool(truncated),
        "termination_reason": reason,
    }


AGGREGATE = ("mean_power_w", "loyd_efficiency", "cycles", "path_error_rms_deg", "peak_tension_n",
             "rudder_travel_rad", "envelope_exceeded_fraction")


def aggregate(results: list[dict]) -> dict[str, Any]:
    """Means over the scenarios, the termination rate and the reasons."""
    out: dict[str, Any] = {k: float(np.mean([r[k] for r in results])) for k in AGGREGATE}
    out["peak_tension_max_n"] = float(max(r["peak_tension_n"] for r in results))
    out["min_cycles"] = int(min(r["cycles"] for r in results))
    out["termination_rate"] = float(np.mean([r["terminated"] for r in results]))
    reasons: dict[str, int] = {}
    for r in results:
        if r["terminated"]:
            reasons[r["termination_reason"]] = reasons.get(r["termination_reason"], 0) + 1
    out["termination_reasons"] = reasons
    out["scenarios"] = len(results)
    return out

"""Closed-loop simulation of a plant with any controller, and its recorded trajectory.

A controller here is any callable ``(t, x, loads) -> rudder command (rad)``; the command goes
through the design's rudder actuator. What the simulation cannot hide is recorded as an event
of the trajectory (and stops the run if listed in ``stop_on``): a non-finite state, the kite
leaving the water through the seabed (its mass centre below it) or the surface, the tether over
its breaking load; and, as information, the kite touching the seabed (``seabed_contact``, with
the plant's contact force on).
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from kite_env.frames import quaternion_to_euler, rotation_t, sphere_coordinates_t, sphere_rates_t
from kite_env.plant.kernel import rhs
from kite_env.plant.kite_plant import KitePlant, check_rudder, check_state, loads_dict
from kite_env.plant.layout import (
    A_ALPHA,
    A_APPARENT_SPEED,
    A_BETA,
    A_CONTACT_NORMAL,
    A_DYNAMIC_PRESSURE,
    A_ELECTRICAL_POWER,
    A_ENVELOPE_CLAMPED,
    A_HUB_AXIAL_SPEED,
    A_HUB_SPEED,
    A_RUDDER_INPUT,
    A_SHAFT_POWER,
    A_SIZE,
    A_TENSION,
    A_TETHER_LENGTH,
    A_TETHER_RATE,
    A_TURBINE_THRUST,
    LOAD_SOURCES,
    LOADS,
    STATE,
    STATE_SIZE,
    W_RHS_SCRATCH,
    rk4_work_size,
)

EVENTS = ("non_finite", "seabed", "surface", "tether_over_breaking_load", "seabed_contact")
SCALAR_LOADS = {
    "tension_n": A_TENSION, "tether_length_m": A_TETHER_LENGTH, "tether_rate_m_s": A_TETHER_RATE,
    "alpha": A_ALPHA, "beta": A_BETA, "speed": A_APPARENT_SPEED, "qbar_pa": A_DYNAMIC_PRESSURE,
    "power_w": A_ELECTRICAL_POWER, "shaft_power_w": A_SHAFT_POWER, "hub_speed_m_s": A_HUB_SPEED,
    "hub_axial_speed_m_s": A_HUB_AXIAL_SPEED,
    "thrust_n": A_TURBINE_THRUST,
    "hydro_envelope_exceeded": A_ENVELOPE_CLAMPED, "rudder_input": A_RUDDER_INPUT,
    "contact_normal_n": A_CONTACT_NORMAL,
}


@dataclass
class Trajectory:
    """Time series of a simulation: ``t (n,)``, ``x (n, STATE_SIZE)``, rudder and its command (rad), and
    the loads (``aux (n, A_SIZE)`` in the core's layout, exposed by name via :attr:`loads`)."""

    t: np.ndarray
    x: np.ndarray
    rudder: np.ndarray
    rudder_cmd: np.ndarray
    aux: np.ndarray
    water_depth_m: float
    flow_direction_rad: float
    events: list = field(default_factory=list)
    meta: dict = field(default_factory=dict)

    @property
    def loads(self) -> dict[str, np.ndarray]:
        out = {name: self.aux[:, k].copy() for name, k in SCALAR_LOADS.items()}
        out["hydro_envelope_exceeded"] = out["hydro_envelope_exceeded"] != 0.0
        out["flow_ned"] = self.aux[:, LOADS.slice("flow")].copy()
        out["depth_m"] = self.x[:, 5] + self.water_depth_m
        out["height_m"] = -self.x[:, 5]
        for name, k in LOAD_SOURCES.items():
            out[f"{name}_force_n"] = self.aux[:, k:k + 3].copy()
            out[f"{name}_moment_nm"] = self.aux[:, k + 3:k + 6].copy()
        return out

    @property
    def euler(self) -> np.ndarray:
        """zyx Euler angles (roll, pitch, yaw), rad, shape (n, 3)."""
        return np.array([quaternion_to_euler(q) for q in self.x[:, STATE.slice("quaternion")]])

    @property
    def sphere(self) -> dict[str, np.ndarray]:
        """Azimuth, elevation, radius, their rates and the course, relative to the flow direction."""
        fc, fs = math.cos(self.flow_direction_rad), math.sin(self.flow_direction_rad)
        rows = []
        for x in self.x:
            r = rotation_t(*x[STATE.slice("quaternion")])
            v = (r[0] * x[0] + r[1] * x[1] + r[2] * x[2], r[3] * x[0] + r[4] * x[1] + r[5] * x[2],
                 r[6] * x[0] + r[7] * x[1] + r[8] * x[2])
            rows.append(sphere_coordinates_t(x[3], x[4], x[5], fc, fs) + sphere_rates_t(x[3], x[4], x[5], *v, fc, fs))
        a = np.array(rows)
        return {"azimuth": a[:, 0], "elevation": a[:, 1], "radius": a[:, 2], "azimuth_rate": a[:, 3],
                "elevation_rate": a[:, 4], "course": a[:, 5]}

    def event(self, kind: str) -> dict | None:
        return next((e for e in self.events if e["kind"] == kind), None)

    def save_npz(self, path: str | Path) -> None:
        np.savez_compressed(path, t=self.t, x=self.x, rudder=self.rudder, rudder_cmd=self.rudder_cmd, aux=self.aux,
                            water_depth_m=self.water_depth_m, flow_direction_rad=self.flow_direction_rad,
                            events=json.dumps(self.events), meta=json.dumps(self.meta))

    @classmethod
    def load_npz(cls, path: str | Path) -> Trajectory:
        d = np.load(path)
        return cls(d["t"], d["x"], d["rudder"], d["rudder_cmd"], d["aux"], float(d["water_depth_m"]),
                   float(d["flow_direction_rad"]), json.loads(str(d["events"])), json.loads(str(d["meta"])))

    def save_csv(self, path: str | Path) -> None:
        """One row per sample: time, state, rudder, the scalar loads and the flow (SI units, rad)."""
        loads = self.loads
        names = (["t_s"]
                 + [f"{n}" for n in ("u", "v", "w", "x", "y", "z", "p", "q", "r", "eta", "eps1", "eps2", "eps3")]
                 + ["rudder_rad", "rudder_cmd_rad"] + list(SCALAR_LOADS) + ["depth_m", "flow_n", "flow_e", "flow_d"])
        cols = ([self.t] + [self.x[:, i] for i in range(STATE_SIZE)] + [self.rudder, self.rudder_cmd]
                + [loads[n].astype(float) for n in SCALAR_LOADS] + [loads["depth_m"]]
                + [loads["flow_ned"][:, i] for i in range(3)])
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(names)
            w.writerows(np.column_stack(cols).tolist())


def simulate(plant: KitePlant, x0, controller: Callable, duration_s: float, dt: float = 0.1,
             rudder0_rad: float = 0.0, stop_on=("seabed", "surface"), progress=None) -> Trajectory:
    """Fly ``plant`` from ``x0`` for ``duration_s`` with ``controller(t, x, loads) -> rudder_cmd``.

    Each control period ``dt`` the controller sees the state and the loads, its command drives the
    actuator, and the plant advances by fixed-step RK4. Events (``EVENTS``) are recorded with the
    time of their first occurrence and a count; a non-finite state and those in ``stop_on`` end
    the run.
    """
    unknown = set(stop_on) - set(EVENTS)
    if unknown:
        raise ValueError(f"stop_on: unknown events {sorted(unknown)}; allowed: {list(EVENTS)}")
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"duration_s: must be in (0, inf), got {duration_s!r}")
    if not (math.isfinite(dt) and 0 < dt <= duration_s):
        raise ValueError(f"dt: must be in (0, duration_s], got {dt!r}")
    x = check_state(x0, "x0")
    n = int(round(duration_s / dt))
    ts = np.zeros(n + 1)
    xs = np.zeros((n + 1, STATE_SIZE))
    rud = np.zeros(n + 1)
    cmds = np.zeros(n + 1)
    aux = np.zeros((n + 1, A_SIZE))
    water = plant.flow.water_depth_m
    breaking = plant.design.tether.breaking_load_n
    counts: dict[str, int] = {}
    events: list[dict] = []
    scratch = np.zeros(rk4_work_size(plant.surface[0].shape[0]))
    xdot = np.empty(STATE_SIZE)
    delta = check_rudder(rudder0_rad, "rudder0_rad")
    last = n

    def record(k, t):
        rhs(t, xs[k], rud[k], plant.prm, plant.surface, *plant.flow_arrays, xdot, aux[k], True,
            scratch[W_RHS_SCRATCH:])

    def check(k, t) -> bool:
        found = []
        if not np.all(np.isfinite(xs[k])):
            found.append(("non_finite", "the state is not finite"))
        else:
            if xs[k, 5] > 0.0:
                found.append(("seabed", f"the kite is {xs[k, 5]:.2f} m below the seabed"))
            if xs[k, 5] + water < 0.0:
                found.append(("surface", f"the kite is {-(xs[k, 5] + water):.2f} m above the surface"))
            if aux[k, A_CONTACT_NORMAL] > 0.0:
                found.append(("seabed_contact", f"the kite touches the seabed (normal force "
                                                f"{aux[k, A_CONTACT_NORMAL] / 1e3:.2f} kN)"))
            if aux[k, A_TENSION] > breaking:
                found.append(("tether_over_breaking_load",
                              f"tension {aux[k, A_TENSION] / 1e3:.0f} kN over the breaking load "
                              f"{breaking / 1e3:.0f} kN"))
        stop = False
        for kind, msg in found:
            counts[kind] = counts.get(kind, 0) + 1
            if counts[kind] == 1:
                events.append({"t": float(t), "kind": kind, "message": msg})
            stop = stop or kind in stop_on or kind == "non_finite"
        return stop

    xs[0] = x
    rud[0] = delta
    record(0, 0.0)
    for k in range(n):
        t = k * dt
        loads = loads_dict(aux[k], xs[k], water)
        cmd = float(controller(t, xs[k].copy(), loads))
        if not math.isfinite(cmd):
            raise ValueError(f"controller: returned a non-finite rudder command {cmd!r} at t = {t:.2f} s")
        cmds[k] = cmd
        # the loads at xs[k] give the apparent speed that sets the substeps, as in the env's step
        x, delta = plant.actuated_step(t, xs[k], delta, cmd, dt, aux[k, A_APPARENT_SPEED])
        ts[k + 1] = t + dt
        xs[k + 1] = x
        rud[k + 1] = delta
        if np.all(np.isfinite(x)):
            record(k + 1, t + dt)
        if progress is not None:
            progress(k + 1, n)
        if check(k + 1, t + dt):
            last = k + 1
            break
    cmds[last] = cmds[last - 1] if last > 0 else 0.0
    for e in events:
        e["count"] = counts[e["kind"]]
    return Trajectory(ts[:last + 1], xs[:last + 1], rud[:last + 1], cmds[:last + 1], aux[:last + 1], water,
                      plant.flow.mean_direction_rad(0.0), events,
                      {"design": plant.design.name, "flow": repr(plant.flow), "dt": dt, "forces": list(plant.forces)})

"""The optimum's rudder history flown open loop on the compiled plant (:doc:`/ceiling`).

From the optimum's state at ``t = 0`` (its rudder angle included) each interval's command is held
for the interval's length by :meth:`kite_env.plant.kite_plant.KitePlant.actuated_step` (the kernel's RK4
substeps, the actuator's lag and limits, sample and hold per substep), ``substeps`` steps to an
interval so the power is sampled finely; no feedback. The mean electrical power is the trapezoid
of the samples over the period.
"""

from __future__ import annotations

import numpy as np

from kite_env.plant.layout import STATE_SIZE


def replay(plant, x0, rudder0_rad: float, commands_rad, period_s: float, samples_per_interval: int = 4) -> dict:
    """Fly ``commands_rad`` (one per equal interval of ``period_s``) from ``x0`` with the rudder at
    ``rudder0_rad``; returns times, states, rudder, power, tension, height, contact normal force,
    whether the surface's envelope was left, and the mean power (W)."""
    cmds = np.asarray(commands_rad, dtype=float)
    n = cmds.size * samples_per_interval
    dt = period_s / n
    t = np.arange(n + 1) * dt
    xs = np.zeros((n + 1, STATE_SIZE))
    rudder = np.zeros(n + 1)
    x = np.array(x0, dtype=float)
    d = float(rudder0_rad)
    keys = ("power_w", "tension_n", "contact_normal_n", "hydro_envelope_exceeded", "shaft_power_w")
    rec = {k: np.zeros(n + 1) for k in keys}

    def sample(k):
        xs[k], rudder[k] = x, d
        loads = plant.loads(t[k], x, d)
        for key in keys:
            rec[key][k] = float(loads[key])

    sample(0)
    for k in range(n):
        x, d = plant.actuated_step(t[k], x, d, float(cmds[k // samples_per_interval]), dt)
        sample(k + 1)
    return {"t": t, "x": xs, "rudder_rad": rudder, **rec, "height_m": -xs[:, 5],
            "mean_power_w": float(np.trapezoid(rec["power_w"], t) / period_s)}

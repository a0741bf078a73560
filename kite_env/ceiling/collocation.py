"""The optimal periodic orbit by direct collocation (:doc:`/ceiling`).

The orbit is split into ``N`` equal intervals of the free period ``T``; on each the plant's 13
states are a polynomial of degree ``d`` through Radau points, and the rudder command ``u`` is
constant over it (what the compiled plant's actuated step holds over a control period). The
dynamics hold at the collocation points: the plant's right-hand side
(:mod:`kite_env.ceiling.casadi_model`), and for the rudder angle ``delta`` (a state too) the
actuator's first-order lag ``delta_dot = (u - delta) / tau`` in its exact solution under the held
command, ``delta = u + (delta_k - u) exp(-(t - t_k) / tau)`` (a polynomial would miss the lag's
fast start, 0.08 s against intervals of 0.4 s); its rate ``|delta_dot| <= rate_max`` (largest
at the interval's start) and deflections ``|delta|, |u| <= delta_max`` are constraints.

The orbit closes: the state at ``T`` equals the one at 0 (the quaternion's vector part and a unit
quaternion at 0: its norm is conserved, so closing all four would repeat a constraint), and its
phase is fixed by starting in the flow's plane (east position 0). At every collocation point the
kite stays inside the env's depth limits (by ``DEPTH_BACKOFF_M``), the tension below the breaking load over the safety
factor, and on the smooth branch (:func:`~kite_env.ceiling.casadi_model.branch_margins`), the
envelope with a small back-off so the replay's states between the points stay inside as well.
IPOPT maximises the mean electrical power over the period, starting from the baseline's orbit.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from kite_env.ceiling import require_casadi
from kite_env.ceiling.baseline_orbit import BaselineOrbit
from kite_env.ceiling.casadi_model import OUTPUTS, branch_margins, casadi_rhs, contact_reach_m
from kite_env.plant.layout import (
    P_RUDDER_MAX_DEFLECTION,
    P_RUDDER_MAX_RATE,
    P_RUDDER_TIME_CONSTANT,
    P_TETHER_BREAKING_LOAD,
    STATE_SIZE,
    X_POSITION,
    X_QUATERNION,
)

SAFETY_FACTOR = 1.5           # on the breaking load: the baseline's (its depowering aims at 1/1.5)
ENVELOPE_BACKOFF = 0.02       # of each surface input's range, kept free at the collocation points
# kept free inside each depth limit, as the baseline's tuning keeps its flights (scripts/tune_baseline.py):
# the open-loop replay drifts from the optimum by a metre or two over a period
DEPTH_BACKOFF_M = 2.0
#: the state's typical magnitudes (velocity, position, rates, quaternion, rudder), the NLP's scaling
STATE_SCALE = np.array([10.0, 3.0, 3.0, 100.0, 100.0, 30.0, 0.3, 0.3, 0.3, 1.0, 1.0, 1.0, 1.0, 0.3])
# the closing conditions: every state but the quaternion's scalar part
CLOSED = [i for i in range(STATE_SIZE + 1) if i != X_QUATERNION]


@dataclass
class Limits:
    """What an orbit must respect: the mass centre's height above the seabed and depth below the
    surface (m), the tension (N), the rudder's deflection (rad) and rate (rad/s)."""

    seabed_m: float
    surface_m: float
    water_depth_m: float
    tension_n: float
    rudder_rad: float
    rudder_rate_rad_s: float


@dataclass
class Orbit:
    """A solved orbit: the period, the states at the interval starts ``x (N + 1, 14)`` (the last
    column the rudder), the command per interval ``u (N,)``, the outputs at all collocation points
    (``t``, ``power_w``, ``tension_n``, ...; ``least_margin`` the least of each constraint's margin,
    in its unit) and the solver's record."""

    period_s: float
    x: np.ndarray
    u: np.ndarray
    points: dict
    mean_power_w: float
    solver: dict = field(default_factory=dict)


def radau_points(degree: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(tau, C, D, B)`` of Radau collocation of ``degree``: the points in (0, 1] (with 0 first),
    the derivative matrix ``C[j, r]`` (of basis ``j`` at point ``r``), the end values ``D`` and the
    quadrature weights ``B``."""
    ca = require_casadi()
    tau = np.append(0.0, ca.collocation_points(degree, "radau"))
    n = degree + 1
    c = np.zeros((n, n))
    d = np.zeros(n)
    b = np.zeros(n)
    for j in range(n):
        others = [tau[r] for r in range(n) if r != j]
        poly = np.poly1d(others, r=True) / np.prod([tau[j] - o for o in others])
        d[j] = poly(1.0)
        dp = np.polyder(poly)
        c[j] = dp(tau)
        b[j] = np.polyint(poly)(1.0)
    return tau, c, d, b


def interval_function(plant, flow_ned, limits: Limits, degree: int):
    """One interval as a CasADi Function ``(x0 (14), xc (14, d), u, h) -> (residuals, g, power)``:
    the collocation residuals (scaled), the inequality margins at its points (each >= 0 when
    feasible) and the powers there; also the names of the margins."""
    ca = require_casadi()
    prm, surface = plant.prm, plant.design.hydro
    tau, c, _, _ = radau_points(degree)
    nx = STATE_SIZE + 1
    x0 = ca.SX.sym("x0", nx)
    xc = ca.SX.sym("xc", nx, degree)
    u = ca.SX.sym("u")
    h = ca.SX.sym("h")
    scale = STATE_SCALE
    xs = [x0 * scale] + [xc[:, j] * scale for j in range(degree)]
    res, margins, powers, names = [], [], [], []
    env = surface.envelope
    span = env[:, 1] - env[:, 0]
    lag = float(prm[P_RUDDER_TIME_CONSTANT])
    for r in range(1, degree + 1):
        xp = sum(c[j, r] * xs[j] for j in range(degree + 1))
        x_dot, out = casadi_rhs(prm, surface, flow_ned, xs[r][:STATE_SIZE], xs[r][STATE_SIZE])
        # the lag's exact solution under a held command: a polynomial would miss its fast start
        delta_exact = u + (xs[0][STATE_SIZE] - u) * ca.exp(-tau[r] * h / lag)
        res.append(ca.vertcat((xp[:STATE_SIZE] - h * x_dot) / scale[:STATE_SIZE],
                              (xs[r][STATE_SIZE] - delta_exact) / scale[STATE_SIZE]))
        # under a held command the rudder moves fastest at the interval's start
        delta_dot = (u - xs[0][STATE_SIZE]) / lag
        powers.append(out["power_w"])
        m = branch_margins(prm, surface, out)
        for k, name in enumerate(("alpha", "beta", "speed", "yaw_rate_hat", "rudder_input")):
            m[f"{name}_above_low"] -= ENVELOPE_BACKOFF * span[k]
            m[f"{name}_below_high"] -= ENVELOPE_BACKOFF * span[k]
        height = -xs[r][X_POSITION + 2]
        m["seabed_m"] = height - max(limits.seabed_m + DEPTH_BACKOFF_M, contact_reach_m(prm))
        m["surface_m"] = limits.water_depth_m - height - limits.surface_m - DEPTH_BACKOFF_M
        m["tension_below_limit_n"] = limits.tension_n - out["tension_n"]
        m["rudder_rate_up"] = limits.rudder_rate_rad_s - delta_dot
        m["rudder_rate_down"] = limits.rudder_rate_rad_s + delta_dot
        m["rudder_up"] = limits.rudder_rad - xs[r][STATE_SIZE]
        m["rudder_down"] = limits.rudder_rad + xs[r][STATE_SIZE]
        names = list(m)
        margins.append(ca.vertcat(*[m[k] / _margin_scale(k, limits) for k in names]))
    g_out = ca.vertcat(*margins)
    return ca.Function("interval", [x0, xc, u, h], [ca.vertcat(*res), g_out, ca.vertcat(*powers)]), names


def _margin_scale(name: str, limits: Limits) -> float:
    if "tension" in name:
        return limits.tension_n
    if name.endswith("_w"):
        return 1e5
    if name.endswith("_m"):
        return 10.0
    return 1.0


def point_outputs(plant, flow_ned):
    """A CasADi Function of one state (14) giving the :data:`~kite_env.ceiling.casadi_model.OUTPUTS`
    (for the result's record)."""
    ca = require_casadi()
    x = ca.SX.sym("x", STATE_SIZE + 1)
    _, out = casadi_rhs(plant.prm, plant.design.hydro, flow_ned, x[:STATE_SIZE], x[STATE_SIZE])
    return ca.Function("outputs", [x], [ca.vertcat(*[out[k] for k in OUTPUTS])])


def limits_of(plant, seabed_m: float, surface_m: float) -> Limits:
    prm = plant.prm
    return Limits(seabed_m, surface_m, plant.flow.water_depth_m, float(prm[P_TETHER_BREAKING_LOAD]) / SAFETY_FACTOR,
                  float(prm[P_RUDDER_MAX_DEFLECTION]), float(prm[P_RUDDER_MAX_RATE]))


def initial_guess(orbit: BaselineOrbit, n_intervals: int, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """The baseline's cycle at the grid's times: the states with the rudder (N + 1, 14) and at the
    collocation points (N, d, 14), interpolated linearly (the quaternion renormalised)."""
    tau, *_ = radau_points(degree)
    period = orbit.period_s
    states = np.column_stack([orbit.x, orbit.rudder_rad])

    def at(times):
        out = np.column_stack([np.interp(times, orbit.t, states[:, i]) for i in range(states.shape[1])])
        q = out[:, X_QUATERNION:X_QUATERNION + 4]
        out[:, X_QUATERNION:X_QUATERNION + 4] = q / np.linalg.norm(q, axis=1, keepdims=True)
        return out

    starts = np.arange(n_intervals + 1) * period / n_intervals
    h = period / n_intervals
    inner = (starts[:-1, None] + h * tau[None, 1:]).ravel()
    return at(starts), at(inner).reshape(n_intervals, degree, -1)


def solve_orbit(plant, flow_ned, orbit: BaselineOrbit, limits: Limits, n_intervals: int = 150, degree: int = 3,
                max_iter: int = 500, print_level: int = 5, period_bounds: tuple[float, float] = (0.5, 2.0),
                jit: bool = False) -> Orbit:
    """Maximise the mean electrical power over a periodic orbit (see the module docstring),
    starting from the baseline's ``orbit``; ``period_bounds`` are fractions of its period."""
    ca = require_casadi()
    nx = STATE_SIZE + 1
    f_int, names = interval_function(plant, flow_ned, limits, degree)
    f_map = f_int.map(n_intervals, "serial")
    x_start, x_inner = initial_guess(orbit, n_intervals, degree)
    cmd0 = np.interp(np.arange(n_intervals) * orbit.period_s / n_intervals, orbit.t, orbit.rudder_cmd_rad)

    X = ca.MX.sym("X", nx, n_intervals + 1)
    XC = ca.MX.sym("XC", nx, degree * n_intervals)
    U = ca.MX.sym("U", 1, n_intervals)
    T = ca.MX.sym("T")
    h = T / n_intervals
    res, g_in, pw = f_map(X[:, :-1], XC, U, ca.repmat(h, 1, n_intervals))
    _, _, _, b = radau_points(degree)
    weights = np.tile(b[1:], n_intervals) / n_intervals            # the mean over the period
    mean_power = ca.dot(ca.vec(pw), weights)
    ends = XC[:, degree - 1::degree]                                   # Radau: the last point is the end
    cont = ca.vec(X[:, 1:] - ends)
    q0 = X[X_QUATERNION:X_QUATERNION + 4, 0]
    closing = ca.vertcat(X[CLOSED, -1] - X[CLOSED, 0], ca.dot(q0, q0) - 1.0, X[X_POSITION + 1, 0])
    g = ca.vertcat(ca.vec(res), cont, closing, ca.vec(g_in))
    n_eq = g.shape[0] - g_in.numel()
    w = ca.vertcat(ca.vec(X), ca.vec(XC), ca.vec(U), T)
    lbg = np.concatenate([np.zeros(n_eq), np.zeros(g_in.numel())])
    ubg = np.concatenate([np.zeros(n_eq), np.full(g_in.numel(), np.inf)])
    umax = limits.rudder_rad
    lbw = np.concatenate([np.full(X.numel() + XC.numel(), -np.inf), np.full(n_intervals, -umax),
                          [period_bounds[0] * orbit.period_s]])
    ubw = np.concatenate([np.full(X.numel() + XC.numel(), np.inf), np.full(n_intervals, umax),
                          [period_bounds[1] * orbit.period_s]])
    w0 = np.concatenate([(x_start / STATE_SCALE).ravel(),
                         (x_inner.reshape(-1, nx) / STATE_SCALE).ravel(), np.clip(cmd0, -umax, umax),
                         [orbit.period_s]])
    opts = {"ipopt": {"max_iter": max_iter, "print_level": print_level, "tol": 1e-6, "acceptable_tol": 1e-4,
                      "mu_strategy": "adaptive", "linear_solver": "mumps"}, "print_time": False}
    if jit:
        opts.update({"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O1"], "verbose": False}})
    solver = ca.nlpsol("ceiling", "ipopt", {"x": w, "f": -mean_power / 1e5, "g": g}, opts)
    t0 = time.perf_counter()
    sol = solver(x0=w0, lbx=lbw, ubx=ubw, lbg=lbg, ubg=ubg)
    wall = time.perf_counter() - t0
    stats = solver.stats()
    wopt = np.array(sol["x"]).ravel()
    nX, nXC = X.numel(), XC.numel()
    x_opt = wopt[:nX].reshape(n_intervals + 1, nx) * STATE_SCALE
    xc_opt = wopt[nX:nX + nXC].reshape(n_intervals * degree, nx) * STATE_SCALE
    u_opt = wopt[nX + nXC:nX + nXC + n_intervals]
    period = float(wopt[-1])
    g_opt = np.array(sol["g"]).ravel()
    margins = g_opt[n_eq:].reshape(n_intervals * degree, len(names))
    tau, *_ = radau_points(degree)
    t_pts = ((np.arange(n_intervals)[:, None] + tau[None, 1:]) * period / n_intervals).ravel()
    out = np.array(point_outputs(plant, flow_ned).map(n_intervals * degree)(xc_opt.T)).T
    points = {"t": t_pts, "x": xc_opt, **{k: out[:, i] for i, k in enumerate(OUTPUTS)},
              "least_margin": {k: float(margins[:, i].min()) * _margin_scale(k, limits) for i, k in enumerate(names)},
              # every margin met to IPOPT's tolerance, in the scaled units the solver saw
              "feasible": bool(margins.min() >= -1e-6)}
    record = {"status": stats["return_status"], "success": bool(stats["success"]),
              "iterations": int(stats["iter_count"]), "solve_time_s": wall, "n_intervals": n_intervals,
              "degree": degree, "variables": int(w.numel()), "constraints": int(g.shape[0]),
              "equality_residual": float(np.max(np.abs(g_opt[:n_eq])))}
    return Orbit(period, x_opt, u_opt, points, float(-sol["f"]) * 1e5, record)

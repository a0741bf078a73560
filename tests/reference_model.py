"""A test-only reference implementation of the right-hand side, straight from DESIGN.md 4-5.

Written with explicit 6x6 matrices (M, C_RB, C_A with the Munk entries zeroed by index, as in
Fossen's remus100), numpy throughout, and the response surface evaluated from its basis by numpy:
an independent code path to the hand-expanded scalar arithmetic of ``kite_env._core.rhs``.
"""

from __future__ import annotations

import math

import numpy as np

from kite_env.frames import quaternion_kinematics, rotation_matrix, skew
from kite_env.hydro import wind_to_body_matrix


def cox_de_boor(x: float, knots: np.ndarray, degree: int) -> np.ndarray:
    """All B-splines of ``degree`` on ``knots`` at ``x`` (inside the knots) by the Cox-de Boor
    recursion; at a knot either side gives the same values, the splines being continuous."""
    n = len(knots) - 1
    b = np.array([1.0 if knots[i] <= x < knots[i + 1] else 0.0 for i in range(n)])
    for p in range(1, degree + 1):
        b = np.array([(x - knots[i]) / (knots[i + p] - knots[i]) * b[i]
                      + (knots[i + p + 1] - x) / (knots[i + p + 1] - knots[i + 1]) * b[i + 1]
                      for i in range(n - p)])
    return b


def surface_numpy(surface, alpha, beta, speed, yaw_rate, rudder) -> np.ndarray:
    """The surface at one point from its definition: Legendre polynomials by their closed forms,
    a spline alpha (extent > 4: cubic, extent - 3 uniform segments over the envelope) by the
    Cox-de Boor recursion on its knots."""
    x = np.array([alpha, beta, speed, yaw_rate * surface.span_m / (2.0 * max(speed, 1e-6)), rudder])
    lo, hi = surface.envelope[:, 0], surface.envelope[:, 1]
    s = np.clip(2.0 * (x - lo) / (hi - lo) - 1.0, -1.0, 1.0)
    legendre = [np.array([1.0, sv, (3 * sv**2 - 1) / 2, (5 * sv**3 - 3 * sv) / 2, (35 * sv**4 - 30 * sv**2 + 3) / 8,
                          (63 * sv**5 - 70 * sv**3 + 15 * sv) / 8]) for sv in s]
    n0 = surface.shape[0]
    if n0 > 4:
        n_seg = n0 - 3
        knots = np.linspace(-1.0, 1.0, n_seg + 1)
        h = knots[1] - knots[0]
        knots = np.concatenate([knots[0] - h * np.arange(3, 0, -1), knots, knots[-1] + h * np.arange(1, 4)])
        w = cox_de_boor(s[0], knots, 3)
    else:
        w = legendre[0][:n0]
    for v in range(1, 5):
        w = np.multiply.outer(w, legendre[v][: surface.shape[v]])
    return surface.coef @ w.ravel()


def c_rb(m, inertia, nu):
    c = np.zeros((6, 6))
    c[0:3, 0:3] = m * skew(nu[3:6])
    c[3:6, 3:6] = -skew(inertia @ nu[3:6])
    return c


def c_a(ma, nu_r, munk: bool):
    a1 = ma[0:3, 0:3] @ nu_r[0:3] + ma[0:3, 3:6] @ nu_r[3:6]
    a2 = ma[3:6, 0:3] @ nu_r[0:3] + ma[3:6, 3:6] @ nu_r[3:6]
    c = np.zeros((6, 6))
    c[0:3, 3:6] = -skew(a1)
    c[3:6, 0:3] = -skew(a1)
    c[3:6, 3:6] = -skew(a2)
    if munk:
        for i, j in ((4, 0), (0, 4), (4, 2), (2, 4), (5, 0), (0, 5), (5, 1), (1, 5)):
            c[i, j] = 0.0
    return c


def reference_rhs(design, flow_velocity, flow_accel, t, x, delta, forces) -> np.ndarray:
    """``x_dot`` with ``flow_velocity(t, p) -> v_c (NED)`` and ``flow_accel(t, p, p_dot) -> dv_c/dt``."""
    nu = np.concatenate([x[0:3], x[6:9]])
    q = x[9:13] / np.linalg.norm(x[9:13])
    rot = rotation_matrix(q)
    p_dot = rot @ x[0:3]
    vc = flow_velocity(t, x[3:6])
    vc_b = rot.T @ vc
    nu_r = nu - np.concatenate([vc_b, np.zeros(3)])
    w = nu[3:6]
    a_c = -np.cross(w, vc_b) + rot.T @ flow_accel(t, x[3:6], p_dot)
    rho, g = design.water_density_kg_m3, design.gravity_m_s2
    tau = np.zeros(6)
    v_r = nu_r[0:3]
    speed = np.linalg.norm(v_r)
    if "hydro" in forces and speed > 1e-9:
        alpha = math.atan2(v_r[2], v_r[0])
        beta = math.asin(v_r[1] / speed)
        c = surface_numpy(design.hydro, alpha, beta, speed, w[2], delta)
        qs = 0.5 * rho * speed**2 * design.reference_area_m2
        f = qs * wind_to_body_matrix(alpha, beta) @ np.array([-c[0], c[2], -c[1]])
        m = qs * np.array([design.reference_span_m * c[3], design.reference_chord_m * c[4],
                           design.reference_span_m * c[5]]) + np.cross(design.hydro_moment_reference_m, f)
        tau += np.concatenate([f, m])
    if "damping" in forces:
        b, ch = design.reference_span_m, design.reference_chord_m
        vd = math.sqrt(speed**2 + (0.5 * b) ** 2 * (w[0] ** 2 + w[1] ** 2))
        k = 0.25 * rho * design.reference_area_m2 * vd
        tau[3] += k * b * b * design.damping.roll_clp * w[0]
        tau[4] += k * ch * ch * design.damping.pitch_cmq * w[1]
    down_b = rot.T @ np.array([0.0, 0.0, 1.0])
    if "gravity" in forces:
        tau[0:3] += design.mass_kg * g * down_b
    if "buoyancy" in forces:
        fb = -rho * g * design.volume_m3 * down_b
        tau += np.concatenate([fb, np.cross(design.centre_of_volume_m, fb)])
    if "tether" in forces:
        te = design.tether
        r_t = te.attachment_m
        rn = x[3:6] + rot @ r_t
        length = np.linalg.norm(rn)
        e = rn / length
        l_dot = e @ (p_dot + rot @ np.cross(w, r_t))
        tension = max(0.0, te.stiffness_n_per_m * (length - te.length_m) + te.damping_n_s_per_m * l_dot) \
            if length >= te.length_m else 0.0
        f_ned = -tension * e
        if te.lumped_drag:
            v_rel = rot @ (v_r + np.cross(w, r_t))
            v_perp = v_rel - (v_rel @ e) * e
            f_ned += -0.125 * rho * te.drag_coefficient * te.diameter_m * length * np.linalg.norm(v_perp) * v_perp
        f_b = rot.T @ f_ned
        tau += np.concatenate([f_b, np.cross(r_t, f_b)])
    if "turbine" in forces and design.turbine.disc_area_m2 > 0:
        tu = design.turbine
        v_hub = v_r + np.cross(w, tu.position_m)
        vh = np.linalg.norm(v_hub)
        f = -0.5 * rho * tu.disc_area_m2 * tu.thrust_coefficient * vh * v_hub
        tau += np.concatenate([f, np.cross(tu.position_m, f)])
    ma = design.added_mass
    rhs6 = tau - c_rb(design.mass_kg, design.inertia_kg_m2, nu) @ nu \
        - c_a(ma, nu_r, design.munk_in_coefficients) @ nu_r + ma @ np.concatenate([a_c, np.zeros(3)])
    nu_dot = np.linalg.solve(design.mass_matrix, rhs6)
    out = np.zeros(13)
    out[0:3] = nu_dot[0:3]
    out[3:6] = p_dot
    out[6:9] = nu_dot[3:6]
    out[9:13] = quaternion_kinematics(x[9:13]) @ w
    return out

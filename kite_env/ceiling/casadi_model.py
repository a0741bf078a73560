"""The compiled right-hand side (:func:`kite_env.plant.kernel.rhs`) written in CasADi, on its smooth
branch (:doc:`/ceiling`, :doc:`/physics/equations_of_motion`, :doc:`/physics/forces`).

The same equations, term for term, from the same parameter vector (``KitePlant.prm``, layout
``P_*``) and the same response-surface numbers (its dense tensor in the basis of
:mod:`kite_env.hydro.basis`: a cubic B-spline or Legendre polynomial in alpha, Legendre in the
others; no re-fit). The flow is steady and uniform (``v_c`` fixed in NED, no shear, no turbulence),
so its rate along the path seen from the rotating body is ``a_c = -w x R^T v_c``.

The compiled plant has non-smooth pieces that an optimiser cannot see through; this model keeps
only the branch an orbit of the ceiling flies on, and :func:`branch_margins` gives the margins that
the collocation holds positive (and the result is checked against):

* the tether taut: stretched (``l > L``) and ``k (l - L) + c l_dot > 0``;
* the turbine driven from ahead and below rated (``V_n > 0``, ``P_shaft < P_rated / eta``);
* the surface's inputs inside its envelope (no clamping, no flat-plate or sideslip extension);
* the tether's drag in its closed form (the kite moves across the tether, ``|a|^2 >= 1e-5 |b|^2``);
* no seabed contact (the mass centre above the contact's reach).
"""

from __future__ import annotations

import numpy as np

from kite_env.ceiling import require_casadi
from kite_env.hydro.basis import ALPHA_LEGENDRE
from kite_env.plant import contact
from kite_env.plant.layout import (
    P_ADDED_MASS,
    P_BUOYANCY_ON,
    P_CENTRE_OF_VOLUME,
    P_CONTACT,
    P_DAMPING_ON,
    P_GENERATOR_EFFICIENCY,
    P_GRAVITY,
    P_GRAVITY_ON,
    P_HYDRO_MOMENT_REFERENCE,
    P_HYDRO_ON,
    P_INERTIA,
    P_MASS,
    P_MASS_MATRIX_INVERSE,
    P_MUNK_IN_COEFFICIENTS,
    P_PITCH_DAMPING_CMQ,
    P_RATED_POWER,
    P_REFERENCE_AREA,
    P_REFERENCE_CHORD,
    P_REFERENCE_SPAN,
    P_ROLL_DAMPING_CLP,
    P_RUDDER_INPUT_IS_ANGLE_OF_ATTACK,
    P_RUDDER_POSITION,
    P_TETHER_ATTACHMENT,
    P_TETHER_DAMPING,
    P_TETHER_DRAG_AREA_PER_LENGTH,
    P_TETHER_LENGTH,
    P_TETHER_ON,
    P_TETHER_STIFFNESS,
    P_TURBINE_AXIS,
    P_TURBINE_DISC_AREA,
    P_TURBINE_ON,
    P_TURBINE_POSITION,
    P_TURBINE_POWER_COEFFICIENT,
    P_TURBINE_THRUST_COEFFICIENT,
    P_VOLUME,
    P_WATER_DENSITY,
    STATE_SIZE,
)
from kite_env.plant.tether import SERIES_BELOW

#: the outputs of :func:`casadi_rhs` besides ``x_dot``, in order
OUTPUTS = ("power_w", "tension_n", "alpha", "beta", "speed", "yaw_rate_hat", "rudder_input", "stretch_m",
           "hub_axial_speed", "shaft_power_w", "drag_ratio")


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _mat(rot, a):
    return tuple(rot[3 * i] * a[0] + rot[3 * i + 1] * a[1] + rot[3 * i + 2] * a[2] for i in range(3))


def _mat_t(rot, a):
    return tuple(rot[i] * a[0] + rot[3 + i] * a[1] + rot[6 + i] * a[2] for i in range(3))


def _vec(prm, k):
    return (float(prm[k]), float(prm[k + 1]), float(prm[k + 2]))


def _rows(prm, k, n):
    return np.asarray(prm[k:k + n * n], dtype=float).reshape(n, n)


def _legendre(s, n):
    out = [1.0, s]
    for i in range(2, n):
        out.append(((2 * i - 1) * s * out[i - 1] - (i - 1) * out[i - 2]) / i)
    return out[:n]


def _alpha_basis(ca, s, n0):
    """The alpha basis values at the scaled ``s``: Legendre, or the cubic B-splines of ``n0 - 3``
    uniform segments (the compiled evaluation's pieces, selected by the segment ``s`` lies in)."""
    if n0 <= ALPHA_LEGENDRE + 1:
        return _legendre(s, n0)
    n_seg = n0 - 3
    u = 0.5 * (s + 1.0) * n_seg
    j = ca.fmin(ca.floor(u), n_seg - 1)
    t = u - j
    um = 1.0 - t
    pieces = (um * um * um / 6.0, (3.0 * t ** 3 - 6.0 * t * t + 4.0) / 6.0,
              (-3.0 * t ** 3 + 3.0 * t * t + 3.0 * t + 1.0) / 6.0, t ** 3 / 6.0)
    out = []
    for i in range(n0):
        v = 0.0
        for k in range(4):
            if 0 <= i - k < n_seg:
                v = v + ca.if_else(j == i - k, pieces[k], 0.0)
        out.append(v)
    return out


def surface_coefficients(ca, surface, alpha, beta, speed, yaw_rate_hat, rudder):
    """``[CD, CL, CSF, Croll, Cpitch, Cyaw]`` of a :class:`~kite_env.hydro.surface.ResponseSurface`
    inside its envelope (no clamping), from its stored tensor."""
    shape = tuple(int(n) for n in surface.shape)
    env = surface.envelope
    scaled = [2.0 * (x - env[k, 0]) / (env[k, 1] - env[k, 0]) - 1.0
              for k, x in enumerate((alpha, beta, speed, yaw_rate_hat, rudder))]
    basis = [_alpha_basis(ca, scaled[0], shape[0])] + [_legendre(scaled[k], shape[k]) for k in range(1, 5)]
    coef = surface.coef.reshape((6,) + shape)
    # contract the last input first: numbers times symbols, the zero terms skipped
    out = []
    for c in range(6):
        total = 0.0
        for i0 in range(shape[0]):
            s0 = 0.0
            for i1 in range(shape[1]):
                for i2 in range(shape[2]):
                    for i3 in range(shape[3]):
                        row = coef[c, i0, i1, i2, i3]
                        if not np.any(row):
                            continue
                        inner = 0.0
                        for i4 in range(shape[4]):
                            if row[i4] != 0.0:
                                inner = inner + float(row[i4]) * basis[4][i4]
                        s0 = s0 + basis[1][i1] * basis[2][i2] * basis[3][i3] * inner
            total = total + basis[0][i0] * s0
        out.append(total)
    return out


def _drag_integral(ca, a, b):
    """``int_0^1 x |x a - b| (x a - b) dx`` in the closed form of :mod:`kite_env.plant.tether`."""
    aa = a[0] * a[0] + a[1] * a[1] + a[2] * a[2]
    ab = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    bb = b[0] * b[0] + b[1] * b[1] + b[2] * b[2]
    x0 = ab / aa
    k2 = ca.fmax(bb / aa - x0 * x0, 0.0)
    k = ca.sqrt(k2)

    def prim(t):
        s = ca.sqrt(t * t + k2)
        ash = ca.asinh(t / k)
        return (0.5 * (t * s + k2 * ash), s * s * s / 3.0,
                0.25 * t * s * s * s - 0.125 * k2 * t * s - 0.125 * k2 * k2 * ash)

    p1, p0 = prim(1.0 - x0), prim(-x0)
    c0, c1, c2 = p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]
    root = ca.sqrt(aa)
    cfa = root * (c2 + 2.0 * x0 * c1 + x0 * x0 * c0)
    cfb = -root * (c1 + x0 * c0)
    return tuple(cfa * a[i] + cfb * b[i] for i in range(3)), aa / bb


def casadi_rhs(prm, surface, flow_ned, x, delta):
    """``(x_dot, outputs)`` of the plant with parameters ``prm`` (``KitePlant.prm``) and response
    surface ``surface`` in the steady, uniform flow ``flow_ned`` (m/s), at the CasADi state ``x``
    (13) and rudder ``delta`` (rad); ``outputs`` a dict of :data:`OUTPUTS`."""
    ca = require_casadi()
    p = [float(v) for v in prm]
    v = (x[0], x[1], x[2])
    pos = (x[3], x[4], x[5])
    w = (x[6], x[7], x[8])
    q0, q1, q2, q3 = x[9], x[10], x[11], x[12]
    qn = ca.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    e0, e1, e2, e3 = q0 / qn, q1 / qn, q2 / qn, q3 / qn
    rot = (1.0 - 2.0 * (e2 * e2 + e3 * e3), 2.0 * (e1 * e2 - e0 * e3), 2.0 * (e1 * e3 + e0 * e2),
           2.0 * (e1 * e2 + e0 * e3), 1.0 - 2.0 * (e1 * e1 + e3 * e3), 2.0 * (e2 * e3 - e0 * e1),
           2.0 * (e1 * e3 - e0 * e2), 2.0 * (e2 * e3 + e0 * e1), 1.0 - 2.0 * (e1 * e1 + e2 * e2))
    p_dot = _mat(rot, v)
    c_b = _mat_t(rot, flow_ned)
    wc = _cross(w, c_b)
    a_c = (-wc[0], -wc[1], -wc[2])
    v_r = (v[0] - c_b[0], v[1] - c_b[1], v[2] - c_b[2])
    ur, vr, wr = v_r
    speed = ca.sqrt(ur * ur + vr * vr + wr * wr)
    rho, area = p[P_WATER_DENSITY], p[P_REFERENCE_AREA]
    span, chord = p[P_REFERENCE_SPAN], p[P_REFERENCE_CHORD]
    zero = (0.0, 0.0, 0.0)

    # hydrodynamics (forces.hydrodynamic_loads)
    alpha = ca.atan2(wr, ur)
    sb = vr / speed
    beta = ca.asin(sb)
    rud_in = delta
    if p[P_RUDDER_INPUT_IS_ANGLE_OF_ATTACK] != 0.0:
        xr, yr, zr = _vec(p, P_RUDDER_POSITION)
        rud_in = delta + ca.atan2(vr + w[2] * xr - w[0] * zr, ur + w[1] * zr - w[2] * yr)
    yaw_hat = w[2] * surface.span_m / (2.0 * speed)
    f_h, m_h = zero, zero
    if p[P_HYDRO_ON] != 0.0:
        c0, c1, c2, c3, c4, c5 = surface_coefficients(ca, surface, alpha, beta, speed, yaw_hat, rud_in)
        in_plane = ca.sqrt(ur * ur + wr * wr)
        cosa, sina = ur / in_plane, wr / in_plane
        cosb = in_plane / speed
        qs = 0.5 * rho * speed * speed * area
        f_h = (qs * (-cosa * cosb * c0 - cosa * sb * c2 + sina * c1), qs * (-sb * c0 + cosb * c2),
               qs * (-sina * cosb * c0 - sina * sb * c2 - cosa * c1))
        arm = _cross(_vec(p, P_HYDRO_MOMENT_REFERENCE), f_h)
        m_h = (qs * span * c3 + arm[0], qs * chord * c4 + arm[1], qs * span * c5 + arm[2])

    # artificial roll and pitch damping
    dmx = dmy = 0.0
    if p[P_DAMPING_ON] != 0.0:
        hb = 0.5 * span
        k = 0.25 * rho * area * ca.sqrt(speed * speed + hb * hb * (w[0] * w[0] + w[1] * w[1]))
        dmx = k * span * span * p[P_ROLL_DAMPING_CLP] * w[0]
        dmy = k * chord * chord * p[P_PITCH_DAMPING_CMQ] * w[1]

    down_b = (rot[6], rot[7], rot[8])
    wg = p[P_GRAVITY_ON] * p[P_MASS] * p[P_GRAVITY]
    f_g = (wg * down_b[0], wg * down_b[1], wg * down_b[2])
    wb = -p[P_BUOYANCY_ON] * rho * p[P_GRAVITY] * p[P_VOLUME]
    f_b = (wb * down_b[0], wb * down_b[1], wb * down_b[2])
    m_b = _cross(_vec(p, P_CENTRE_OF_VOLUME), f_b)

    # the tether, taut (forces.tether_loads)
    r_t = _vec(p, P_TETHER_ATTACHMENT)
    arm_t = _mat(rot, r_t)
    anchor = (pos[0] + arm_t[0], pos[1] + arm_t[1], pos[2] + arm_t[2])
    length = ca.sqrt(anchor[0] ** 2 + anchor[1] ** 2 + anchor[2] ** 2)
    e = (anchor[0] / length, anchor[1] / length, anchor[2] / length)
    spin = _mat(rot, _cross(w, r_t))
    v_att = (p_dot[0] + spin[0], p_dot[1] + spin[1], p_dot[2] + spin[2])
    ldot = e[0] * v_att[0] + e[1] * v_att[1] + e[2] * v_att[2]
    tension = 0.0
    drag_ratio = 1.0 / SERIES_BELOW
    f_t, m_t = zero, zero
    if p[P_TETHER_ON] != 0.0:
        tension = p[P_TETHER_STIFFNESS] * (length - p[P_TETHER_LENGTH]) + p[P_TETHER_DAMPING] * ldot
        fn = [-tension * e[i] for i in range(3)]
        if p[P_TETHER_DRAG_AREA_PER_LENGTH] > 0.0:
            along = e[0] * flow_ned[0] + e[1] * flow_ned[1] + e[2] * flow_ned[2]
            b = tuple(flow_ned[i] - along * e[i] for i in range(3))
            a = tuple(v_att[i] - ldot * e[i] for i in range(3))
            integral, drag_ratio = _drag_integral(ca, a, b)
            kd = -0.5 * rho * p[P_TETHER_DRAG_AREA_PER_LENGTH] * length
            fn = [fn[i] + kd * integral[i] for i in range(3)]
        f_t = _mat_t(rot, fn)
        m_t = _cross(r_t, f_t)

    # the turbine, driven from ahead, below rated (forces.turbine_loads)
    f_u, m_u = zero, zero
    v_axial = p_shaft = 0.0
    if p[P_TURBINE_ON] != 0.0 and p[P_TURBINE_DISC_AREA] > 0.0:
        r_hub, axis = _vec(p, P_TURBINE_POSITION), _vec(p, P_TURBINE_AXIS)
        sp = _cross(w, r_hub)
        vh = (v_r[0] + sp[0], v_r[1] + sp[1], v_r[2] + sp[2])
        v_axial = vh[0] * axis[0] + vh[1] * axis[1] + vh[2] * axis[2]
        disc = 0.5 * rho * p[P_TURBINE_DISC_AREA] * v_axial * v_axial
        p_shaft = disc * v_axial * p[P_TURBINE_POWER_COEFFICIENT]
        thrust = disc * p[P_TURBINE_THRUST_COEFFICIENT]
        f_u = (-thrust * axis[0], -thrust * axis[1], -thrust * axis[2])
        m_u = _cross(r_hub, f_u)

    f_i, m_i = _inertial_terms(p, v, w, v_r, a_c)
    load = [f_h[i] + f_g[i] + f_b[i] + f_t[i] + f_u[i] + f_i[i] for i in range(3)]
    load += [m_h[0] + dmx + m_b[0] + m_t[0] + m_u[0] + m_i[0], m_h[1] + dmy + m_b[1] + m_t[1] + m_u[1] + m_i[1],
             m_h[2] + m_b[2] + m_t[2] + m_u[2] + m_i[2]]
    minv = _rows(p, P_MASS_MATRIX_INVERSE, 6)
    nu_dot = [sum(minv[i, j] * load[j] for j in range(6)) for i in range(6)]
    q_dot = (0.5 * (-q1 * w[0] - q2 * w[1] - q3 * w[2]), 0.5 * (q0 * w[0] - q3 * w[1] + q2 * w[2]),
             0.5 * (q3 * w[0] + q0 * w[1] - q1 * w[2]), 0.5 * (-q2 * w[0] + q1 * w[1] + q0 * w[2]))
    x_dot = ca.vertcat(*nu_dot[:3], *p_dot, *nu_dot[3:], *q_dot)
    outputs = {"power_w": p[P_GENERATOR_EFFICIENCY] * p_shaft, "tension_n": tension, "alpha": alpha, "beta": beta,
               "speed": speed, "yaw_rate_hat": yaw_hat, "rudder_input": rud_in,
               "stretch_m": length - p[P_TETHER_LENGTH], "hub_axial_speed": v_axial, "shaft_power_w": p_shaft,
               "drag_ratio": drag_ratio}
    return x_dot, outputs


def _inertial_terms(p, v, w, v_r, a_c):
    """``-C_RB(nu) nu - C_A(nu_r) nu_r + M_A [a_c; 0]`` as :func:`kite_env.plant.forces.inertial_terms`."""
    m = p[P_MASS]
    inertia = _rows(p, P_INERTIA, 3)
    added = _rows(p, P_ADDED_MASS, 6)
    iw = tuple(inertia[i, 0] * w[0] + inertia[i, 1] * w[1] + inertia[i, 2] * w[2] for i in range(3))
    nu_r = (*v_r, *w)
    a1 = tuple(sum(added[i, j] * nu_r[j] for j in range(6)) for i in range(3))
    a2 = tuple(sum(added[i, j] * nu_r[j] for j in range(6)) for i in range(3, 6))
    wv, wiw = _cross(w, v), _cross(w, iw)
    a1w, a1v, a2w = _cross(a1, w), _cross(a1, v_r), _cross(a2, w)
    g = [-m * wv[i] + a1w[i] for i in range(3)] + [-wiw[i] + a1v[i] + a2w[i] for i in range(3)]
    if p[P_MUNK_IN_COEFFICIENTS] != 0.0:
        ur, vr, wr = v_r
        pr, qr, rr = w
        g[0] += a1[2] * qr - a1[1] * rr
        g[1] += a1[0] * rr
        g[2] += -a1[0] * qr
        g[4] += -a1[2] * ur + a1[0] * wr
        g[5] += a1[1] * ur - a1[0] * vr
    fa = tuple(sum(added[i, j] * a_c[j] for j in range(3)) for i in range(3))
    ma = tuple(sum(added[i, j] * a_c[j] for j in range(3)) for i in range(3, 6))
    return tuple(g[i] + fa[i] for i in range(3)), tuple(g[3 + i] + ma[i] for i in range(3))


def rhs_function(plant, flow_ned):
    """A CasADi ``Function('rhs', [x, delta], [x_dot, outputs...])`` of a ``KitePlant``'s design
    (its ``prm`` and its design's response surface) in the steady flow ``flow_ned`` (m/s, NED)."""
    ca = require_casadi()
    x = ca.SX.sym("x", STATE_SIZE)
    delta = ca.SX.sym("delta")
    x_dot, out = casadi_rhs(plant.prm, plant.design.hydro, tuple(float(c) for c in flow_ned), x, delta)
    return ca.Function("rhs", [x, delta], [x_dot] + [out[k] for k in OUTPUTS], ["x", "delta"],
                       ["x_dot", *OUTPUTS])


def contact_reach_m(prm) -> float:
    """The mass centre's height above the seabed beyond which the compiled contact is off."""
    return float(prm[P_CONTACT + contact.C_REACH])


def branch_margins(prm, surface, out) -> dict:
    """The smooth branch's margins, each positive on it (see the module docstring), from the
    outputs of :func:`casadi_rhs` (CasADi expressions or numbers)."""
    env = surface.envelope
    p_max = float(prm[P_RATED_POWER]) / float(prm[P_GENERATOR_EFFICIENCY])
    margins = {"tension_n": out["tension_n"], "stretch_m": out["stretch_m"],
               "drag_closed_form": out["drag_ratio"] - SERIES_BELOW}
    if prm[P_TURBINE_ON] != 0.0 and prm[P_TURBINE_DISC_AREA] > 0.0:
        margins["hub_axial_speed"] = out["hub_axial_speed"]
        margins["below_rated_w"] = p_max - out["shaft_power_w"]
    for k, name in enumerate(("alpha", "beta", "speed", "yaw_rate_hat", "rudder_input")):
        margins[f"{name}_above_low"] = out[name] - float(env[k, 0])
        margins[f"{name}_below_high"] = float(env[k, 1]) - out[name]
    return margins


__all__ = ["OUTPUTS", "branch_margins", "casadi_rhs", "contact_reach_m", "rhs_function", "surface_coefficients"]

"""The compiled physics core: one right-hand side, RK4, batched over kites
(:doc:`/physics/equations_of_motion`, :doc:`/physics/forces`).

Equations of motion (Fossen 2021, ch. 6 and 10, relative-velocity form), body frame at the mass
centre, ``nu = [u v w p q r]`` absolute, ``nu_r = nu - [R^T v_c; 0]``:

    M nu_dot = tau - C_RB(nu) nu - C_A(nu_r) nu_r + M_A [a_c; 0],     M = M_RB + M_A,
    a_c = d/dt (R^T v_c) = -w x R^T v_c + R^T dv_c/dt,
    p_dot = R(q) [u v w],   q_dot = T(q) [p q r],

with ``C_RB nu = [m w x v; w x (I w)]`` and Kirchhoff's ``C_A(nu_r) nu_r = [-a1 x w; -a1 x v_r - a2 x w]``,
``a1 = A11 v_r + A12 w``, ``a2 = A21 v_r + A22 w``. With ``munk_in_coefficients`` the pitch and yaw
entries of ``C_A`` driven by linear velocity and their transposes are zeroed (Fossen's remus100),
which keeps ``C_A`` skew-symmetric. ``dv_c/dt`` is the flow's rate of change along the kite's path.

Everything here is scalar arithmetic on flat arrays (layouts in :mod:`kite_env.plant.layout`): the
design's parameters in ``prm`` (``P_*``), the response surface ``surface = (coefficients, shape,
envelope, span)`` (a dense tensor and its grid), the flow as a parameter row (``F_*`` of
:mod:`kite_env.flow.tidal_flow`) with its fixed-size turbulence modes and the site record ``site =
(velocity, time, height)`` (:func:`kite_env.flow.tidal_flow.empty_site_arrays`). The force blocks
are in :mod:`kite_env.plant.forces`. Nothing is allocated per right-hand side; per-kite work
(layout ``W_*``) comes from the caller.
"""

from __future__ import annotations

import math

from numba import njit, prange

from kite_env._numba import JIT_BORROW, JIT_PARALLEL
from kite_env.flow.tidal_flow import flow_eval_t
from kite_env.frames import quaternion_rate_t, rotation_t
from kite_env.plant.forces import (
    body_to_ned,
    buoyancy_loads,
    cross,
    damping_moments,
    gravity_force,
    hydrodynamic_loads,
    inertial_terms,
    ned_to_body,
    seabed_contact_loads,
    tether_loads,
    turbine_loads,
)
from kite_env.plant.layout import (
    A_ALPHA,
    A_APPARENT_SPEED,
    A_BETA,
    A_BUOYANCY,
    A_COEFFICIENTS,
    A_CONTACT,
    A_CONTACT_NORMAL,
    A_DAMPING,
    A_DYNAMIC_PRESSURE,
    A_ELECTRICAL_POWER,
    A_ENVELOPE_CLAMPED,
    A_FLOW,
    A_GRAVITY,
    A_HUB_AXIAL_SPEED,
    A_HUB_SPEED,
    A_HYDRO,
    A_INERTIAL,
    A_RUDDER_INPUT,
    A_SHAFT_POWER,
    A_SURFACE_NON_FINITE_INPUT,
    A_TENSION,
    A_TETHER,
    A_TETHER_LENGTH,
    A_TETHER_RATE,
    A_TURBINE,
    A_TURBINE_THRUST,
    P_MASS_MATRIX_INVERSE,
    P_MAX_SUBSTEP,
    P_RUDDER_MAX_DEFLECTION,
    P_RUDDER_MAX_RATE,
    P_RUDDER_TIME_CONSTANT,
    P_STABILITY_MARGIN,
    P_STIFF_RATE_PER_SPEED,
    P_WATER_DENSITY,
    S_SURFACE,
    STATE_SIZE,
    W_K1,
    W_K2,
    W_K3,
    W_K4,
    W_RHS_SCRATCH,
    W_STAGE_STATE,
    X_POSITION,
    X_QUATERNION,
    X_RATES,
    X_VELOCITY,
)

# The substeps of one step are capped: a diverging state's speed would otherwise ask for any number.
# The kernels cannot raise; KitePlant.step and actuated_step (and so simulate) refuse a step that
# needs more, naming its speed and the cap (kite_env.plant.kite_plant.check_substeps).
MAX_SUBSTEPS = 1000

@njit(**JIT_BORROW)
def rhs(t, x, delta, prm, surface, row, modes, site, xdot, aux, want_aux, scratch):
    """State derivative ``xdot`` (``STATE_SIZE``) at ``(t, x)`` with rudder ``delta`` (rad); loads
    into ``aux`` (layout ``A_*``) if ``want_aux``; ``scratch`` is ``work[W_RHS_SCRATCH:]``."""
    v = (x[X_VELOCITY], x[X_VELOCITY + 1], x[X_VELOCITY + 2])
    pos = (x[X_POSITION], x[X_POSITION + 1], x[X_POSITION + 2])
    w = (x[X_RATES], x[X_RATES + 1], x[X_RATES + 2])
    q0, q1, q2, q3 = x[X_QUATERNION], x[X_QUATERNION + 1], x[X_QUATERNION + 2], x[X_QUATERNION + 3]
    qn = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    rot = rotation_t(q0 / qn, q1 / qn, q2 / qn, q3 / qn)
    p_dot = body_to_ned(rot, v)
    site_v, site_t, site_h = site

    # flow at the kite in body axes, its rate along the path seen from the rotating body, the
    # apparent flow
    vn, ve, vd, an, ae, ad = flow_eval_t(t, pos[0], pos[1], pos[2], p_dot[0], p_dot[1], p_dot[2], row, modes,
                                         site_v, site_t, site_h, scratch)
    c_b = ned_to_body(rot, (vn, ve, vd))
    a_b = ned_to_body(rot, (an, ae, ad))
    wc = cross(w, c_b)
    a_c = (a_b[0] - wc[0], a_b[1] - wc[1], a_b[2] - wc[2])
    v_r = (v[0] - c_b[0], v[1] - c_b[1], v[2] - c_b[2])
    speed = math.sqrt(v_r[0] * v_r[0] + v_r[1] * v_r[1] + v_r[2] * v_r[2])

    f_h, m_h, alpha, beta, coef, clamped, non_finite, rud_in = hydrodynamic_loads(prm, surface, v_r, w, delta,
                                                                                  scratch[S_SURFACE:])
    dmx, dmy = damping_moments(prm, speed, w)
    down_b = (rot[6], rot[7], rot[8])
    f_g = gravity_force(prm, down_b)
    f_b, m_b = buoyancy_loads(prm, down_b)
    f_t, m_t, tension, length, ldot = tether_loads(prm, rot, pos, p_dot, w, (vn, ve, vd))
    f_s, m_s, s_normal = seabed_contact_loads(prm, x, rot)
    f_u, m_u, thrust, p_shaft, p_elec, hub_speed, hub_axial_speed = turbine_loads(prm, v_r, w)
    f_i, m_i = inertial_terms(prm, v, w, v_r, a_c)

    b0 = f_h[0] + f_g[0] + f_b[0] + f_t[0] + f_s[0] + f_u[0] + f_i[0]
    b1 = f_h[1] + f_g[1] + f_b[1] + f_t[1] + f_s[1] + f_u[1] + f_i[1]
    b2 = f_h[2] + f_g[2] + f_b[2] + f_t[2] + f_s[2] + f_u[2] + f_i[2]
    b3 = m_h[0] + dmx + m_b[0] + m_t[0] + m_s[0] + m_u[0] + m_i[0]
    b4 = m_h[1] + dmy + m_b[1] + m_t[1] + m_s[1] + m_u[1] + m_i[1]
    b5 = m_h[2] + m_b[2] + m_t[2] + m_s[2] + m_u[2] + m_i[2]
    # nu_dot = M^-1 b: rows 0-2 the velocity's rate, 3-5 the body rates'
    for i in range(6):
        j = P_MASS_MATRIX_INVERSE + 6 * i
        acc = (prm[j] * b0 + prm[j + 1] * b1 + prm[j + 2] * b2
               + prm[j + 3] * b3 + prm[j + 4] * b4 + prm[j + 5] * b5)
        xdot[X_VELOCITY + i if i < 3 else X_RATES + i - 3] = acc
    xdot[X_POSITION] = p_dot[0]
    xdot[X_POSITION + 1] = p_dot[1]
    xdot[X_POSITION + 2] = p_dot[2]
    qd0, qd1, qd2, qd3 = quaternion_rate_t(q0, q1, q2, q3, w[0], w[1], w[2])
    xdot[X_QUATERNION] = qd0
    xdot[X_QUATERNION + 1] = qd1
    xdot[X_QUATERNION + 2] = qd2
    xdot[X_QUATERNION + 3] = qd3

    if want_aux:
        aux[A_TENSION] = tension
        aux[A_TETHER_LENGTH] = length
        aux[A_TETHER_RATE] = ldot
        aux[A_ALPHA] = alpha
        aux[A_BETA] = beta
        aux[A_APPARENT_SPEED] = speed
        aux[A_DYNAMIC_PRESSURE] = 0.5 * prm[P_WATER_DENSITY] * speed * speed
        aux[A_ELECTRICAL_POWER] = p_elec
        aux[A_SHAFT_POWER] = p_shaft
        aux[A_HUB_SPEED] = hub_speed
        aux[A_HUB_AXIAL_SPEED] = hub_axial_speed
        aux[A_TURBINE_THRUST] = thrust
        aux[A_ENVELOPE_CLAMPED] = 1.0 if clamped else 0.0
        aux[A_SURFACE_NON_FINITE_INPUT] = non_finite + 1.0
        aux[A_RUDDER_INPUT] = rud_in
        aux[A_FLOW] = vn
        aux[A_FLOW + 1] = ve
        aux[A_FLOW + 2] = vd
        _put3(aux, A_COEFFICIENTS, coef[0:3], coef[3:6])
        _put3(aux, A_HYDRO, f_h, m_h)
        _put3(aux, A_TETHER, f_t, m_t)
        _put3(aux, A_GRAVITY, f_g, (0.0, 0.0, 0.0))
        _put3(aux, A_BUOYANCY, f_b, m_b)
        _put3(aux, A_TURBINE, f_u, m_u)
        _put3(aux, A_DAMPING, (0.0, 0.0, 0.0), (dmx, dmy, 0.0))
        _put3(aux, A_INERTIAL, f_i, m_i)
        _put3(aux, A_CONTACT, f_s, m_s)
        aux[A_CONTACT_NORMAL] = s_normal


@njit(**JIT_BORROW)
def _put3(aux, k, force, moment):
    aux[k], aux[k + 1], aux[k + 2] = force
    aux[k + 3], aux[k + 4], aux[k + 5] = moment


@njit(**JIT_BORROW)
def rk4_substep(t, x, delta, h, prm, surface, row, modes, site, work, aux, k1_ready):
    """One classical RK4 step of length ``h`` in place, quaternion renormalised afterwards.

    ``work`` has the layout ``W_*`` (``kite_env.plant.layout.RK4_WORK``): its ``W_K1`` block
    receives the first stage; with ``k1_ready`` it already holds ``rhs(t, x, delta)`` (the caller
    evaluated it for the loads) and is not evaluated again.
    """
    k1 = work[W_K1:W_K1 + STATE_SIZE]
    k2 = work[W_K2:W_K2 + STATE_SIZE]
    k3 = work[W_K3:W_K3 + STATE_SIZE]
    k4 = work[W_K4:W_K4 + STATE_SIZE]
    xs = work[W_STAGE_STATE:W_STAGE_STATE + STATE_SIZE]
    sc = work[W_RHS_SCRATCH:]
    if not k1_ready:
        rhs(t, x, delta, prm, surface, row, modes, site, k1, aux, False, sc)
    for i in range(STATE_SIZE):
        xs[i] = x[i] + 0.5 * h * k1[i]
    rhs(t + 0.5 * h, xs, delta, prm, surface, row, modes, site, k2, aux, False, sc)
    for i in range(STATE_SIZE):
        xs[i] = x[i] + 0.5 * h * k2[i]
    rhs(t + 0.5 * h, xs, delta, prm, surface, row, modes, site, k3, aux, False, sc)
    for i in range(STATE_SIZE):
        xs[i] = x[i] + h * k3[i]
    rhs(t + h, xs, delta, prm, surface, row, modes, site, k4, aux, False, sc)
    for i in range(STATE_SIZE):
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    q = X_QUATERNION
    n = math.sqrt(x[q] * x[q] + x[q + 1] * x[q + 1] + x[q + 2] * x[q + 2] + x[q + 3] * x[q + 3])
    for i in range(q, q + 4):
        x[i] /= n


@njit(**JIT_BORROW)
def apparent_speed_t(t, x, row, modes, site, scratch):
    """The apparent flow speed at ``(t, x)``; ``scratch`` as :func:`rhs`'s."""
    q0, q1, q2, q3 = x[X_QUATERNION], x[X_QUATERNION + 1], x[X_QUATERNION + 2], x[X_QUATERNION + 3]
    qn = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_t(q0 / qn, q1 / qn, q2 / qn, q3 / qn)
    site_v, site_t, site_h = site
    p = X_POSITION
    vn, ve, vd, _, _, _ = flow_eval_t(t, x[p], x[p + 1], x[p + 2], 0.0, 0.0, 0.0, row, modes, site_v, site_t, site_h,
                                      scratch)
    ur = x[X_VELOCITY] - (r00 * vn + r10 * ve + r20 * vd)
    vr = x[X_VELOCITY + 1] - (r01 * vn + r11 * ve + r21 * vd)
    wr = x[X_VELOCITY + 2] - (r02 * vn + r12 * ve + r22 * vd)
    return math.sqrt(ur * ur + vr * vr + wr * wr)


@njit(**JIT_BORROW)
def substeps_t(dt, speed, prm):
    """RK4 substeps for a step ``dt`` at apparent speed ``speed``: at most ``P_MAX_SUBSTEP`` long, and short
    enough that ``|lambda| h <= P_STABILITY_MARGIN`` for the stiffest mode, whose rate grows with the
    apparent speed (the damped pitch and roll modes: ``lambda ~ rho S V``)."""
    return max(1, min(substeps_needed_t(dt, speed, prm), MAX_SUBSTEPS))


@njit(**JIT_BORROW)
def substeps_needed_t(dt, speed, prm):
    """The RK4 substeps the rule of :func:`substeps_t` asks for, before its cap of ``MAX_SUBSTEPS``
    (1 at a non-finite speed: the step's state is not finite, and it ends the flight)."""
    if not math.isfinite(speed):
        return 1
    n_tether = math.ceil(dt / prm[P_MAX_SUBSTEP] - 1e-9)
    n_stiff = math.ceil(dt * prm[P_STIFF_RATE_PER_SPEED] * speed / prm[P_STABILITY_MARGIN] - 1e-9)
    return max(n_tether, n_stiff)


@njit(**JIT_BORROW)
def plant_step_one(t, x, delta, dt, prm, surface, row, modes, site, work, aux):
    """Advance one kite's ``x`` by ``dt`` with the rudder held at ``delta``, in the substeps of
    :func:`substeps_t`; ``work`` has the layout ``W_*``."""
    speed = apparent_speed_t(t, x, row, modes, site, work[W_RHS_SCRATCH:])
    plant_step_at(t, x, delta, dt, speed, prm, surface, row, modes, site, work, aux)


@njit(**JIT_BORROW)
def plant_step_at(t, x, delta, dt, speed, prm, surface, row, modes, site, work, aux):
    """:func:`plant_step_one` with the apparent speed at ``(t, x)``, which sets the substeps, given
    (the caller has it from the state's loads or its substep check)."""
    nsub = substeps_t(dt, speed, prm)
    h = dt / nsub
    for s in range(nsub):
        rk4_substep(t + s * h, x, delta, h, prm, surface, row, modes, site, work, aux, False)


@njit(**JIT_BORROW)
def actuator_t(delta, cmd, h, prm):
    """Rudder after ``h`` seconds of a first-order lag towards ``cmd``, rate and deflection limited."""
    lim = prm[P_RUDDER_MAX_DEFLECTION]
    target = min(max(cmd, -lim), lim)
    move = (target - delta) * (1.0 - math.exp(-h / prm[P_RUDDER_TIME_CONSTANT]))
    rate = prm[P_RUDDER_MAX_RATE] * h
    move = min(max(move, -rate), rate)
    return min(max(delta + move, -lim), lim)


@njit(**JIT_BORROW)
def actuated_step_at(t, x, delta, cmd, dt, speed, prm, surface, row, modes, site, work,
                     aux, k1_ready):
    """Advance ``x`` by ``dt`` with the rudder following ``cmd`` through the actuator; returns the
    rudder. Sample and hold: over each substep the rudder stays where it was at the substep's start
    while the actuator moves it towards the command, so a command acts from the next substep
    (with one substep per control period, one period of latency, as a digital autopilot's).
    ``k1_ready``: ``work``'s ``W_K1`` block holds ``rhs(t, x, delta)`` already (see :func:`rk4_substep`);
    ``speed`` is the apparent speed at ``(t, x)``, which sets the substeps (:func:`substeps_t`)."""
    nsub = substeps_t(dt, speed, prm)
    h = dt / nsub
    for s in range(nsub):
        rk4_substep(t + s * h, x, delta, h, prm, surface, row, modes, site, work, aux,
                    k1_ready and s == 0)
        delta = actuator_t(delta, cmd, h, prm)
    return delta


@njit(**JIT_PARALLEL)
def plant_step_batch(t, x, delta, dt, prm, surface, rows, modes, site, work, aux):
    """Advance N kites (``x (N, STATE_SIZE)``, ``t (N,)``, ``delta (N,)``) by ``dt`` in parallel."""
    for i in prange(x.shape[0]):
        plant_step_one(t[i], x[i], delta[i], dt, prm, surface, rows[i], modes[i],
                       site, work[i], aux[i])


@njit(**JIT_BORROW)
def rhs_batch(t, x, delta, prm, surface, rows, modes, site, xdot, aux, work):
    """Derivatives and loads of N kites (serial; for evaluation and tests, not the hot loop)."""
    for i in range(x.shape[0]):
        rhs(t[i], x[i], delta[i], prm, surface, rows[i], modes[i], site,
            xdot[i], aux[i], True, work[i, W_RHS_SCRATCH:])

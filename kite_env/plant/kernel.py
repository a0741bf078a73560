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

Everything here is scalar arithmetic on flat arrays: the design's parameters in ``prm`` (layout
``P_*``), the response surface as a dense tensor, the flow as a parameter row plus its fixed-size
turbulence modes. Nothing is allocated per right-hand side; per-kite scratch comes from the caller.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from kite_env.flow.tidal_flow import flow_eval_t
from kite_env.flow.turbulence import SCRATCH_SIZE
from kite_env.frames import quaternion_rate_t, rotation_t
from kite_env.hydro.surface import BASIS_SLOTS, rudder_angle_of_attack_t, surface_eval_t
from kite_env.plant import contact
from kite_env.plant.rotor import design_point, induction_for_power_t
from kite_env.plant.tether import drag_integral_t

# no fastmath flags: with them LLVM rounds a kernel differently when it compiles it in this process
# and when it loads it from the cache (inlining decides where it contracts and reassociates), so
# results would depend on whether the cache was warm (see _cache and tests/test_determinism.py);
# where vectorising needs a sum reordered, kite_env._numba.simd says so explicitly
_JIT = {"cache": True, "nogil": True}

# --- design parameter layout -------------------------------------------------------------------
P_MINV = 0            # 36, (M_RB + M_A)^-1 row-major
P_MA = 36             # 36, M_A row-major
P_INERTIA = 72        # 9, I_cg row-major
P_MASS = 81
P_MUNK = 82
P_RHO = 83
P_G = 84
P_VOL = 85
P_RB = 86             # 3, centre of volume
P_S, P_B, P_C = 89, 90, 91
P_RT = 92             # 3, tether attachment
P_L0, P_K, P_CTETHER, P_CDD, P_TBREAK = 95, 96, 97, 98, 99
P_RRUD = 100          # 3, rudder position
P_RUDDER_AOA = 103    # 1 if the table's fifth input is the rudder angle of attack
P_CLP, P_CMQ = 104, 105
P_RREF = 106          # 3, table moment reference
P_TAREA, P_CT, P_CP, P_ETA, P_PRATED = 109, 110, 111, 112, 113
P_RTURB = 114         # 3
P_F_HYDRO, P_F_TETHER, P_F_GRAV, P_F_BUOY, P_F_TURB, P_F_DAMP = 117, 118, 119, 120, 121, 122
P_ACT_TAU, P_ACT_RATE, P_ACT_MAX = 123, 124, 125     # rudder actuator
P_H_MAX = 126         # longest substep, s (from the tether's axial period, or given)
P_RATE_PER_SPEED = 127    # stiffest eigenvalue per unit apparent speed, 1/m (0: fixed substep)
P_MARGIN = 128        # |lambda h| allowed to RK4
P_ETA_ROTOR = 129     # the rotor's efficiency on its actuator-disc C_P-C_T curve (kite_env.plant.rotor)
P_F_CONTACT = 130     # seabed contact on
P_CONTACT = 131       # the contact block (layout kite_env.plant.contact.C_*)
P_SIZE = P_CONTACT + contact.BLOCK_SIZE

FORCE_FLAGS = {"hydro": P_F_HYDRO, "tether": P_F_TETHER, "gravity": P_F_GRAV,
               "buoyancy": P_F_BUOY, "turbine": P_F_TURB, "damping": P_F_DAMP, "contact": P_F_CONTACT}

# --- loads (aux) layout ------------------------------------------------------------------------
A_TENSION, A_LENGTH, A_LDOT = 0, 1, 2
A_ALPHA, A_BETA, A_SPEED, A_QBAR = 3, 4, 5, 6
A_POWER, A_POWER_SHAFT, A_HUB_SPEED, A_THRUST = 7, 8, 9, 10
A_CLAMPED, A_RUDDER_INPUT = 11, 12
A_VC = 13             # 3, flow at the kite, NED
A_COEF = 16           # 6, the surface's coefficients
A_HYDRO = 22          # 6 each: force (3) and moment (3), body frame
A_TETHER = 28
A_GRAV = 34
A_BUOY = 40
A_TURB = 46
A_DAMP = 52
A_INERTIAL = 58       # 6: -C_RB nu - C_A nu_r + M_A [a_c; 0]
A_CONTACT = 64        # 6: seabed contact force and moment, body frame
A_CONTACT_NORMAL = 70     # total normal force of the seabed on the kite, N
A_SIZE = 71
LOAD_SOURCES = {"hydro": A_HYDRO, "tether": A_TETHER, "gravity": A_GRAV, "buoyancy": A_BUOY,
                "turbine": A_TURB, "damping": A_DAMP, "contact": A_CONTACT}

# per-kite scratch of one RK4 step: k1..k4, the stage state, then the right-hand side's scratch:
# the flow's (turbulence) and the response surface's
W_RK4 = 5 * 13
S_SURFACE = SCRATCH_SIZE          # offset of the surface's scratch in the right-hand side's


def work_size(n_terms: int) -> int:
    return W_RK4 + S_SURFACE + BASIS_SLOTS + n_terms


# --- force blocks (docs: physics/forces): small kernels that numba inlines into the right-hand side ---
# Vectors travel as 3-tuples and the rotation body -> NED as a 9-tuple, row-major. Numba inlines
# the force blocks into ``rhs`` at its IR level: left to LLVM, they stay calls that pass their
# tuples through memory, 7 % slower per right-hand side (scripts/rhs_cost.py). The small vector
# helpers LLVM inlines by itself; inlining them in numba too adds 9 s to a cold compile for nothing.
_INLINE = {**_JIT, "inline": "always"}


@njit(**_JIT)
def body_to_ned(rot, a):
    """``R a``: a body-frame vector in NED."""
    return (rot[0] * a[0] + rot[1] * a[1] + rot[2] * a[2],
            rot[3] * a[0] + rot[4] * a[1] + rot[5] * a[2],
            rot[6] * a[0] + rot[7] * a[1] + rot[8] * a[2])


@njit(**_JIT)
def ned_to_body(rot, a):
    """``R^T a``: an NED vector in the body frame."""
    return (rot[0] * a[0] + rot[3] * a[1] + rot[6] * a[2],
            rot[1] * a[0] + rot[4] * a[1] + rot[7] * a[2],
            rot[2] * a[0] + rot[5] * a[1] + rot[8] * a[2])


@njit(**_JIT)
def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(**_INLINE)
def hydrodynamic_loads(prm, hcoef, hshape, henv, hspan, v_r, w, delta, scratch):
    """Response-surface force and moment (body frame, at the mass centre) in the apparent flow
    ``v_r``: wind axes to body axes, moments moved from the table's reference point.

    Returns ``(force, moment, alpha, beta, coefficients, clamped, rudder_input)``.
    """
    ur, vr, wr = v_r
    speed = math.sqrt(ur * ur + vr * vr + wr * wr)
    if prm[P_F_HYDRO] == 0.0 or speed <= 1e-9:
        zero = (0.0, 0.0, 0.0)
        return zero, zero, 0.0, 0.0, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0), False, delta
    alpha = math.atan2(wr, ur)
    sb = min(max(vr / speed, -1.0), 1.0)
    beta = math.asin(sb)
    rud_in = delta
    if prm[P_RUDDER_AOA] != 0.0:
        rud_in = rudder_angle_of_attack_t(delta, ur, vr, wr, w[0], w[1], w[2],
                                          prm[P_RRUD], prm[P_RRUD + 1], prm[P_RRUD + 2])
    c0, c1, c2, c3, c4, c5, clamped = surface_eval_t(hcoef, hshape, henv, hspan, alpha, beta, speed, w[2], rud_in,
                                                       scratch)
    # the angles' cosines and sines from the components: cos(alpha) = ur / |(ur, wr)|, cos(beta) =
    # |(ur, wr)| / speed (no library calls)
    in_plane = math.sqrt(ur * ur + wr * wr)
    if in_plane > 0.0:
        ca, sa = ur / in_plane, wr / in_plane
    else:
        ca, sa = 1.0, 0.0
    cb = in_plane / speed
    qs = 0.5 * prm[P_RHO] * speed * speed * prm[P_S]
    # C_wb [-CD, CSF, -CL]
    force = (qs * (-ca * cb * c0 - ca * sb * c2 + sa * c1),
             qs * (-sb * c0 + cb * c2),
             qs * (-sa * cb * c0 - sa * sb * c2 - ca * c1))
    arm = cross((prm[P_RREF], prm[P_RREF + 1], prm[P_RREF + 2]), force)
    moment = (qs * prm[P_B] * c3 + arm[0], qs * prm[P_C] * c4 + arm[1], qs * prm[P_B] * c5 + arm[2])
    return force, moment, alpha, beta, (c0, c1, c2, c3, c4, c5), clamped, rud_in


@njit(**_INLINE)
def damping_moments(prm, speed, w):
    """Artificial roll and pitch damping ``qbar S b Clp (p b / 2V)`` (and ``c Cmq (q c / 2V)``), with
    V including the rotation so that it stays a damping (quadratic in the rate) in slack water."""
    if prm[P_F_DAMP] == 0.0:
        return 0.0, 0.0
    hb = 0.5 * prm[P_B]
    v_damp = math.sqrt(speed * speed + hb * hb * (w[0] * w[0] + w[1] * w[1]))
    k = 0.25 * prm[P_RHO] * prm[P_S] * v_damp
    return k * prm[P_B] * prm[P_B] * prm[P_CLP] * w[0], k * prm[P_C] * prm[P_C] * prm[P_CMQ] * w[1]


@njit(**_INLINE)
def gravity_force(prm, down_b):
    """Weight along NED +z, at the mass centre (no moment); ``down_b`` is NED z in body axes."""
    wg = prm[P_F_GRAV] * prm[P_MASS] * prm[P_G]
    return wg * down_b[0], wg * down_b[1], wg * down_b[2]


@njit(**_INLINE)
def buoyancy_loads(prm, down_b):
    """Buoyancy along NED -z at the centre of volume: force and moment about the mass centre."""
    wb = -prm[P_F_BUOY] * prm[P_RHO] * prm[P_G] * prm[P_VOL]
    force = (wb * down_b[0], wb * down_b[1], wb * down_b[2])
    return force, cross((prm[P_RB], prm[P_RB + 1], prm[P_RB + 2]), force)


@njit(**_INLINE)
def tether_loads(prm, rot, pos, p_dot, w, v_c):
    """Damped string from the swivel (origin) to the attachment point ``r_t``, with the drag of a
    straight tether in the current ``v_c`` (NED) lumped at the kite (:mod:`kite_env.plant.tether`).

    Returns ``(force, moment, tension, length, length_rate)``, force and moment in the body frame.
    """
    r_t = (prm[P_RT], prm[P_RT + 1], prm[P_RT + 2])
    arm = body_to_ned(rot, r_t)
    anchor = (pos[0] + arm[0], pos[1] + arm[1], pos[2] + arm[2])
    length = math.sqrt(anchor[0] * anchor[0] + anchor[1] * anchor[1] + anchor[2] * anchor[2])
    zero = (0.0, 0.0, 0.0)
    if prm[P_F_TETHER] == 0.0 or length <= 1e-9:
        return zero, zero, 0.0, length, 0.0
    e = (anchor[0] / length, anchor[1] / length, anchor[2] / length)
    spin = body_to_ned(rot, cross(w, r_t))
    v_att = (p_dot[0] + spin[0], p_dot[1] + spin[1], p_dot[2] + spin[2])
    ldot = e[0] * v_att[0] + e[1] * v_att[1] + e[2] * v_att[2]
    tension = 0.0
    if length >= prm[P_L0]:
        tension = max(prm[P_K] * (length - prm[P_L0]) + prm[P_CTETHER] * ldot, 0.0)
    fx, fy, fz = -tension * e[0], -tension * e[1], -tension * e[2]
    if prm[P_CDD] > 0.0:
        along = e[0] * v_c[0] + e[1] * v_c[1] + e[2] * v_c[2]
        b = (v_c[0] - along * e[0], v_c[1] - along * e[1], v_c[2] - along * e[2])
        a = (v_att[0] - ldot * e[0], v_att[1] - ldot * e[1], v_att[2] - ldot * e[2])
        ix, iy, iz = drag_integral_t(a, b)
        kd = -0.5 * prm[P_RHO] * prm[P_CDD] * length
        fx += kd * ix
        fy += kd * iy
        fz += kd * iz
    force = ned_to_body(rot, (fx, fy, fz))
    return force, cross(r_t, force), tension, length, ldot


@njit(**_INLINE)
def turbine_loads(prm, v_r, w):
    """Turbine in drag mode: thrust ``1/2 rho A C_T V^2`` against the apparent flow at the hub and
    shaft power ``1/2 rho A C_P V^3``; above rated the rotor sheds load along its actuator-disc
    curve (:mod:`kite_env.plant.rotor`) until the shaft power is ``P_rated / eta_gen``.

    Returns ``(force, moment, thrust, shaft_power, electrical_power, hub_speed)``.
    """
    zero = (0.0, 0.0, 0.0)
    if prm[P_F_TURB] == 0.0 or prm[P_TAREA] <= 0.0:
        return zero, zero, 0.0, 0.0, 0.0, 0.0
    r_hub = (prm[P_RTURB], prm[P_RTURB + 1], prm[P_RTURB + 2])
    spin = cross(w, r_hub)
    vh = (v_r[0] + spin[0], v_r[1] + spin[1], v_r[2] + spin[2])
    hub_speed = math.sqrt(vh[0] * vh[0] + vh[1] * vh[1] + vh[2] * vh[2])
    disc = 0.5 * prm[P_RHO] * prm[P_TAREA] * hub_speed * hub_speed          # dynamic pressure x area
    ct = prm[P_CT]
    p_shaft = disc * hub_speed * prm[P_CP]
    p_max = prm[P_PRATED] / prm[P_ETA]
    if p_shaft > p_max:
        a = induction_for_power_t(p_max / (disc * hub_speed * prm[P_ETA_ROTOR]))
        ct = 4.0 * a * (1.0 - a)
        p_shaft = p_max
    thrust = disc * ct
    k = -thrust / hub_speed if hub_speed > 0.0 else 0.0
    force = (k * vh[0], k * vh[1], k * vh[2])
    return force, cross(r_hub, force), thrust, p_shaft, prm[P_ETA] * p_shaft, hub_speed


@njit(**_JIT)
def added_mass_times(prm, k0, a, b):
    """Rows ``k0 .. k0+2`` of ``M_A`` times the 6-vector ``[a; b]``."""
    k = P_MA + 6 * k0
    return (prm[k] * a[0] + prm[k + 1] * a[1] + prm[k + 2] * a[2]
            + prm[k + 3] * b[0] + prm[k + 4] * b[1] + prm[k + 5] * b[2],
            prm[k + 6] * a[0] + prm[k + 7] * a[1] + prm[k + 8] * a[2]
            + prm[k + 9] * b[0] + prm[k + 10] * b[1] + prm[k + 11] * b[2],
            prm[k + 12] * a[0] + prm[k + 13] * a[1] + prm[k + 14] * a[2]
            + prm[k + 15] * b[0] + prm[k + 16] * b[1] + prm[k + 17] * b[2])


@njit(**_JIT)
def added_mass_linear(prm, k0, a):
    """Rows ``k0 .. k0+2`` of ``M_A`` times ``[a; 0]``."""
    k = P_MA + 6 * k0
    return (prm[k] * a[0] + prm[k + 1] * a[1] + prm[k + 2] * a[2],
            prm[k + 6] * a[0] + prm[k + 7] * a[1] + prm[k + 8] * a[2],
            prm[k + 12] * a[0] + prm[k + 13] * a[1] + prm[k + 14] * a[2])


@njit(**_INLINE)
def inertial_terms(prm, v, w, v_r, a_c):
    """``-C_RB(nu) nu - C_A(nu_r) nu_r + M_A [a_c; 0]`` (force, moment), Kirchhoff's form of C_A
    with the Munk entries zeroed when the table carries the Munk moment."""
    m = prm[P_MASS]
    i0 = P_INERTIA
    iw = (prm[i0] * w[0] + prm[i0 + 1] * w[1] + prm[i0 + 2] * w[2],
          prm[i0 + 3] * w[0] + prm[i0 + 4] * w[1] + prm[i0 + 5] * w[2],
          prm[i0 + 6] * w[0] + prm[i0 + 7] * w[1] + prm[i0 + 8] * w[2])
    wv = cross(w, v)
    wiw = cross(w, iw)
    a1 = added_mass_times(prm, 0, v_r, w)
    a2 = added_mass_times(prm, 3, v_r, w)
    a1w = cross(a1, w)
    a1v = cross(a1, v_r)
    a2w = cross(a2, w)
    g0 = -m * wv[0] + a1w[0]
    g1 = -m * wv[1] + a1w[1]
    g2 = -m * wv[2] + a1w[2]
    g3 = -wiw[0] + a1v[0] + a2w[0]
    g4 = -wiw[1] + a1v[1] + a2w[1]
    g5 = -wiw[2] + a1v[2] + a2w[2]
    if prm[P_MUNK] != 0.0:
        # restore the zeroed entries of C_A (they were subtracted above with the full C_A)
        ur, vr, wr = v_r
        p, q, r = w
        g0 += a1[2] * q - a1[1] * r
        g1 += a1[0] * r
        g2 += -a1[0] * q
        g4 += -a1[2] * ur + a1[0] * wr
        g5 += a1[1] * ur - a1[0] * vr
    fa = added_mass_linear(prm, 0, a_c)
    ma = added_mass_linear(prm, 3, a_c)
    return (g0 + fa[0], g1 + fa[1], g2 + fa[2]), (g3 + ma[0], g4 + ma[1], g5 + ma[2])


@njit(**_INLINE)
def seabed_contact_loads(prm, x, rot):
    """Seabed contact (:mod:`kite_env.plant.contact`): stiff, damped normal forces with Coulomb friction
    at the kite's lowest points and the tether's touchdown; force and moment (body frame, about the
    mass centre) and the total normal force."""
    if prm[P_F_CONTACT] == 0.0:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0
    fx, fy, fz, mx, my, mz, normal = contact.contact_t(x, rot[0], rot[1], rot[2], rot[3], rot[4], rot[5], rot[6],
                                                       rot[7], rot[8], prm, P_CONTACT)
    return (fx, fy, fz), (mx, my, mz), normal


@njit(**_JIT)
def rhs(t, x, delta, prm, hcoef, hshape, henv, hspan, row, modes, sv, st, sh, xdot, aux, want_aux, scratch):
    """State derivative ``xdot`` (13) at ``(t, x)`` with rudder ``delta`` (rad); loads into ``aux``;
    ``scratch`` is ``work[W_RK4:]``."""
    v = (x[0], x[1], x[2])
    pos = (x[3], x[4], x[5])
    w = (x[6], x[7], x[8])
    qn = math.sqrt(x[9] * x[9] + x[10] * x[10] + x[11] * x[11] + x[12] * x[12])
    rot = rotation_t(x[9] / qn, x[10] / qn, x[11] / qn, x[12] / qn)
    p_dot = body_to_ned(rot, v)

    # flow at the kite in body axes, its rate along the path seen from the rotating body, the
    # apparent flow
    vn, ve, vd, an, ae, ad = flow_eval_t(t, pos[0], pos[1], pos[2], p_dot[0], p_dot[1], p_dot[2], row, modes,
                                         sv, st, sh, scratch)
    c_b = ned_to_body(rot, (vn, ve, vd))
    a_b = ned_to_body(rot, (an, ae, ad))
    wc = cross(w, c_b)
    a_c = (a_b[0] - wc[0], a_b[1] - wc[1], a_b[2] - wc[2])
    v_r = (v[0] - c_b[0], v[1] - c_b[1], v[2] - c_b[2])
    speed = math.sqrt(v_r[0] * v_r[0] + v_r[1] * v_r[1] + v_r[2] * v_r[2])

    f_h, m_h, alpha, beta, coef, clamped, rud_in = hydrodynamic_loads(prm, hcoef, hshape, henv, hspan, v_r, w, delta,
                                                                      scratch[S_SURFACE:])
    dmx, dmy = damping_moments(prm, speed, w)
    down_b = (rot[6], rot[7], rot[8])
    f_g = gravity_force(prm, down_b)
    f_b, m_b = buoyancy_loads(prm, down_b)
    f_t, m_t, tension, length, ldot = tether_loads(prm, rot, pos, p_dot, w, (vn, ve, vd))
    f_s, m_s, s_normal = seabed_contact_loads(prm, x, rot)
    f_u, m_u, thrust, p_shaft, p_elec, hub_speed = turbine_loads(prm, v_r, w)
    f_i, m_i = inertial_terms(prm, v, w, v_r, a_c)

    b0 = f_h[0] + f_g[0] + f_b[0] + f_t[0] + f_s[0] + f_u[0] + f_i[0]
    b1 = f_h[1] + f_g[1] + f_b[1] + f_t[1] + f_s[1] + f_u[1] + f_i[1]
    b2 = f_h[2] + f_g[2] + f_b[2] + f_t[2] + f_s[2] + f_u[2] + f_i[2]
    b3 = m_h[0] + dmx + m_b[0] + m_t[0] + m_s[0] + m_u[0] + m_i[0]
    b4 = m_h[1] + dmy + m_b[1] + m_t[1] + m_s[1] + m_u[1] + m_i[1]
    b5 = m_h[2] + m_b[2] + m_t[2] + m_s[2] + m_u[2] + m_i[2]
    for i in range(6):
        j = P_MINV + 6 * i
        acc = (prm[j] * b0 + prm[j + 1] * b1 + prm[j + 2] * b2
               + prm[j + 3] * b3 + prm[j + 4] * b4 + prm[j + 5] * b5)
        xdot[i if i < 3 else i + 3] = acc
    xdot[3] = p_dot[0]
    xdot[4] = p_dot[1]
    xdot[5] = p_dot[2]
    qd0, qd1, qd2, qd3 = quaternion_rate_t(x[9], x[10], x[11], x[12], w[0], w[1], w[2])
    xdot[9] = qd0
    xdot[10] = qd1
    xdot[11] = qd2
    xdot[12] = qd3

    if want_aux:
        aux[A_TENSION] = tension
        aux[A_LENGTH] = length
        aux[A_LDOT] = ldot
        aux[A_ALPHA] = alpha
        aux[A_BETA] = beta
        aux[A_SPEED] = speed
        aux[A_QBAR] = 0.5 * prm[P_RHO] * speed * speed
        aux[A_POWER] = p_elec
        aux[A_POWER_SHAFT] = p_shaft
        aux[A_HUB_SPEED] = hub_speed
        aux[A_THRUST] = thrust
        aux[A_CLAMPED] = 1.0 if clamped else 0.0
        aux[A_RUDDER_INPUT] = rud_in
        aux[A_VC] = vn
        aux[A_VC + 1] = ve
        aux[A_VC + 2] = vd
        _put3(aux, A_COEF, coef[0:3], coef[3:6])
        _put3(aux, A_HYDRO, f_h, m_h)
        _put3(aux, A_TETHER, f_t, m_t)
        _put3(aux, A_GRAV, f_g, (0.0, 0.0, 0.0))
        _put3(aux, A_BUOY, f_b, m_b)
        _put3(aux, A_TURB, f_u, m_u)
        _put3(aux, A_DAMP, (0.0, 0.0, 0.0), (dmx, dmy, 0.0))
        _put3(aux, A_INERTIAL, f_i, m_i)
        _put3(aux, A_CONTACT, f_s, m_s)
        aux[A_CONTACT_NORMAL] = s_normal


@njit(**_JIT)
def _put3(aux, k, force, moment):
    aux[k], aux[k + 1], aux[k + 2] = force
    aux[k + 3], aux[k + 4], aux[k + 5] = moment


@njit(**_JIT)
def rk4_substep(t, x, delta, h, prm, hcoef, hshape, henv, hspan, row, modes, sv, st, sh, work, aux, k1_ready):
    """One classical RK4 step of length ``h`` in place, quaternion renormalised afterwards.

    ``work[0:13]`` receives the first stage; with ``k1_ready`` it already holds ``rhs(t, x, delta)``
    (the caller evaluated it for the loads) and is not evaluated again.
    """
    k1 = work[0:13]
    k2 = work[13:26]
    k3 = work[26:39]
    k4 = work[39:52]
    xs = work[52:65]
    sc = work[W_RK4:]
    if not k1_ready:
        rhs(t, x, delta, prm, hcoef, hshape, henv, hspan, row, modes, sv, st, sh, k1, aux, False, sc)
    for i in range(13):
        xs[i] = x[i] + 0.5 * h * k1[i]
    rhs(t + 0.5 * h, xs, delta, prm, hcoef, hshape, henv, hspan, row, modes, sv, st, sh, k2, aux, False, sc)
    for i in range(13):
        xs[i] = x[i] + 0.5 * h * k2[i]
    rhs(t + 0.5 * h, xs, delta, prm, hcoef, hshape, henv, hspan, row, modes, sv, st, sh, k3, aux, False, sc)
    for i in range(13):
        xs[i] = x[i] + h * k3[i]
    rhs(t + h, xs, delta, prm, hcoef, hshape, henv, hspan, row, modes, sv, st, sh, k4, aux, False, sc)
    for i in range(13):
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    n = math.sqrt(x[9] * x[9] + x[10] * x[10] + x[11] * x[11] + x[12] * x[12])
    for i in range(9, 13):
        x[i] /= n


@njit(**_JIT)
def apparent_speed_t(t, x, row, modes, sv, st, sh, scratch):
    """The apparent flow speed at ``(t, x)``; ``scratch`` as :func:`rhs`'s."""
    qn = math.sqrt(x[9] * x[9] + x[10] * x[10] + x[11] * x[11] + x[12] * x[12])
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_t(x[9] / qn, x[10] / qn, x[11] / qn, x[12] / qn)
    vn, ve, vd, _, _, _ = flow_eval_t(t, x[3], x[4], x[5], 0.0, 0.0, 0.0, row, modes, sv, st, sh, scratch)
    ur = x[0] - (r00 * vn + r10 * ve + r20 * vd)
    vr = x[1] - (r01 * vn + r11 * ve + r21 * vd)
    wr = x[2] - (r02 * vn + r12 * ve + r22 * vd)
    return math.sqrt(ur * ur + vr * vr + wr * wr)


@njit(**_JIT)
def substeps_t(dt, speed, prm):
    """RK4 substeps for a step ``dt`` at apparent speed ``speed``: at most ``P_H_MAX`` long, and short
    enough that ``|lambda| h <= P_MARGIN`` for the stiffest mode, whose rate grows with the
    apparent speed (the damped pitch and roll modes: ``lambda ~ rho S V``)."""
    n_tether = math.ceil(dt / prm[P_H_MAX] - 1e-9)
    n_stiff = math.ceil(dt * prm[P_RATE_PER_SPEED] * speed / prm[P_MARGIN] - 1e-9)
    n = max(n_tether, n_stiff)
    return max(1, min(n, 1000)) if math.isfinite(speed) else 1


@njit(**_JIT)
def plant_step_one(t, x, delta, dt, prm, hcoef, hshape, henv, hspan, row, modes, sv, st, sh, work, aux):
    nsub = substeps_t(dt, apparent_speed_t(t, x, row, modes, sv, st, sh, work[W_RK4:]), prm)
    h = dt / nsub
    for s in range(nsub):
        rk4_substep(t + s * h, x, delta, h, prm, hcoef, hshape, henv, hspan, row, modes, sv, st, sh, work, aux, False)


@njit(**_JIT)
def actuator_t(delta, cmd, h, prm):
    """Rudder after ``h`` seconds of a first-order lag towards ``cmd``, rate and deflection limited."""
    lim = prm[P_ACT_MAX]
    target = min(max(cmd, -lim), lim)
    move = (target - delta) * (1.0 - math.exp(-h / prm[P_ACT_TAU]))
    rate = prm[P_ACT_RATE] * h
    move = min(max(move, -rate), rate)
    return min(max(delta + move, -lim), lim)


@njit(**_JIT)
def actuated_step_one(t, x, delta, cmd, dt, prm, hcoef, hshape, henv, hspan, row, modes, sv, st, sh, work, aux,
                      k1_ready):
    speed = apparent_speed_t(t, x, row, modes, sv, st, sh, work[W_RK4:])
    return actuated_step_at(t, x, delta, cmd, dt, speed, prm, hcoef, hshape, henv, hspan, row, modes, sv, st, sh,
                            work, aux, k1_ready)


@njit(**_JIT)
def actuated_step_at(t, x, delta, cmd, dt, speed, prm, hcoef, hshape, henv, hspan, row, modes, sv, st, sh, work,
                     aux, k1_ready):
    """Advance ``x`` by ``dt`` with the rudder following ``cmd`` through the actuator; returns the
    rudder. Sample and hold: over each substep the rudder stays where it was at the substep's start
    while the actuator moves it towards the command, so a command acts from the next substep
    (with one substep per control period, one period of latency, as a digital autopilot's).
    ``k1_ready``: ``work[0:13]`` holds ``rhs(t, x, delta)`` already (see :func:`rk4_substep`);
    ``speed`` is the apparent speed at ``(t, x)``, which sets the substeps (:func:`substeps_t`)."""
    nsub = substeps_t(dt, speed, prm)
    h = dt / nsub
    for s in range(nsub):
        rk4_substep(t + s * h, x, delta, h, prm, hcoef, hshape, henv, hspan, row, modes, sv, st, sh, work, aux,
                    k1_ready and s == 0)
        delta = actuator_t(delta, cmd, h, prm)
    return delta


@njit(cache=True, nogil=True, parallel=True)
def plant_step_batch(t, x, delta, dt, prm, hcoef, hshape, henv, hspan, rows, modes, sv, st, sh, work, aux):
    """Advance N kites (``x (N, 13)``, ``t (N,)``, ``delta (N,)``) by ``dt`` in parallel."""
    for i in prange(x.shape[0]):
        plant_step_one(t[i], x[i], delta[i], dt, prm, hcoef, hshape, henv, hspan, rows[i], modes[i],
                       sv, st, sh, work[i], aux[i])


@njit(**_JIT)
def rhs_batch(t, x, delta, prm, hcoef, hshape, henv, hspan, rows, modes, sv, st, sh, xdot, aux, work):
    """Derivatives and loads of N kites (serial; for evaluation and tests, not the hot loop)."""
    for i in range(x.shape[0]):
        rhs(t[i], x[i], delta[i], prm, hcoef, hshape, henv, hspan, rows[i], modes[i], sv, st, sh,
            xdot[i], aux[i], True, work[i, W_RK4:])


def pack_parameters(design, forces, h_max_s: float = math.inf, rate_per_speed: float = 0.0,
                    margin: float = 2.0) -> np.ndarray:
    """The design's parameters in the ``P_*`` layout, with the enabled force sources and the substep
    rule (:func:`substeps_t`)."""
    prm = np.zeros(P_SIZE)
    prm[P_MINV:P_MINV + 36] = np.linalg.inv(design.mass_matrix).ravel()
    prm[P_MA:P_MA + 36] = design.added_mass.ravel()
    prm[P_INERTIA:P_INERTIA + 9] = design.inertia_kg_m2.ravel()
    prm[P_MASS] = design.mass_kg
    prm[P_MUNK] = 1.0 if design.munk_in_coefficients else 0.0
    prm[P_RHO] = design.water_density_kg_m3
    prm[P_G] = design.gravity_m_s2
    prm[P_VOL] = design.volume_m3
    prm[P_RB:P_RB + 3] = design.centre_of_volume_m
    prm[P_S] = design.reference_area_m2
    prm[P_B] = design.reference_span_m
    prm[P_C] = design.reference_chord_m
    te = design.tether
    prm[P_RT:P_RT + 3] = te.attachment_m
    prm[P_L0] = te.length_m
    prm[P_K] = te.stiffness_n_per_m
    prm[P_CTETHER] = te.damping_n_s_per_m
    prm[P_CDD] = te.drag_coefficient * te.diameter_m if te.lumped_drag else 0.0
    prm[P_TBREAK] = te.breaking_load_n
    prm[P_RRUD:P_RRUD + 3] = design.rudder.position_m
    prm[P_RUDDER_AOA] = 1.0 if design.hydro.rudder_input == "angle_of_attack" else 0.0
    prm[P_CLP] = design.damping.roll_clp
    prm[P_CMQ] = design.damping.pitch_cmq
    prm[P_RREF:P_RREF + 3] = design.hydro_moment_reference_m
    tu = design.turbine
    prm[P_TAREA] = tu.disc_area_m2
    prm[P_CT] = tu.thrust_coefficient
    prm[P_CP] = tu.power_coefficient
    prm[P_ETA] = tu.generator_efficiency
    prm[P_PRATED] = tu.rated_power_w
    prm[P_RTURB:P_RTURB + 3] = tu.position_m
    if tu.disc_area_m2 > 0.0:
        prm[P_ETA_ROTOR] = design_point(tu.thrust_coefficient, tu.power_coefficient)[1]
    for name, idx in FORCE_FLAGS.items():
        prm[idx] = 1.0 if name in forces else 0.0
    prm[P_ACT_TAU] = design.rudder.time_constant_s
    prm[P_ACT_RATE] = design.rudder.max_rate_rad_s
    prm[P_ACT_MAX] = design.rudder.max_deflection_rad
    prm[P_H_MAX] = h_max_s
    prm[P_RATE_PER_SPEED] = rate_per_speed
    prm[P_MARGIN] = margin
    if design.contact is not None:
        prm[P_CONTACT:P_SIZE] = contact.pack_contact(design.contact)
    else:
        prm[P_F_CONTACT] = 0.0
    return prm

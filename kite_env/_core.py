"""The compiled physics core: one right-hand side, RK4, batched over kites (DESIGN.md 4, 5).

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
``P_*``), the response surface as a dense tensor, the flow as a parameter row plus turbulence
knots. Nothing is allocated per right-hand side; per-kite scratch comes from the caller.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from kite_env import contact
from kite_env.flow import flow_eval_t
from kite_env.frames import quaternion_rate_t, rotation_t
from kite_env.hydro import rudder_angle_of_attack_t, surface_eval_t

FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}   # no nnan/ninf: finiteness is checked
_JIT = {"cache": True, "nogil": True, "fastmath": FASTMATH}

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
P_F_CONTACT = 129     # seabed contact on
P_CONTACT = 130       # the contact block (layout kite_env.contact.C_*)
P_SIZE = P_CONTACT + contact.BLOCK_SIZE

FORCE_FLAGS = {"hydro": P_F_HYDRO, "tether": P_F_TETHER, "gravity": P_F_GRAV,
               "buoyancy": P_F_BUOY, "turbine": P_F_TURB, "damping": P_F_DAMP, "contact": P_F_CONTACT}

# --- loads (aux) layout ------------------------------------------------------------------------
A_TENSION, A_LENGTH, A_LDOT = 0, 1, 2
A_ALPHA, A_BETA, A_SPEED, A_QBAR = 3, 4, 5, 6
A_POWER, A_POWER_SHAFT, A_HUB_SPEED = 7, 8, 9
A_CLAMPED, A_RUDDER_INPUT = 10, 11
A_VC = 12             # 3, flow at the kite, NED
A_COEF = 15           # 6, the surface's coefficients
A_HYDRO = 21          # 6 each: force (3) and moment (3), body frame
A_TETHER = 27
A_GRAV = 33
A_BUOY = 39
A_TURB = 45
A_DAMP = 51
A_INERTIAL = 57       # 6: -C_RB nu - C_A nu_r + M_A [a_c; 0]
A_CONTACT = 63        # 6: seabed contact force and moment, body frame
A_CONTACT_NORMAL = 69     # total normal force of the seabed on the kite, N
A_SIZE = 70
LOAD_SOURCES = {"hydro": A_HYDRO, "tether": A_TETHER, "gravity": A_GRAV, "buoyancy": A_BUOY,
                "turbine": A_TURB, "damping": A_DAMP, "contact": A_CONTACT}

# per-kite scratch of one RK4 step: k1..k4, the stage state, then the surface's scratch
W_RK4 = 5 * 13


def work_size(n_terms: int) -> int:
    return W_RK4 + 20 + n_terms


@njit(**_JIT)
def rhs(t, x, delta, prm, hcoef, hshape, henv, hspan, row, knots, sv, st, sh, xdot, aux, want_aux, scratch):
    """State derivative ``xdot`` (13) at ``(t, x)`` with rudder ``delta`` (rad); loads into ``aux``."""
    u, v, w = x[0], x[1], x[2]
    p, q, r = x[6], x[7], x[8]
    qn = math.sqrt(x[9] * x[9] + x[10] * x[10] + x[11] * x[11] + x[12] * x[12])
    e0, e1, e2, e3 = x[9] / qn, x[10] / qn, x[11] / qn, x[12] / qn
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_t(e0, e1, e2, e3)

    # kinematics
    pdx = r00 * u + r01 * v + r02 * w
    pdy = r10 * u + r11 * v + r12 * w
    pdz = r20 * u + r21 * v + r22 * w

    # flow at the kite, in body axes, and its rate along the path
    vn, ve, vd, vn_t, ve_t, vd_t, vn_h, ve_h, vd_h = flow_eval_t(t, x[5], row, knots, sv, st, sh)
    hdot = -pdz
    an = vn_t + vn_h * hdot
    ae = ve_t + ve_h * hdot
    ad = vd_t + vd_h * hdot
    cbx = r00 * vn + r10 * ve + r20 * vd
    cby = r01 * vn + r11 * ve + r21 * vd
    cbz = r02 * vn + r12 * ve + r22 * vd
    ur, vr, wr = u - cbx, v - cby, w - cbz
    speed = math.sqrt(ur * ur + vr * vr + wr * wr)

    fx = fy = fz = mx = my = mz = 0.0

    # hydrodynamics (response surface), wind axes -> body axes
    alpha = 0.0
    beta = 0.0
    qbar = 0.5 * prm[P_RHO] * speed * speed
    c0 = c1 = c2 = c3 = c4 = c5 = 0.0
    clamped = False
    rud_in = delta
    hfx = hfy = hfz = hmx = hmy = hmz = 0.0
    if prm[P_F_HYDRO] != 0.0 and speed > 1e-9:
        alpha = math.atan2(wr, ur)
        sb = vr / speed
        if sb > 1.0:
            sb = 1.0
        elif sb < -1.0:
            sb = -1.0
        beta = math.asin(sb)
        if prm[P_RUDDER_AOA] != 0.0:
            rud_in = rudder_angle_of_attack_t(delta, ur, vr, wr, p, q, r, prm[P_RRUD], prm[P_RRUD + 1], prm[P_RRUD + 2])
        c0, c1, c2, c3, c4, c5, clamped = surface_eval_t(hcoef, hshape, henv, hspan, alpha, beta, speed, r, rud_in,
                                                           scratch)
        ca, sa = math.cos(alpha), math.sin(alpha)
        cb = math.sqrt(1.0 - sb * sb)
        qs = qbar * prm[P_S]
        # C_wb [-CD, CSF, -CL]
        hfx = qs * (-ca * cb * c0 - ca * sb * c2 + sa * c1)
        hfy = qs * (-sb * c0 + cb * c2)
        hfz = qs * (-sa * cb * c0 - sa * sb * c2 - ca * c1)
        rx, ry, rz = prm[P_RREF], prm[P_RREF + 1], prm[P_RREF + 2]
        hmx = qs * prm[P_B] * c3 + ry * hfz - rz * hfy
        hmy = qs * prm[P_C] * c4 + rz * hfx - rx * hfz
        hmz = qs * prm[P_B] * c5 + rx * hfy - ry * hfx
    fx += hfx
    fy += hfy
    fz += hfz
    mx += hmx
    my += hmy
    mz += hmz

    # artificial roll and pitch damping: qbar S b Clp (p b / 2V), with V including rotation so
    # that it stays a damping (quadratic in the rate) in slack water
    dmx = dmy = 0.0
    if prm[P_F_DAMP] != 0.0:
        hb = 0.5 * prm[P_B]
        vd_speed = math.sqrt(speed * speed + hb * hb * (p * p + q * q))
        k = 0.25 * prm[P_RHO] * prm[P_S] * vd_speed
        dmx = k * prm[P_B] * prm[P_B] * prm[P_CLP] * p
        dmy = k * prm[P_C] * prm[P_C] * prm[P_CMQ] * q
    mx += dmx
    my += dmy

    # gravity (at the mass centre) and buoyancy (at the centre of volume), along NED z
    wg = prm[P_F_GRAV] * prm[P_MASS] * prm[P_G]
    gfx, gfy, gfz = wg * r20, wg * r21, wg * r22
    wb = -prm[P_F_BUOY] * prm[P_RHO] * prm[P_G] * prm[P_VOL]
    bfx, bfy, bfz = wb * r20, wb * r21, wb * r22
    bx, by, bz = prm[P_RB], prm[P_RB + 1], prm[P_RB + 2]
    bmx = by * bfz - bz * bfy
    bmy = bz * bfx - bx * bfz
    bmz = bx * bfy - by * bfx
    fx += gfx + bfx
    fy += gfy + bfy
    fz += gfz + bfz
    mx += bmx
    my += bmy
    mz += bmz

    # --- seabed contact (kite_env.contact): normal force and friction at the kite's lowest points
    sfx = sfy = sfz = smx = smy = smz = s_normal = 0.0
    if prm[P_F_CONTACT] != 0.0:
        sfx, sfy, sfz, smx, smy, smz, s_normal = contact.contact_t(x, r00, r01, r02, r10, r11, r12, r20, r21, r22,
                                                                   prm, P_CONTACT)
    fx += sfx
    fy += sfy
    fz += sfz
    mx += smx
    my += smy
    mz += smz
    # --- end of seabed contact

    # tether: damped spring from the swivel (origin) to the attachment point, a string
    tx, ty, tz = prm[P_RT], prm[P_RT + 1], prm[P_RT + 2]
    anx = x[3] + r00 * tx + r01 * ty + r02 * tz
    any_ = x[4] + r10 * tx + r11 * ty + r12 * tz
    anz = x[5] + r20 * tx + r21 * ty + r22 * tz
    length = math.sqrt(anx * anx + any_ * any_ + anz * anz)
    tension = 0.0
    ldot = 0.0
    tfx = tfy = tfz = tmx = tmy = tmz = 0.0
    if prm[P_F_TETHER] != 0.0 and length > 1e-9:
        ex, ey, ez = anx / length, any_ / length, anz / length
        wrx = q * tz - r * ty                       # w x r_t (body)
        wry = r * tx - p * tz
        wrz = p * ty - q * tx
        vax = pdx + r00 * wrx + r01 * wry + r02 * wrz
        vay = pdy + r10 * wrx + r11 * wry + r12 * wrz
        vaz = pdz + r20 * wrx + r21 * wry + r22 * wrz
        ldot = ex * vax + ey * vay + ez * vaz
        if length >= prm[P_L0]:
            tension = prm[P_K] * (length - prm[P_L0]) + prm[P_CTETHER] * ldot
            if tension < 0.0:
                tension = 0.0
        fnx, fny, fnz = -tension * ex, -tension * ey, -tension * ez
        if prm[P_CDD] > 0.0:
            # drag of a straight tether lumped at the kite (1/4 rule): apparent velocity of the
            # attachment point normal to the tether
            gx, gy, gz = ur + wrx, vr + wry, wr + wrz
            rvx = r00 * gx + r01 * gy + r02 * gz
            rvy = r10 * gx + r11 * gy + r12 * gz
            rvz = r20 * gx + r21 * gy + r22 * gz
            along = rvx * ex + rvy * ey + rvz * ez
            nx, ny, nz = rvx - along * ex, rvy - along * ey, rvz - along * ez
            vn_perp = math.sqrt(nx * nx + ny * ny + nz * nz)
            kd = -0.125 * prm[P_RHO] * prm[P_CDD] * length * vn_perp
            fnx += kd * nx
            fny += kd * ny
            fnz += kd * nz
        tfx = r00 * fnx + r10 * fny + r20 * fnz
        tfy = r01 * fnx + r11 * fny + r21 * fnz
        tfz = r02 * fnx + r12 * fny + r22 * fnz
        tmx = ty * tfz - tz * tfy
        tmy = tz * tfx - tx * tfz
        tmz = tx * tfy - ty * tfx
    fx += tfx
    fy += tfy
    fz += tfz
    mx += tmx
    my += tmy
    mz += tmz

    # turbine in drag mode: thrust against the apparent flow at the hub, power capped at rated
    ufx = ufy = ufz = umx = umy = umz = 0.0
    hub_speed = 0.0
    p_shaft = 0.0
    p_elec = 0.0
    if prm[P_F_TURB] != 0.0 and prm[P_TAREA] > 0.0:
        hx, hy, hz = prm[P_RTURB], prm[P_RTURB + 1], prm[P_RTURB + 2]
        vhx = ur + q * hz - r * hy
        vhy = vr + r * hx - p * hz
        vhz = wr + p * hy - q * hx
        hub_speed = math.sqrt(vhx * vhx + vhy * vhy + vhz * vhz)
        kt = -0.5 * prm[P_RHO] * prm[P_TAREA] * prm[P_CT] * hub_speed
        ufx, ufy, ufz = kt * vhx, kt * vhy, kt * vhz
        umx = hy * ufz - hz * ufy
        umy = hz * ufx - hx * ufz
        umz = hx * ufy - hy * ufx
        p_shaft = 0.5 * prm[P_RHO] * prm[P_TAREA] * prm[P_CP] * hub_speed * hub_speed * hub_speed
        p_elec = min(prm[P_ETA] * p_shaft, prm[P_PRATED])
    fx += ufx
    fy += ufy
    fz += ufz
    mx += umx
    my += umy
    mz += umz

    # inertial terms: -C_RB(nu) nu - C_A(nu_r) nu_r + M_A [a_c; 0]
    m = prm[P_MASS]
    i0 = P_INERTIA
    iwx = prm[i0] * p + prm[i0 + 1] * q + prm[i0 + 2] * r
    iwy = prm[i0 + 3] * p + prm[i0 + 4] * q + prm[i0 + 5] * r
    iwz = prm[i0 + 6] * p + prm[i0 + 7] * q + prm[i0 + 8] * r
    g0 = -m * (q * w - r * v)
    g1 = -m * (r * u - p * w)
    g2 = -m * (p * v - q * u)
    g3 = -(q * iwz - r * iwy)
    g4 = -(r * iwx - p * iwz)
    g5 = -(p * iwy - q * iwx)
    a = P_MA
    a1x = prm[a] * ur + prm[a + 1] * vr + prm[a + 2] * wr + prm[a + 3] * p + prm[a + 4] * q + prm[a + 5] * r
    a1y = prm[a + 6] * ur + prm[a + 7] * vr + prm[a + 8] * wr + prm[a + 9] * p + prm[a + 10] * q + prm[a + 11] * r
    a1z = prm[a + 12] * ur + prm[a + 13] * vr + prm[a + 14] * wr + prm[a + 15] * p + prm[a + 16] * q + prm[a + 17] * r
    a2x = prm[a + 18] * ur + prm[a + 19] * vr + prm[a + 20] * wr + prm[a + 21] * p + prm[a + 22] * q + prm[a + 23] * r
    a2y = prm[a + 24] * ur + prm[a + 25] * vr + prm[a + 26] * wr + prm[a + 27] * p + prm[a + 28] * q + prm[a + 29] * r
    a2z = prm[a + 30] * ur + prm[a + 31] * vr + prm[a + 32] * wr + prm[a + 33] * p + prm[a + 34] * q + prm[a + 35] * r
    g0 += a1y * r - a1z * q                    # + a1 x w
    g1 += a1z * p - a1x * r
    g2 += a1x * q - a1y * p
    g3 += (a1y * wr - a1z * vr) + (a2y * r - a2z * q)    # + a1 x v_r + a2 x w
    g4 += (a1z * ur - a1x * wr) + (a2z * p - a2x * r)
    g5 += (a1x * vr - a1y * ur) + (a2x * q - a2y * p)
    if prm[P_MUNK] != 0.0:
        # restore the zeroed entries of C_A (they were subtracted above with the full C_A)
        g0 += a1z * q - a1y * r
        g1 += a1x * r
        g2 += -a1x * q
        g4 += -a1z * ur + a1x * wr
        g5 += a1y * ur - a1x * vr
    # flow acceleration seen from the rotating body: a_c = -w x c_b + R^T a_ned
    acx = -(q * cbz - r * cby) + r00 * an + r10 * ae + r20 * ad
    acy = -(r * cbx - p * cbz) + r01 * an + r11 * ae + r21 * ad
    acz = -(p * cby - q * cbx) + r02 * an + r12 * ae + r22 * ad
    g0 += prm[a] * acx + prm[a + 1] * acy + prm[a + 2] * acz
    g1 += prm[a + 6] * acx + prm[a + 7] * acy + prm[a + 8] * acz
    g2 += prm[a + 12] * acx + prm[a + 13] * acy + prm[a + 14] * acz
    g3 += prm[a + 18] * acx + prm[a + 19] * acy + prm[a + 20] * acz
    g4 += prm[a + 24] * acx + prm[a + 25] * acy + prm[a + 26] * acz
    g5 += prm[a + 30] * acx + prm[a + 31] * acy + prm[a + 32] * acz

    b0, b1, b2, b3, b4, b5 = fx + g0, fy + g1, fz + g2, mx + g3, my + g4, mz + g5
    for i in range(6):
        j = P_MINV + 6 * i
        acc = (prm[j] * b0 + prm[j + 1] * b1 + prm[j + 2] * b2
               + prm[j + 3] * b3 + prm[j + 4] * b4 + prm[j + 5] * b5)
        xdot[i if i < 3 else i + 3] = acc
    xdot[3] = pdx
    xdot[4] = pdy
    xdot[5] = pdz
    qd0, qd1, qd2, qd3 = quaternion_rate_t(x[9], x[10], x[11], x[12], p, q, r)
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
        aux[A_QBAR] = qbar
        aux[A_POWER] = p_elec
        aux[A_POWER_SHAFT] = p_shaft
        aux[A_HUB_SPEED] = hub_speed
        aux[A_CLAMPED] = 1.0 if clamped else 0.0
        aux[A_RUDDER_INPUT] = rud_in
        aux[A_VC] = vn
        aux[A_VC + 1] = ve
        aux[A_VC + 2] = vd
        aux[A_COEF] = c0
        aux[A_COEF + 1] = c1
        aux[A_COEF + 2] = c2
        aux[A_COEF + 3] = c3
        aux[A_COEF + 4] = c4
        aux[A_COEF + 5] = c5
        _put6(aux, A_HYDRO, hfx, hfy, hfz, hmx, hmy, hmz)
        _put6(aux, A_TETHER, tfx, tfy, tfz, tmx, tmy, tmz)
        _put6(aux, A_GRAV, gfx, gfy, gfz, 0.0, 0.0, 0.0)
        _put6(aux, A_BUOY, bfx, bfy, bfz, bmx, bmy, bmz)
        _put6(aux, A_TURB, ufx, ufy, ufz, umx, umy, umz)
        _put6(aux, A_DAMP, 0.0, 0.0, 0.0, dmx, dmy, 0.0)
        _put6(aux, A_INERTIAL, g0, g1, g2, g3, g4, g5)
        _put6(aux, A_CONTACT, sfx, sfy, sfz, smx, smy, smz)
        aux[A_CONTACT_NORMAL] = s_normal


@njit(**_JIT)
def _put6(aux, k, a, b, c, d, e, f):
    aux[k] = a
    aux[k + 1] = b
    aux[k + 2] = c
    aux[k + 3] = d
    aux[k + 4] = e
    aux[k + 5] = f


@njit(**_JIT)
def rk4_substep(t, x, delta, h, prm, hcoef, hshape, henv, hspan, row, knots, sv, st, sh, work, aux, k1_ready):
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
        rhs(t, x, delta, prm, hcoef, hshape, henv, hspan, row, knots, sv, st, sh, k1, aux, False, sc)
    for i in range(13):
        xs[i] = x[i] + 0.5 * h * k1[i]
    rhs(t + 0.5 * h, xs, delta, prm, hcoef, hshape, henv, hspan, row, knots, sv, st, sh, k2, aux, False, sc)
    for i in range(13):
        xs[i] = x[i] + 0.5 * h * k2[i]
    rhs(t + 0.5 * h, xs, delta, prm, hcoef, hshape, henv, hspan, row, knots, sv, st, sh, k3, aux, False, sc)
    for i in range(13):
        xs[i] = x[i] + h * k3[i]
    rhs(t + h, xs, delta, prm, hcoef, hshape, henv, hspan, row, knots, sv, st, sh, k4, aux, False, sc)
    for i in range(13):
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    n = math.sqrt(x[9] * x[9] + x[10] * x[10] + x[11] * x[11] + x[12] * x[12])
    for i in range(9, 13):
        x[i] /= n


@njit(**_JIT)
def apparent_speed_t(t, x, row, knots, sv, st, sh):
    qn = math.sqrt(x[9] * x[9] + x[10] * x[10] + x[11] * x[11] + x[12] * x[12])
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_t(x[9] / qn, x[10] / qn, x[11] / qn, x[12] / qn)
    vn, ve, vd, _, _, _, _, _, _ = flow_eval_t(t, x[5], row, knots, sv, st, sh)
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
def plant_step_one(t, x, delta, dt, prm, hcoef, hshape, henv, hspan, row, knots, sv, st, sh, work, aux):
    nsub = substeps_t(dt, apparent_speed_t(t, x, row, knots, sv, st, sh), prm)
    h = dt / nsub
    for s in range(nsub):
        rk4_substep(t + s * h, x, delta, h, prm, hcoef, hshape, henv, hspan, row, knots, sv, st, sh, work, aux, False)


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
def actuated_step_one(t, x, delta, cmd, dt, prm, hcoef, hshape, henv, hspan, row, knots, sv, st, sh, work, aux,
                      k1_ready):
    return actuated_step_at(t, x, delta, cmd, dt, apparent_speed_t(t, x, row, knots, sv, st, sh), prm, hcoef,
                            hshape, henv, hspan, row, knots, sv, st, sh, work, aux, k1_ready)


@njit(**_JIT)
def actuated_step_at(t, x, delta, cmd, dt, speed, prm, hcoef, hshape, henv, hspan, row, knots, sv, st, sh, work,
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
        rk4_substep(t + s * h, x, delta, h, prm, hcoef, hshape, henv, hspan, row, knots, sv, st, sh, work, aux,
                    k1_ready and s == 0)
        delta = actuator_t(delta, cmd, h, prm)
    return delta


@njit(cache=True, nogil=True, fastmath=FASTMATH, parallel=True)
def plant_step_batch(t, x, delta, dt, prm, hcoef, hshape, henv, hspan, rows, knots, sv, st, sh, work, aux):
    """Advance N kites (``x (N, 13)``, ``t (N,)``, ``delta (N,)``) by ``dt`` in parallel."""
    for i in prange(x.shape[0]):
        plant_step_one(t[i], x[i], delta[i], dt, prm, hcoef, hshape, henv, hspan, rows[i], knots[i],
                       sv, st, sh, work[i], aux[i])


@njit(**_JIT)
def rhs_batch(t, x, delta, prm, hcoef, hshape, henv, hspan, rows, knots, sv, st, sh, xdot, aux, work):
    """Derivatives and loads of N kites (serial; for evaluation and tests, not the hot loop)."""
    for i in range(x.shape[0]):
        rhs(t[i], x[i], delta[i], prm, hcoef, hshape, henv, hspan, rows[i], knots[i], sv, st, sh,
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

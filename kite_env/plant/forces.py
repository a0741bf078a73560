"""The force blocks of the right-hand side (:doc:`/physics/forces`): small kernels that numba
inlines into :func:`kite_env.plant.kernel.rhs`, each returning its force and moment in the body
frame at the mass centre (and the quantities the loads record).

Vectors travel as 3-tuples and the rotation body -> NED as a 9-tuple, row-major. Numba inlines
the force blocks (``JIT_INLINE``) into ``rhs`` at its IR level: left to LLVM, they stay calls that
pass their tuples through memory, 7 % slower per right-hand side (scripts/rhs_cost.py). The small
vector helpers LLVM inlines by itself; inlining them in numba too adds 9 s to a cold compile for
nothing. The design's parameters come in ``prm``, layout ``P_*`` of :mod:`kite_env.plant.layout`.
"""

from __future__ import annotations

import math

from numba import njit

from kite_env._numba import JIT, JIT_BORROW, JIT_INLINE
from kite_env.hydro.surface import rudder_angle_of_attack_t, surface_eval_t
from kite_env.plant import contact
from kite_env.plant.layout import (
    P_ADDED_MASS,
    P_BUOYANCY_ON,
    P_CENTRE_OF_VOLUME,
    P_CONTACT,
    P_CONTACT_ON,
    P_DAMPING_ON,
    P_GENERATOR_EFFICIENCY,
    P_GRAVITY,
    P_GRAVITY_ON,
    P_HYDRO_MOMENT_REFERENCE,
    P_HYDRO_ON,
    P_INERTIA,
    P_MASS,
    P_MUNK_IN_COEFFICIENTS,
    P_PITCH_DAMPING_CMQ,
    P_RATED_POWER,
    P_REFERENCE_AREA,
    P_REFERENCE_CHORD,
    P_REFERENCE_SPAN,
    P_ROLL_DAMPING_CLP,
    P_ROTOR_EFFICIENCY,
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
)
from kite_env.plant.rotor import induction_for_power_t
from kite_env.plant.tether import drag_integral_t


@njit(**JIT)
def body_to_ned(rot, a):
    """``R a``: a body-frame vector in NED."""
    return (rot[0] * a[0] + rot[1] * a[1] + rot[2] * a[2],
            rot[3] * a[0] + rot[4] * a[1] + rot[5] * a[2],
            rot[6] * a[0] + rot[7] * a[1] + rot[8] * a[2])


@njit(**JIT)
def ned_to_body(rot, a):
    """``R^T a``: an NED vector in the body frame."""
    return (rot[0] * a[0] + rot[3] * a[1] + rot[6] * a[2],
            rot[1] * a[0] + rot[4] * a[1] + rot[7] * a[2],
            rot[2] * a[0] + rot[5] * a[1] + rot[8] * a[2])


@njit(**JIT)
def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(**JIT_INLINE)
def hydrodynamic_loads(prm, surface, v_r, w, delta, scratch):
    """Response-surface force and moment (body frame, at the mass centre) in the apparent flow
    ``v_r``: wind axes to body axes, moments moved from the table's reference point. ``surface``:
    the response surface's arrays ``(coefficients, shape, envelope, span)`` (``KitePlant.surface``).

    Returns ``(force, moment, alpha, beta, coefficients, clamped, non_finite_input, rudder_input)``,
    ``non_finite_input`` the surface's (:func:`~kite_env.hydro.surface.surface_eval_t`).
    """
    ur, vr, wr = v_r
    speed = math.sqrt(ur * ur + vr * vr + wr * wr)
    if prm[P_HYDRO_ON] == 0.0 or speed <= 1e-9:
        zero = (0.0, 0.0, 0.0)
        return zero, zero, 0.0, 0.0, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0), False, -1, delta
    alpha = math.atan2(wr, ur)
    sb = min(max(vr / speed, -1.0), 1.0)
    beta = math.asin(sb)
    rud_in = delta
    if prm[P_RUDDER_INPUT_IS_ANGLE_OF_ATTACK] != 0.0:
        k = P_RUDDER_POSITION
        rud_in = rudder_angle_of_attack_t(delta, ur, vr, wr, w[0], w[1], w[2], prm[k], prm[k + 1], prm[k + 2])
    coef, shape, envelope, span = surface
    c0, c1, c2, c3, c4, c5, clamped, non_finite = surface_eval_t(coef, shape, envelope, span, alpha, beta, speed,
                                                                 w[2], rud_in, scratch)
    # the angles' cosines and sines from the components: cos(alpha) = ur / |(ur, wr)|, cos(beta) =
    # |(ur, wr)| / speed (no library calls)
    in_plane = math.sqrt(ur * ur + wr * wr)
    if in_plane > 0.0:
        ca, sa = ur / in_plane, wr / in_plane
    else:
        ca, sa = 1.0, 0.0
    cb = in_plane / speed
    qs = 0.5 * prm[P_WATER_DENSITY] * speed * speed * prm[P_REFERENCE_AREA]
    # C_wb [-CD, CSF, -CL]
    force = (qs * (-ca * cb * c0 - ca * sb * c2 + sa * c1),
             qs * (-sb * c0 + cb * c2),
             qs * (-sa * cb * c0 - sa * sb * c2 - ca * c1))
    k = P_HYDRO_MOMENT_REFERENCE
    arm = cross((prm[k], prm[k + 1], prm[k + 2]), force)
    span, chord = prm[P_REFERENCE_SPAN], prm[P_REFERENCE_CHORD]
    moment = (qs * span * c3 + arm[0], qs * chord * c4 + arm[1], qs * span * c5 + arm[2])
    return force, moment, alpha, beta, (c0, c1, c2, c3, c4, c5), clamped, non_finite, rud_in


@njit(**JIT_INLINE)
def damping_moments(prm, speed, w):
    """Artificial roll and pitch damping ``qbar S b Clp (p b / 2V)`` (and ``c Cmq (q c / 2V)``), with
    V including the rotation so that it stays a damping (quadratic in the rate) in slack water."""
    if prm[P_DAMPING_ON] == 0.0:
        return 0.0, 0.0
    span, chord = prm[P_REFERENCE_SPAN], prm[P_REFERENCE_CHORD]
    hb = 0.5 * span
    v_damp = math.sqrt(speed * speed + hb * hb * (w[0] * w[0] + w[1] * w[1]))
    k = 0.25 * prm[P_WATER_DENSITY] * prm[P_REFERENCE_AREA] * v_damp
    return k * span * span * prm[P_ROLL_DAMPING_CLP] * w[0], k * chord * chord * prm[P_PITCH_DAMPING_CMQ] * w[1]


@njit(**JIT_INLINE)
def gravity_force(prm, down_b):
    """Weight along NED +z, at the mass centre (no moment); ``down_b`` is NED z in body axes."""
    wg = prm[P_GRAVITY_ON] * prm[P_MASS] * prm[P_GRAVITY]
    return wg * down_b[0], wg * down_b[1], wg * down_b[2]


@njit(**JIT_INLINE)
def buoyancy_loads(prm, down_b):
    """Buoyancy along NED -z at the centre of volume: force and moment about the mass centre."""
    wb = -prm[P_BUOYANCY_ON] * prm[P_WATER_DENSITY] * prm[P_GRAVITY] * prm[P_VOLUME]
    force = (wb * down_b[0], wb * down_b[1], wb * down_b[2])
    return force, cross((prm[P_CENTRE_OF_VOLUME], prm[P_CENTRE_OF_VOLUME + 1], prm[P_CENTRE_OF_VOLUME + 2]), force)


@njit(**JIT_INLINE)
def tether_loads(prm, rot, pos, p_dot, w, v_c):
    """Damped string from the swivel (origin) to the attachment point ``r_t``, with the drag of a
    straight tether in the current ``v_c`` (NED) lumped at the kite (:mod:`kite_env.plant.tether`).

    Returns ``(force, moment, tension, length, length_rate)``, force and moment in the body frame.
    """
    r_t = (prm[P_TETHER_ATTACHMENT], prm[P_TETHER_ATTACHMENT + 1], prm[P_TETHER_ATTACHMENT + 2])
    arm = body_to_ned(rot, r_t)
    anchor = (pos[0] + arm[0], pos[1] + arm[1], pos[2] + arm[2])
    length = math.sqrt(anchor[0] * anchor[0] + anchor[1] * anchor[1] + anchor[2] * anchor[2])
    zero = (0.0, 0.0, 0.0)
    if prm[P_TETHER_ON] == 0.0 or length <= 1e-9:
        return zero, zero, 0.0, length, 0.0
    e = (anchor[0] / length, anchor[1] / length, anchor[2] / length)
    spin = body_to_ned(rot, cross(w, r_t))
    v_att = (p_dot[0] + spin[0], p_dot[1] + spin[1], p_dot[2] + spin[2])
    ldot = e[0] * v_att[0] + e[1] * v_att[1] + e[2] * v_att[2]
    tension = 0.0
    if length >= prm[P_TETHER_LENGTH]:
        tension = max(prm[P_TETHER_STIFFNESS] * (length - prm[P_TETHER_LENGTH]) + prm[P_TETHER_DAMPING] * ldot, 0.0)
    fx, fy, fz = -tension * e[0], -tension * e[1], -tension * e[2]
    if prm[P_TETHER_DRAG_AREA_PER_LENGTH] > 0.0:
        along = e[0] * v_c[0] + e[1] * v_c[1] + e[2] * v_c[2]
        b = (v_c[0] - along * e[0], v_c[1] - along * e[1], v_c[2] - along * e[2])
        a = (v_att[0] - ldot * e[0], v_att[1] - ldot * e[1], v_att[2] - ldot * e[2])
        ix, iy, iz = drag_integral_t(a, b)
        kd = -0.5 * prm[P_WATER_DENSITY] * prm[P_TETHER_DRAG_AREA_PER_LENGTH] * length
        fx += kd * ix
        fy += kd * iy
        fz += kd * iz
    force = ned_to_body(rot, (fx, fy, fz))
    return force, cross(r_t, force), tension, length, ldot


@njit(**JIT_INLINE)
def turbine_loads(prm, v_r, w):
    """Turbine in drag mode, driven by the hub's apparent flow along its axis ``n``: with
    ``V_n = max(v_h . n, 0)``, thrust ``1/2 rho A C_T V_n^2`` along ``-n`` and shaft power
    ``1/2 rho A C_P V_n^3`` (momentum theory of the yawed disc: power falls as the cube of the skew
    angle's cosine, and a flow from behind or edge-on drives nothing); above rated the rotor sheds
    load along its actuator-disc curve (:mod:`kite_env.plant.rotor`) until the shaft power is
    ``P_rated / eta_gen``.

    Returns ``(force, moment, thrust, shaft_power, electrical_power, hub_speed, hub_axial_speed)``.
    """
    zero = (0.0, 0.0, 0.0)
    if prm[P_TURBINE_ON] == 0.0 or prm[P_TURBINE_DISC_AREA] <= 0.0:
        return zero, zero, 0.0, 0.0, 0.0, 0.0, 0.0
    r_hub = (prm[P_TURBINE_POSITION], prm[P_TURBINE_POSITION + 1], prm[P_TURBINE_POSITION + 2])
    axis = (prm[P_TURBINE_AXIS], prm[P_TURBINE_AXIS + 1], prm[P_TURBINE_AXIS + 2])
    spin = cross(w, r_hub)
    vh = (v_r[0] + spin[0], v_r[1] + spin[1], v_r[2] + spin[2])
    hub_speed = math.sqrt(vh[0] * vh[0] + vh[1] * vh[1] + vh[2] * vh[2])
    v_axial = max(vh[0] * axis[0] + vh[1] * axis[1] + vh[2] * axis[2], 0.0)
    if v_axial <= 0.0:
        return zero, zero, 0.0, 0.0, 0.0, hub_speed, 0.0
    disc = 0.5 * prm[P_WATER_DENSITY] * prm[P_TURBINE_DISC_AREA] * v_axial * v_axial    # dynamic pressure x area
    ct = prm[P_TURBINE_THRUST_COEFFICIENT]
    p_shaft = disc * v_axial * prm[P_TURBINE_POWER_COEFFICIENT]
    p_max = prm[P_RATED_POWER] / prm[P_GENERATOR_EFFICIENCY]
    if p_shaft > p_max:
        a = induction_for_power_t(p_max / (disc * v_axial * prm[P_ROTOR_EFFICIENCY]))
        ct = 4.0 * a * (1.0 - a)
        p_shaft = p_max
    thrust = disc * ct
    force = (-thrust * axis[0], -thrust * axis[1], -thrust * axis[2])
    return (force, cross(r_hub, force), thrust, p_shaft, prm[P_GENERATOR_EFFICIENCY] * p_shaft, hub_speed,
            v_axial)


@njit(**JIT_BORROW)
def added_mass_times(prm, k0, a, b):
    """Rows ``k0 .. k0+2`` of ``M_A`` times the 6-vector ``[a; b]``."""
    k = P_ADDED_MASS + 6 * k0
    return (prm[k] * a[0] + prm[k + 1] * a[1] + prm[k + 2] * a[2]
            + prm[k + 3] * b[0] + prm[k + 4] * b[1] + prm[k + 5] * b[2],
            prm[k + 6] * a[0] + prm[k + 7] * a[1] + prm[k + 8] * a[2]
            + prm[k + 9] * b[0] + prm[k + 10] * b[1] + prm[k + 11] * b[2],
            prm[k + 12] * a[0] + prm[k + 13] * a[1] + prm[k + 14] * a[2]
            + prm[k + 15] * b[0] + prm[k + 16] * b[1] + prm[k + 17] * b[2])


@njit(**JIT_BORROW)
def added_mass_linear(prm, k0, a):
    """Rows ``k0 .. k0+2`` of ``M_A`` times ``[a; 0]``."""
    k = P_ADDED_MASS + 6 * k0
    return (prm[k] * a[0] + prm[k + 1] * a[1] + prm[k + 2] * a[2],
            prm[k + 6] * a[0] + prm[k + 7] * a[1] + prm[k + 8] * a[2],
            prm[k + 12] * a[0] + prm[k + 13] * a[1] + prm[k + 14] * a[2])


@njit(**JIT_INLINE)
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
    if prm[P_MUNK_IN_COEFFICIENTS] != 0.0:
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


@njit(**JIT_INLINE)
def seabed_contact_loads(prm, x, rot):
    """Seabed contact (:mod:`kite_env.plant.contact`): stiff, damped normal forces with Coulomb friction
    at the kite's lowest points and the tether's touchdown; force and moment (body frame, about the
    mass centre) and the total normal force."""
    if prm[P_CONTACT_ON] == 0.0:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0
    fx, fy, fz, mx, my, mz, normal = contact.contact_t(x, rot[0], rot[1], rot[2], rot[3], rot[4], rot[5], rot[6],
                                                       rot[7], rot[8], prm, P_CONTACT)
    return (fx, fy, fz), (mx, my, mz), normal

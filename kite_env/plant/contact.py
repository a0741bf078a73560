"""Seabed contact: a stiff, damped normal force with Coulomb friction at the kite's lowest points.

The seabed is the rigid plane z = 0 of the NED frame (:doc:`/physics/frames_and_state`; the swivel sits on it). The
kite touches it at contact points ``r_i`` (body frame, from the mass centre): the extreme points
of its geometry, those that can be lowest in some attitude, and the tether's attachment point.
A point at ``p_i = p + R r_i`` that is ``d_i = z_i > 0`` below the seabed, moving with NED
velocity ``v_i = R (v + w x r_i)``, feels

* a normal force ``N_i = max(0, k_i d_i + c_i d_i_dot)`` upwards (NED -z): a spring-damper that
  pushes and never pulls (the clamp drops the sticky pull a bare Kelvin-Voigt model gives while a
  point leaves the bed);
* Coulomb friction ``F_i = -min(mu N_i, s_i |v_t|) v_t / |v_t|`` against the point's velocity
  along the seabed ``v_t``: the Coulomb force ``mu N_i`` once the point slips faster than
  ``mu N_i / s_i``, a viscous slope ``s_i`` below it (a regularisation that keeps explicit RK4
  stable; a resting kite under a sideways push ``F < mu N`` creeps at ``F / s`` instead of
  sticking).

No energy is created: the springs give back what they store (``k_i d_i^2 / 2``), the dampers and
the friction only take, and where the clamp holds ``N_i`` at zero a point is leaving the bed and
its spring's energy is dropped.

The tether runs straight from the swivel on the seabed to the attachment point, so it lies on
or above the seabed whenever the attachment does: the attachment is always a contact point, and
that is the tether's touchdown (a slack tether, a massless string here, carries no load where it
lies).

Stiffness: each point's contact mode is tuned to one natural frequency ``omega``, by default the
tether's axial one (which the plant's RK4 substep already resolves to an eighth of its period).
A push ``f`` at ``r_i`` accelerates the point by ``W_i f``, ``W_i = [I, -S(r_i)] M^-1 [I; S(r_i)]``
(``M`` the 6x6 mass matrix with added mass), so its effective mass along a unit vector ``n`` is
``1 / (n' W_i n)``. Normal: ``k_i = omega^2 m_i`` and ``c_i = 2 zeta omega m_i`` with ``m_i`` the
smallest effective mass along the directions in which the point is the kite's lowest (the
seabed's normal when it touches); friction: ``s_i = 2 zeta omega / lambda_max(W_i)``, the
smallest effective mass in any direction. A stiffer seabed needs a shorter substep
(``KitePlant(max_substep_s=...)``).

Parameters come from the design file's ``[contact]`` section (all optional): ``points_m`` (design
frame), ``frequency_hz``, ``damping_ratio`` and ``friction_coefficient``. In the compiled core they
are one block of the parameter vector (:func:`pack_contact`, layout ``C_*``), read by
:func:`contact_t`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kite_env._numba import JIT_BORROW
from kite_env.design.contact_points import MAX_POINTS, ContactSpec

# layout of the contact block of the core's parameter vector
C_N = 0               # number of points
C_MU = 1              # friction coefficient
C_REACH = 2           # largest |r_i|: a mass centre higher than this above the seabed has no contact
C_POINTS = 3          # per point: r (3, body frame), k (N/m), c (N s/m), s (N s/m)
C_STRIDE = 6
BLOCK_SIZE = C_POINTS + C_STRIDE * MAX_POINTS



# --- the compiled force ------------------------------------------------------------------------

@njit(**JIT_BORROW)
def contact_t(x, r00, r01, r02, r10, r11, r12, r20, r21, r22, prm, base):
    """Seabed contact force and moment (body frame, about the mass centre) of state ``x`` with
    rotation ``R`` (body to NED, row-major), and the total normal force (N); the contact block
    starts at ``prm[base]``."""
    fx = fy = fz = mx = my = mz = normal = 0.0
    if -x[5] > prm[base + C_REACH]:
        return fx, fy, fz, mx, my, mz, normal
    u, v, w = x[0], x[1], x[2]
    p, q, r = x[6], x[7], x[8]
    mu = prm[base + C_MU]
    for i in range(int(prm[base + C_N])):
        j = base + C_POINTS + C_STRIDE * i
        rx, ry, rz = prm[j], prm[j + 1], prm[j + 2]
        depth = x[5] + r20 * rx + r21 * ry + r22 * rz
        if depth <= 0.0:
            continue
        bx = u + q * rz - r * ry                     # v + w x r_i, body frame
        by = v + r * rx - p * rz
        bz = w + p * ry - q * rx
        vn = r00 * bx + r01 * by + r02 * bz
        ve = r10 * bx + r11 * by + r12 * bz
        vd = r20 * bx + r21 * by + r22 * bz
        push = prm[j + 3] * depth + prm[j + 4] * vd
        if push <= 0.0:
            continue
        fn = fe = 0.0
        slip = math.sqrt(vn * vn + ve * ve)
        if slip > 0.0:
            drag = min(mu * push, prm[j + 5] * slip)
            fn = -drag * vn / slip
            fe = -drag * ve / slip
        fd = -push
        gx = r00 * fn + r10 * fe + r20 * fd          # R^T f
        gy = r01 * fn + r11 * fe + r21 * fd
        gz = r02 * fn + r12 * fe + r22 * fd
        fx += gx
        fy += gy
        fz += gz
        mx += ry * gz - rz * gy
        my += rz * gx - rx * gz
        mz += rx * gy - ry * gx
        normal += push
    return fx, fy, fz, mx, my, mz, normal


def pack_contact(spec: ContactSpec) -> np.ndarray:
    """The contact block (layout ``C_*``) of a design's contact points."""
    block = np.zeros(BLOCK_SIZE)
    n = spec.points_m.shape[0]
    block[C_N] = n
    block[C_MU] = spec.friction_coefficient
    block[C_REACH] = spec.reach_m
    rows = np.column_stack([spec.points_m, spec.stiffness_n_per_m, spec.damping_n_s_per_m,
                            spec.slip_damping_n_s_per_m])
    block[C_POINTS:C_POINTS + C_STRIDE * n] = rows.ravel()
    return block

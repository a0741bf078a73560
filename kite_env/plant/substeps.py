"""The substep rule's two figures for a design, measured once when a plant is built
(:doc:`/physics/equations_of_motion`).

Each step of the compiled plant takes as many RK4 substeps as :func:`kite_env.plant.kernel.substeps_t`
asks for: at most :func:`max_substep_s` long, and at most ``STABILITY_MARGIN / |lambda(V)|`` for
the stiffest mode of the linearised kite. The damped pitch and roll modes are the stiffest, and
their rate grows in proportion to the apparent speed V (``lambda ~ rho S V``), so the rule needs
one number, the stiffest rate per unit speed (:func:`stiff_rate_per_speed`), measured at the top
speed of the hydrodynamic envelope. Together they give the largest substep that passes the
step-size convergence test (tests/plant/test_plant.py).
"""

from __future__ import annotations

import math

import numpy as np

from kite_env.design.kite_design import KiteDesign
from kite_env.flow.tidal_flow import TidalFlow
from kite_env.frames import euler_to_quaternion, rotation_matrix
from kite_env.plant.kernel import rhs
from kite_env.plant.layout import (
    A_SIZE,
    STATE_SIZE,
    W_RHS_SCRATCH,
    X_POSITION,
    X_QUATERNION,
    X_VELOCITY,
    rk4_work_size,
)
from kite_env.plant.parameters import pack_parameters, surface_arrays

TETHER_FRACTION = 1.0 / 8.0     # the longest substep, a fraction of the tether's axial period
STABILITY_MARGIN = 2.0          # |lambda h| allowed: RK4 is stable to 2.79 on the negative real axis


def tether_period_s(design: KiteDesign) -> float:
    """Period (s) of the tether's axial mode with the kite's mass (``M_RB + M_A``) along body z."""
    e = np.zeros(6)
    e[2] = 1.0
    m_axial = 1.0 / float(e @ np.linalg.solve(design.mass_matrix, e))
    return 2.0 * math.pi / math.sqrt(design.tether.stiffness_n_per_m / m_axial)


def max_substep_s(design: KiteDesign, scale: float = 1.0) -> float:
    """The longest RK4 substep (s): ``scale`` x ``TETHER_FRACTION`` of the tether's axial period."""
    return scale * TETHER_FRACTION * tether_period_s(design)


def top_speed_m_s(design: KiteDesign) -> float:
    """The top apparent speed of the design's hydrodynamic envelope, m/s."""
    return float(design.hydro.envelope[2, 1])


def stiffest_rate(design: KiteDesign, forces) -> float:
    """Largest ``|eigenvalue|`` (1/s) of the kite's Jacobian (central finite differences of the
    right-hand side with the force sources ``forces``) in crosswind flight at trim: at the top
    speed of the hydrodynamic envelope, 30 degrees of elevation, in still water twice the tether
    sphere's radius deep, the tether stretched by the lift."""
    d = design
    speed = top_speed_m_s(d)
    flow = TidalFlow(speed=0.0, water_depth_m=2.0 * d.sphere_radius_m)
    row, modes, *site = flow.arrays()
    site = tuple(site)
    prm = pack_parameters(d, forces, 1.0, 0.0, STABILITY_MARGIN)     # the rhs reads no substep rule
    surface = surface_arrays(d)
    work = np.zeros(rk4_work_size(surface[0].shape[0]))
    aux = np.zeros(A_SIZE)                 # not written: no loads wanted

    def derivative(x):
        out = np.empty(STATE_SIZE)
        rhs(0.0, np.array(x, dtype=np.float64), 0.0, prm, surface, row, modes, site, out, aux, False,
            work[W_RHS_SCRATCH:])
        return out

    el = math.radians(30.0)
    euler = (-(0.5 * math.pi - el), d.trim_alpha_rad, 0.5 * math.pi)
    rot = rotation_matrix(euler_to_quaternion(*euler))
    e_r = np.array([math.cos(el), 0.0, -math.sin(el)])
    lift = 0.5 * d.water_density_kg_m3 * speed**2 * d.reference_area_m2 * float(
        d.hydro.coefficients(d.trim_alpha_rad, 0.0, speed, 0.0, 0.0)[1])
    length = d.tether.length_m + max(lift, 0.0) / d.tether.stiffness_n_per_m
    a = rot @ d.tether.attachment_m
    b = float(e_r @ a)
    x = np.zeros(STATE_SIZE)
    x[X_VELOCITY] = speed * math.cos(d.trim_alpha_rad)
    x[X_VELOCITY + 2] = speed * math.sin(d.trim_alpha_rad)
    x[X_POSITION:X_POSITION + 3] = (-b + math.sqrt(b * b - float(a @ a) + length**2)) * e_r
    x[X_QUATERNION:X_QUATERNION + 4] = euler_to_quaternion(*euler)
    jac = np.empty((STATE_SIZE, STATE_SIZE))
    for i in range(STATE_SIZE):
        h = 1e-6 * max(1.0, abs(x[i]))
        e = np.zeros(STATE_SIZE)
        e[i] = h
        jac[:, i] = (derivative(x + e) - derivative(x - e)) / (2.0 * h)
    return float(np.max(np.abs(np.linalg.eigvals(jac))))


def stiff_rate_per_speed(design: KiteDesign, forces) -> float:
    """The stiffest rate per unit apparent speed (1/m): :func:`stiffest_rate` over the top speed
    of the envelope, at which it is measured."""
    return stiffest_rate(design, forces) / top_speed_m_s(design)

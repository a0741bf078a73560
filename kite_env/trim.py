"""Trim, glide and Loyd figures of a design, from its response surface.

The tether attachment acts as the kite's bridle: at the intended trim angle of attack ``alpha*``
(near the best ``CL^3/CD^2``) the resultant of the hydrodynamic and turbine forces must pass
through the attachment point, so that the pitching moment about the mass centre balances,
``(r_t x f_tether)_y + M_y = 0`` with ``f_tether = -(F_hydro + F_turbine)`` (DESIGN.md 10).
Weight and buoyancy are left out of the balance: they do not scale with ``V^2`` and are a few
per cent of the lift at operating speeds. With the attachment depth ``z_t`` chosen (struts), the
balance is linear in ``x_t``:

    x_t = (z_t f_x + M_y) / f_z,   with f and M_y per unit dynamic pressure,

where ``M_y`` includes the turbine thrust's moment about the mass centre and the pitch damping of
flight along the tether sphere: a kite whose body z follows the tether turns nose-down at
``q = -V/R``, so ``q c / 2V = -c / 2R`` whatever the speed, and the damping moment
``Cmq q c/2V`` is part of the trim (without it the kite flies 1-2 deg above its design trim).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from kite_env.design import KiteDesign


def _trim_speed(design: KiteDesign) -> float:
    lo, hi = design.hydro.envelope[2]
    return 0.5 * (lo + hi)


def body_force_coefficients(design: KiteDesign, alpha, beta=0.0, speed=None, yaw_rate=0.0, rudder=0.0):
    """Body-axis force ``[CX, CY, CZ]`` and moment ``[Cl, Cm, Cn]`` coefficients about the mass
    centre (moments scaled by b, c, b), hydrodynamics only."""
    from kite_env.hydro import wind_to_body_matrix

    speed = _trim_speed(design) if speed is None else speed
    c = design.hydro.coefficients(alpha, beta, speed, yaw_rate, rudder)
    w = np.stack([-c[..., 0], c[..., 2], -c[..., 1]], -1)
    f = np.einsum("...ij,...j->...i", wind_to_body_matrix(np.asarray(alpha, float), np.asarray(beta, float)), w)
    lengths = np.array([design.reference_span_m, design.reference_chord_m, design.reference_span_m])
    m_ref = c[..., 3:6] * lengths
    m_cg = m_ref + np.cross(design.hydro_moment_reference_m, f)   # moment transfer to the cg
    return f, m_cg / lengths


def turbine_thrust_coefficient(design: KiteDesign) -> float:
    """Turbine thrust per ``qbar S`` of the kite's reference area."""
    t = design.turbine
    return t.thrust_coefficient * t.disc_area_m2 / design.reference_area_m2


def tether_drag_coefficient(design: KiteDesign) -> float:
    """Lumped tether drag per ``qbar S`` (1/4 rule), kite moving normal to the tether."""
    return design.tether.drag_area_m2 / design.reference_area_m2


def sphere_pitch_damping(design: KiteDesign) -> float:
    """Pitch moment coefficient of the pitch damping in flight along the tether sphere."""
    return design.damping.pitch_cmq * (-design.reference_chord_m / (2.0 * design.sphere_radius_m))


def attachment_for_trim(design: KiteDesign, alpha_rad: float, z_body_m: float) -> np.ndarray:
    """Attachment point ``[x_t, 0, z_t]`` (body frame) that trims the kite at ``alpha_rad``."""
    f_h, m_h = body_force_coefficients(design, alpha_rad)
    ct = turbine_thrust_coefficient(design)
    f_t = -ct * np.array([math.cos(alpha_rad), 0.0, math.sin(alpha_rad)])
    r_turb = design.turbine.position_m
    m_y = ((m_h[1] + sphere_pitch_damping(design)) * design.reference_chord_m
           + (r_turb[2] * f_t[0] - r_turb[0] * f_t[2]))
    f = -(f_h + f_t)
    if f[2] <= 0.0:
        raise ValueError(f"trim.alpha_deg: {math.degrees(alpha_rad):.1f} deg gives no tether pull along "
                         "body z (lift too small); choose a larger trim angle of attack")
    x_t = (z_body_m * f[0] + m_y) / f[2]
    return np.array([x_t, 0.0, z_body_m])


def pitch_moment_about_attachment(design: KiteDesign, alpha) -> np.ndarray:
    """Pitch moment coefficient (per qbar S c) of hydro + turbine about the attachment point, in
    flight along the tether sphere; zero at the design's trim."""
    alpha = np.asarray(alpha, dtype=float)
    f_h, m_h = body_force_coefficients(design, alpha)
    ct = turbine_thrust_coefficient(design)
    f_t = -ct * np.stack([np.cos(alpha), np.zeros_like(alpha), np.sin(alpha)], -1)
    r_t = design.tether.attachment_m
    r_turb = design.turbine.position_m
    m_y = ((m_h[..., 1] + sphere_pitch_damping(design)) * design.reference_chord_m
           + (r_turb[2] - r_t[2]) * f_t[..., 0] - (r_turb[0] - r_t[0]) * f_t[..., 2]
           - r_t[2] * f_h[..., 0] + r_t[0] * f_h[..., 2])
    return m_y / design.reference_chord_m


def glide_figures(design: KiteDesign, with_tether: bool = True, n: int = 401) -> dict:
    """Best L/D and the Loyd optimum of CL^3/CD^2 over the table's alpha range at beta = 0."""
    lo, hi = design.hydro.envelope[0]
    alpha = np.linspace(lo, hi, n)
    c = design.hydro.coefficients(alpha, 0.0, _trim_speed(design), 0.0, 0.0)
    cl = c[:, 1]
    cd = c[:, 0] + (tether_drag_coefficient(design) if with_tether else 0.0)
    ld = cl / cd
    loyd = np.where(cl > 0, cl**3 / cd**2, 0.0)
    i, j = int(np.argmax(ld)), int(np.argmax(loyd))
    return {
        "best_ld": float(ld[i]), "best_ld_alpha_rad": float(alpha[i]), "best_ld_cl": float(cl[i]),
        "best_ld_cd": float(cd[i]),
        "loyd_cl": float(cl[j]), "loyd_cd": float(cd[j]), "loyd_alpha_rad": float(alpha[j]),
        "loyd_factor": float(loyd[j]),  # CL^3 / CD^2
    }


def loyd_power_w(design: KiteDesign, flow_speed_m_s, glide: dict | None = None) -> np.ndarray:
    """Loyd's crosswind limit ``2/27 rho S V^3 CL^3/CD^2`` (CL, CD at its optimum, tether drag
    included; the optimum turbine drag is half the rest of the drag)."""
    g = glide_figures(design) if glide is None else glide
    v = np.asarray(flow_speed_m_s, dtype=float)
    return 2.0 / 27.0 * design.water_density_kg_m3 * design.reference_area_m2 * np.abs(v) ** 3 * g["loyd_factor"]

"""Added mass from strip theory and Lamb's spheroid factors (:doc:`/physics/hydrodynamics`).

Each lifting-surface strip contributes the 2-D added mass of a flat plate normal to its chord,
``pi rho (c/2)^2`` per unit span, along the chord ``pi rho (t c/2)^2``, and in rotation about
its mid-chord ``pi rho c^4/128``; the contributions are assembled with ``n6 = [n; r x n]`` about
the mass centre so that the couplings (heave-pitch, sway-roll-yaw) appear by themselves. The
strip sum is corrected towards the exact elliptic-plate result by the surface's ``1/E(e)``
(0.98 at aspect ratio 10-12, 0.93 at 5). Bodies of revolution use Lamb's k-factors of the
prolate spheroid of the same length and diameter (as Fossen's remus100), scaled to the body's
true volume, and are moved to the mass centre with ``H(r)^T A H(r)``.
"""

from __future__ import annotations

import math

import numpy as np

from kite_env.design.geometry import Body, Geometry
from kite_env.frames import skew


def elliptic_e(k: float) -> float:
    """Complete elliptic integral of the second kind E(k), modulus k, by the AGM."""
    if k >= 1.0:
        return 1.0
    a, b = 1.0, math.sqrt(1.0 - k * k)
    c_sum, power = 0.5 * k * k, 0.5
    while abs(a - b) > 1e-15 * a:
        a, b, c = 0.5 * (a + b), math.sqrt(a * b), 0.5 * (a - b)
        power *= 2.0
        c_sum += power * c * c
    return math.pi / (2.0 * a) * (1.0 - c_sum)


def elliptic_plate_factor(aspect_ratio: float) -> float:
    """Exact heave added mass of an elliptic plate over its strip-theory value, ``1/E(e)``."""
    ratio = 4.0 / (math.pi * aspect_ratio)          # root chord over span of an elliptic plate
    if ratio >= 1.0:
        return 2.0 / math.pi                        # circular-disc limit of the same formula
    return 1.0 / elliptic_e(math.sqrt(1.0 - ratio * ratio))


def lamb_factors(length_m: float, diameter_m: float) -> tuple[float, float, float]:
    """Lamb's k1 (axial), k2 (lateral), k' (rotational) of a prolate spheroid."""
    a, b = 0.5 * length_m, 0.5 * diameter_m
    if a <= b * (1.0 + 1e-9):
        return 0.5, 0.5, 0.0                         # sphere
    e = math.sqrt(1.0 - (b / a) ** 2)
    log = math.log((1.0 + e) / (1.0 - e))
    alpha0 = 2.0 * (1.0 - e * e) / e**3 * (0.5 * log - e)
    beta0 = 1.0 / e**2 - (1.0 - e * e) / (2.0 * e**3) * log
    k1 = alpha0 / (2.0 - alpha0)
    k2 = beta0 / (2.0 - beta0)
    kr = e**4 * (beta0 - alpha0) / ((2.0 - e * e) * (2.0 * e**4 - (2.0 - e * e) * (beta0 - alpha0)))
    return k1, k2, kr


def move_to(added_mass_at_point: np.ndarray, r_point: np.ndarray) -> np.ndarray:
    """Transfer a 6x6 matrix given at a point ``r_point`` (from the new origin) to the origin."""
    h = np.eye(6)
    h[0:3, 3:6] = -skew(r_point)
    return h.T @ added_mass_at_point @ h


def _body_added_mass(body: Body, rho: float, centre: np.ndarray) -> np.ndarray:
    k1, k2, kr = lamb_factors(body.length_m, body.diameter_m)
    vol, _ = body.volume_and_centroid()
    m_f = rho * vol
    a, b = 0.5 * body.length_m, 0.5 * body.diameter_m
    i_f = m_f * (a * a + b * b) / 5.0
    local = np.diag([k1 * m_f, k2 * m_f, k2 * m_f, 0.0, kr * i_f, kr * i_f])
    mid = body.nose_m - np.array([a, 0.0, 0.0])
    return move_to(local, mid - centre)


def strip_theory_added_mass(geometry: Geometry, rho: float, centre_m: np.ndarray,
                            per_panel: int = 24) -> np.ndarray:
    """6x6 added-mass matrix about ``centre_m`` (design frame), body axes."""
    a = np.zeros((6, 6))
    for surface in geometry.surfaces:
        strips = surface.strips(per_panel)
        span = sum(s.width_m for s in strips)
        area = sum(s.width_m * s.chord_m for s in strips)
        factor = elliptic_plate_factor(span * span / area)
        for s in strips:
            r = s.mid_chord_m - centre_m
            n6 = np.concatenate([s.normal, np.cross(r, s.normal)])
            c6 = np.concatenate([s.chord_axis, np.cross(r, s.chord_axis)])
            rot6 = np.concatenate([np.zeros(3), s.span_axis])
            m_normal = factor * math.pi * rho * (0.5 * s.chord_m) ** 2 * s.width_m
            m_chord = math.pi * rho * (0.5 * s.thickness_ratio * s.chord_m) ** 2 * s.width_m
            i_rot = math.pi * rho * s.chord_m**4 / 128.0 * s.width_m
            a += m_normal * np.outer(n6, n6) + m_chord * np.outer(c6, c6) + i_rot * np.outer(rot6, rot6)
    for body in geometry.bodies:
        a += _body_added_mass(body, rho, centre_m)
    return 0.5 * (a + a.T)

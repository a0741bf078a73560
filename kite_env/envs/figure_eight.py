"""The reference figure eight: a lemniscate of Booth on the tether sphere (:doc:`/baseline`).

In azimuth ``lambda`` and elevation ``phi`` (rad) about a centre ``(lambda0, phi0)`` downstream, with
path parameter ``s`` in [0, 2 pi):

    lambda = lambda0 + a sin s / (1 + (a/b)^2 cos^2 s)
    phi    = phi0 + (a/b)^2 sin s cos s / (1 + (a/b)^2 cos^2 s)

``a = width / 2`` and ``b`` from the height: ``b = sqrt(-w^2 + sqrt(h^2 (4 + h^2) w^4) / h^2) / (2 sqrt 2)``.
At ``s = 0`` the path crosses its centre heading up and to the right. With ``s`` increasing, seen
from the swivel, the right lobe is flown clockwise and the left lobe counter-clockwise: the
crossing legs go up through the centre and the turns at the ends go down. Flying ``s`` backwards
gives the other sense. Distances and bearings are great-circle, on the unit sphere.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from kite_env._config import check_number
from kite_env._numba import JIT


@njit(**JIT)
def lemniscate_t(s, lam0, phi0, a, b):
    """Azimuth, elevation and their derivatives with respect to ``s``."""
    k = (a / b) ** 2
    cs, ss = math.cos(s), math.sin(s)
    den = 1.0 + k * cs * cs
    lam = lam0 + a * ss / den
    phi = phi0 + k * ss * cs / den
    dden = -2.0 * k * cs * ss
    dlam = a * (cs * den - ss * dden) / (den * den)
    dphi = k * ((cs * cs - ss * ss) * den - ss * cs * dden) / (den * den)
    return lam, phi, dlam, dphi


@njit(**JIT)
def great_circle_t(lam1, phi1, lam2, phi2):
    """Angular distance and the bearing (course from "up" towards "right") from point 1 to 2."""
    dl = lam2 - lam1
    c = math.sin(phi1) * math.sin(phi2) + math.cos(phi1) * math.cos(phi2) * math.cos(dl)
    c = min(1.0, max(-1.0, c))
    bearing = math.atan2(math.sin(dl) * math.cos(phi2),
                         math.cos(phi1) * math.sin(phi2) - math.sin(phi1) * math.cos(phi2) * math.cos(dl))
    return math.acos(c), bearing


@njit(**JIT)
def closest_point_t(lam, phi, lam0, phi0, a, b, s_guess, window):
    """Path parameter of the closest path point within ``s_guess +- window`` (a window keeps the
    search on the current leg at the crossing), with its distance and the path's course there."""
    n = 48
    best_s = s_guess
    best_d = 1e9
    for i in range(n + 1):
        s = s_guess - window + 2.0 * window * i / n
        pl, pp, _, _ = lemniscate_t(s, lam0, phi0, a, b)
        d, _ = great_circle_t(lam, phi, pl, pp)
        if d < best_d:
            best_d, best_s = d, s
    # golden-section refinement around the grid minimum
    h = 2.0 * window / n
    lo, hi = best_s - h, best_s + h
    g = 0.6180339887498949
    for _ in range(30):
        m1 = hi - g * (hi - lo)
        m2 = lo + g * (hi - lo)
        p1l, p1p, _, _ = lemniscate_t(m1, lam0, phi0, a, b)
        p2l, p2p, _, _ = lemniscate_t(m2, lam0, phi0, a, b)
        d1, _ = great_circle_t(lam, phi, p1l, p1p)
        d2, _ = great_circle_t(lam, phi, p2l, p2p)
        if d1 < d2:
            hi = m2
        else:
            lo = m1
    s = 0.5 * (lo + hi)
    pl, pp, dl, dp = lemniscate_t(s, lam0, phi0, a, b)
    d, _ = great_circle_t(lam, phi, pl, pp)
    course = math.atan2(dl * math.cos(pp), dp)
    return s % (2.0 * math.pi), d, course


@njit(**JIT)
def _points(n, lam0, phi0, a, b):
    out = np.empty((n, 2))
    for i in range(n):
        lam, phi, _, _ = lemniscate_t(2.0 * math.pi * i / n, lam0, phi0, a, b)
        out[i, 0] = lam
        out[i, 1] = phi
    return out


@functools.lru_cache(maxsize=256)
@functools.lru_cache(maxsize=64)        # a pure function of the shape: every reset fits the config's one
def _half_extents(width_deg: float, height_deg: float) -> tuple[float, float]:
    p = FigureEight(0.0, 25.0, width_deg, height_deg).points(2000)
    return 0.5 * float(np.ptp(p[:, 0])), 0.5 * float(np.ptp(p[:, 1]))


@dataclass(frozen=True)
class FigureEight:
    """A lemniscate of Booth of ``width_deg`` x ``height_deg`` centred at ``(azimuth, elevation)``."""

    centre_azimuth_deg: float = 0.0
    centre_elevation_deg: float = 25.0
    width_deg: float = 50.0
    height_deg: float = 14.0

    def __post_init__(self):
        check_number("path.centre_azimuth_deg", self.centre_azimuth_deg, -90.0, 90.0)
        check_number("path.centre_elevation_deg", self.centre_elevation_deg, 0.0, 85.0)
        check_number("path.width_deg", self.width_deg, 1.0, 170.0)
        check_number("path.height_deg", self.height_deg, 0.5, 80.0)
        if self.height_deg >= self.width_deg:
            raise ValueError(f"path.height_deg: {self.height_deg} must be below path.width_deg {self.width_deg}")

    @property
    def a(self) -> float:
        return 0.5 * math.radians(self.width_deg)

    @property
    def b(self) -> float:
        w, h = math.radians(self.width_deg), math.radians(self.height_deg)
        return math.sqrt(-w * w + math.sqrt(h * h * (4.0 + h * h) * w**4) / (h * h)) / (2.0 * math.sqrt(2.0))

    @property
    def params(self) -> tuple[float, float, float, float]:
        return (math.radians(self.centre_azimuth_deg), math.radians(self.centre_elevation_deg), self.a, self.b)

    def points(self, n: int = 400) -> np.ndarray:
        """``(n, 2)`` azimuth and elevation (rad) along the path."""
        return _points(n, *self.params)

    def extent_rad(self) -> tuple[float, float]:
        """Half width and half height actually covered (rad); they do not depend on the centre."""
        return _half_extents(self.width_deg, self.height_deg)

    @classmethod
    def fitted(cls, radius_m: float, water_depth_m: float, surface_limit_m: float, seabed_limit_m: float,
               margin_m: float, width_deg: float, height_deg: float, placement: str = "low") -> FigureEight:
        """A figure eight in the elevation band between the depth limits (each plus ``margin_m``),
        its height reduced if the band is narrower. ``placement`` "low" puts its lowest point on the
        band's floor (more power: the flow normal to the tether grows as the elevation falls),
        "centre" centres it in the band."""
        lo_h = seabed_limit_m + margin_m
        hi_h = min(water_depth_m - surface_limit_m - margin_m, radius_m * math.sin(math.radians(80)))
        if hi_h <= lo_h:
            raise ValueError(f"depth limits: the band between {lo_h:.1f} m and {hi_h:.1f} m above the seabed "
                             "leaves no room for a figure eight")
        if placement not in ("low", "centre"):
            raise ValueError(f"path.placement: {placement!r} is not one of ['low', 'centre']")
        el_lo = math.degrees(math.asin(min(lo_h / radius_m, 1.0)))
        el_hi = math.degrees(math.asin(min(hi_h / radius_m, 1.0)))
        height = min(height_deg, 0.95 * width_deg)
        half_h = math.degrees(_half_extents(width_deg, height)[1])
        scale = min(1.0, 0.5 * (el_hi - el_lo) / half_h)
        height *= scale
        half_h *= scale
        centre = el_lo + half_h if placement == "low" else 0.5 * (el_lo + el_hi)
        return cls(0.0, centre, width_deg, height)

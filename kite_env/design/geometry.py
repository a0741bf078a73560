"""Kite geometry: lifting surfaces and bodies of revolution, in the design frame.

The design frame has the body frame's axes (x forward, y starboard, z down) and an origin of the
designer's choosing (the reference designs use the wing root leading edge). One description feeds
three consumers, so they cannot disagree: the hydrodynamic analysis (AeroSandbox, in
``kite_env.hydro.analysis``), the added-mass strip theory (``kite_env.design.added_mass``) and the displaced
volume with its centre (buoyancy).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from kite_env._config import check_array, check_number, check_positive

# Cross-section area of a NACA 4-digit section is 0.6851 t c^2 and its centroid lies at 0.42 c
# (integrals of the NACA thickness distribution).
NACA_AREA_FACTOR = 0.6851
_NACA_CENTROID_CHORD = 0.42


def naca_thickness(airfoil: str) -> float:
    """Thickness ratio of a NACA 4-digit code such as ``"naca4415"``."""
    m = re.fullmatch(r"naca(\d{4})", airfoil.lower())
    if not m:
        raise ValueError(f"airfoil: {airfoil!r} is not a NACA 4-digit code like 'naca0012'")
    return int(m.group(1)[2:]) / 100.0


@dataclass(frozen=True)
class Strip:
    """A spanwise strip of a lifting surface (for strip theory and volumes)."""

    surface: str
    mid_chord_m: np.ndarray    # design frame
    chord_m: float
    width_m: float             # spanwise extent
    normal: np.ndarray         # unit normal to the chord plane
    span_axis: np.ndarray      # unit spanwise direction
    chord_axis: np.ndarray     # unit chordwise direction (leading edge to trailing edge)
    thickness_ratio: float


@dataclass(frozen=True)
class Surface:
    """A lifting surface through two or more sections (leading edge, chord, twist)."""

    name: str
    airfoil: str
    leading_edges_m: np.ndarray    # (n, 3)
    chords_m: np.ndarray           # (n,)
    twists_deg: np.ndarray         # (n,)
    symmetric: bool                # mirrored about the x-z plane
    control_surface: dict | None   # {"name": ..., "hinge_fraction": ...}

    @classmethod
    def from_config(cls, cfg: dict) -> Surface:
        name = cfg.get("name", "surface")
        sections = cfg.get("sections", [])
        if len(sections) < 2:
            raise ValueError(f"geometry.surfaces[{name}].sections: need at least 2, got {len(sections)}")
        le = np.array([check_array(f"geometry.surfaces[{name}].sections[{i}].leading_edge_m",
                                   s["leading_edge_m"], (3,)) for i, s in enumerate(sections)])
        chords = np.array([check_positive(f"geometry.surfaces[{name}].sections[{i}].chord_m",
                                          s["chord_m"]) for i, s in enumerate(sections)])
        twists = np.array([check_number(f"geometry.surfaces[{name}].sections[{i}].twist_deg",
                                        s.get("twist_deg", 0.0), -30.0, 30.0)
                           for i, s in enumerate(sections)])
        airfoil = cfg.get("airfoil", "naca0012")
        naca_thickness(airfoil)
        cs = cfg.get("control_surface")
        if cs is not None:
            check_number(f"geometry.surfaces[{name}].control_surface.hinge_fraction",
                         cs.get("hinge_fraction", 0.7), 0.0, 1.0, lo_open=True, hi_open=True)
        return cls(name, airfoil, le, chords, twists, bool(cfg.get("symmetric", False)), cs)

    @property
    def area_m2(self) -> float:
        """Planform area, both halves of a symmetric surface (trapezoidal panels)."""
        widths = np.linalg.norm(np.diff(self.leading_edges_m[:, 1:], axis=0), axis=1)
        half = float(np.sum(widths * 0.5 * (self.chords_m[1:] + self.chords_m[:-1])))
        return 2.0 * half if self.symmetric else half

    @property
    def span_m(self) -> float:
        """Span: tip to tip across the x-z plane for a symmetric surface, else root to tip."""
        if self.symmetric:
            return 2.0 * float(np.max(np.abs(self.leading_edges_m[:, 1])))
        return float(np.sum(np.linalg.norm(np.diff(self.leading_edges_m[:, 1:], axis=0), axis=1)))

    @property
    def aspect_ratio(self) -> float:
        return self.span_m**2 / self.area_m2

    def strips(self, per_panel: int = 12) -> list[Strip]:
        """Midpoint strips of every panel, mirrored for a symmetric surface."""
        t = naca_thickness(self.airfoil)
        out: list[Strip] = []
        for i in range(len(self.chords_m) - 1):
            for k in range(per_panel):
                f0, f1 = k / per_panel, (k + 1) / per_panel
                fm = 0.5 * (f0 + f1)
                le0 = self.leading_edges_m[i] + f0 * (self.leading_edges_m[i + 1] - self.leading_edges_m[i])
                le1 = self.leading_edges_m[i] + f1 * (self.leading_edges_m[i + 1] - self.leading_edges_m[i])
                chord = self.chords_m[i] + fm * (self.chords_m[i + 1] - self.chords_m[i])
                twist = math.radians(self.twists_deg[i] + fm * (self.twists_deg[i + 1] - self.twists_deg[i]))
                span_vec = le1 - le0
                width = float(np.linalg.norm(span_vec))
                span_axis = span_vec / width
                # chord line: x_design rotated nose-up by the twist about the span axis, then made
                # orthogonal to the span axis (a swept or dihedral panel keeps streamwise chords)
                chord_axis = np.array([1.0, 0.0, 0.0])
                chord_axis = chord_axis - span_axis * (chord_axis @ span_axis)
                chord_axis /= np.linalg.norm(chord_axis)
                normal = np.cross(chord_axis, span_axis)
                # nose-up twist turns the leading edge away from +z (up in the design frame)
                chord_axis = math.cos(twist) * chord_axis + math.sin(twist) * normal * _up_sign(normal)
                chord_axis /= np.linalg.norm(chord_axis)
                normal = np.cross(chord_axis, span_axis)
                normal /= np.linalg.norm(normal)
                # chord_axis points forward here; strips store leading-to-trailing direction
                mid = 0.5 * (le0 + le1) - 0.5 * chord * chord_axis
                for mirror in ((False, True) if self.symmetric else (False,)):
                    flip = np.array([1.0, -1.0, 1.0]) if mirror else np.ones(3)
                    out.append(Strip(self.name, mid * flip, float(chord), width, normal * flip,
                                     span_axis * flip, -chord_axis * flip, t))
        return out


def _up_sign(normal: np.ndarray) -> float:
    """+1 if ``normal`` points up (negative design z) or sideways, -1 if it points down."""
    return 1.0 if normal[2] <= 0.0 else -1.0


@dataclass(frozen=True)
class Body:
    """A streamlined body of revolution along x: elliptic nose, cylinder, parabolic tail."""

    name: str
    nose_m: np.ndarray       # design frame position of the nose tip
    length_m: float
    diameter_m: float
    nose_fraction: float = 0.2
    tail_fraction: float = 0.35
    tail_diameter_fraction: float = 0.2

    @classmethod
    def from_config(cls, cfg: dict) -> Body:
        name = cfg.get("name", "body")
        return cls(
            name,
            check_array(f"geometry.bodies[{name}].nose_m", cfg["nose_m"], (3,)),
            check_positive(f"geometry.bodies[{name}].length_m", cfg["length_m"]),
            check_positive(f"geometry.bodies[{name}].diameter_m", cfg["diameter_m"]),
            check_number(f"geometry.bodies[{name}].nose_fraction", cfg.get("nose_fraction", 0.2), 0.0, 0.5),
            check_number(f"geometry.bodies[{name}].tail_fraction", cfg.get("tail_fraction", 0.35), 0.0, 0.7),
            check_number(f"geometry.bodies[{name}].tail_diameter_fraction",
                         cfg.get("tail_diameter_fraction", 0.2), 0.0, 1.0),
        )

    def radius(self, xi: np.ndarray) -> np.ndarray:
        """Radius at fraction ``xi`` in [0, 1] of the length from the nose."""
        xi = np.asarray(xi, dtype=float)
        r0 = 0.5 * self.diameter_m
        rt = r0 * self.tail_diameter_fraction
        nose = np.sqrt(np.clip(1.0 - ((self.nose_fraction - xi) / self.nose_fraction) ** 2, 0.0, 1.0))
        u = np.clip((xi - (1.0 - self.tail_fraction)) / self.tail_fraction, 0.0, 1.0)
        tail = 1.0 - (1.0 - rt / r0) * u ** 2
        return r0 * np.where(xi < self.nose_fraction, nose, tail)

    def volume_and_centroid(self, n: int = 400) -> tuple[float, np.ndarray]:
        xi = (np.arange(n) + 0.5) / n
        area = math.pi * self.radius(xi) ** 2
        dx = self.length_m / n
        vol = float(np.sum(area) * dx)
        x_c = float(np.sum(area * xi) * dx / vol) * self.length_m
        return vol, self.nose_m - np.array([x_c, 0.0, 0.0])


@dataclass(frozen=True)
class Geometry:
    surfaces: tuple[Surface, ...]
    bodies: tuple[Body, ...]

    @classmethod
    def from_config(cls, cfg: dict) -> Geometry:
        surfaces = tuple(Surface.from_config(s) for s in cfg.get("surfaces", []))
        bodies = tuple(Body.from_config(b) for b in cfg.get("bodies", []))
        if not surfaces:
            raise ValueError("geometry.surfaces: a geometry needs at least one lifting surface")
        return cls(surfaces, bodies)

    def surface(self, name: str) -> Surface:
        for s in self.surfaces:
            if s.name == name:
                return s
        raise ValueError(f"geometry: no surface named {name!r}; have {[s.name for s in self.surfaces]}")

    def strips(self, per_panel: int = 12) -> list[Strip]:
        return [st for s in self.surfaces for st in s.strips(per_panel)]

    def volume_and_centroid(self) -> tuple[float, np.ndarray]:
        """Displaced volume (m^3) and its centre (design frame) of all surfaces and bodies."""
        vols, moments = [], []
        for st in self.strips():
            v = NACA_AREA_FACTOR * st.thickness_ratio * st.chord_m ** 2 * st.width_m
            centre = st.mid_chord_m + (_NACA_CENTROID_CHORD - 0.5) * st.chord_m * st.chord_axis
            vols.append(v)
            moments.append(v * centre)
        for b in self.bodies:
            v, c = b.volume_and_centroid()
            vols.append(v)
            moments.append(v * c)
        total = float(np.sum(vols))
        return total, np.sum(moments, axis=0) / total

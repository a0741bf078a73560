"""Seabed contact points of a design and their springs, from its geometry and mass matrix
(:class:`~kite_env.design.contact_points.ContactSpec`); the compiled contact force that uses them
is :mod:`kite_env.plant.contact`, whose docstring gives the model and how the stiffness is tuned.

Parameters come from the design file's ``[contact]`` section (all optional): ``points_m`` (design
frame), ``frequency_hz``, ``damping_ratio`` and ``friction_coefficient``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kite_env._config import check_array, check_number, check_positive
from kite_env.design.geometry import naca_thickness

MAX_POINTS = 64
DEFAULT_DAMPING_RATIO = 0.5        # restitution exp(-zeta pi / sqrt(1 - zeta^2)) = 0.16: a soft, sandy bed
DEFAULT_FRICTION = 0.5             # Coulomb coefficient of a composite hull on sand and gravel
RING_POINTS = 12                   # points round a body's cross-section (the polygon is within 3.4 % of r)
SAMPLED_DIRECTIONS = 4000          # directions in which the lowest candidate point is looked for


@dataclass(frozen=True)
class ContactSpec:
    """Contact points and their springs, body frame at the mass centre (see the module docstring)."""

    points_m: np.ndarray               # (n, 3), from the mass centre
    stiffness_n_per_m: np.ndarray      # (n,) normal spring k_i
    damping_n_s_per_m: np.ndarray      # (n,) normal damper c_i
    slip_damping_n_s_per_m: np.ndarray     # (n,) friction's viscous slope s_i below the slip speed
    friction_coefficient: float

    def __post_init__(self):
        for name in ("points_m", "stiffness_n_per_m", "damping_n_s_per_m", "slip_damping_n_s_per_m"):
            arr = np.array(getattr(self, name), dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def validate(self) -> None:
        n = self.points_m.shape[0] if self.points_m.ndim == 2 else -1
        if not 1 <= n <= MAX_POINTS:
            raise ValueError(f"contact.points_m: expected 1 to {MAX_POINTS} points of shape (n, 3), "
                             f"got shape {self.points_m.shape}")
        check_array("contact.points_m", self.points_m, (n, 3))
        check_array("contact.stiffness_n_per_m", self.stiffness_n_per_m, (n,))
        check_array("contact.damping_n_s_per_m", self.damping_n_s_per_m, (n,))
        check_array("contact.slip_damping_n_s_per_m", self.slip_damping_n_s_per_m, (n,))
        if np.any(self.stiffness_n_per_m <= 0.0):
            raise ValueError("contact.stiffness_n_per_m: every entry must be in (0, inf)")
        for name in ("damping_n_s_per_m", "slip_damping_n_s_per_m"):
            if np.any(getattr(self, name) < 0.0):
                raise ValueError(f"contact.{name}: every entry must be in [0, inf)")
        check_number("contact.friction_coefficient", self.friction_coefficient, 0.0, 2.0)

    @property
    def reach_m(self) -> float:
        """Distance from the mass centre to the farthest contact point."""
        return float(np.max(np.linalg.norm(self.points_m, axis=1)))



def _fibonacci_directions(n: int) -> np.ndarray:
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    phi = math.pi * (3.0 - math.sqrt(5.0)) * i
    s = np.sqrt(1.0 - z * z)
    return np.column_stack([s * np.cos(phi), s * np.sin(phi), z])


def lowest_directions(points: np.ndarray, directions: int = SAMPLED_DIRECTIONS) -> list[np.ndarray]:
    """For each point, the directions (of ``directions`` spread over the sphere) along which it is
    the farthest of the set: "down" in the attitudes in which it is the lowest point. Points inside
    the set's hull get none (they are never lowest)."""
    dirs = _fibonacci_directions(directions)
    farthest = np.argmax(dirs @ np.asarray(points, dtype=float).T, axis=1)
    return [dirs[farthest == i] for i in range(len(points))]


def geometry_points(geometry) -> np.ndarray:
    """Candidate contact points of a geometry, design frame: each lifting-surface section's leading
    and trailing edges and its upper and lower surface at 30 % chord (mirrored for symmetric
    surfaces), each body's nose, rings round its cylindrical part and its tail."""
    out = []
    for s in geometry.surfaces:
        le = np.asarray(s.leading_edges_m, dtype=float)
        thickness = naca_thickness(s.airfoil)
        for i in range(len(le)):
            twist = math.radians(float(s.twists_deg[i]))
            chord_axis = np.array([-math.cos(twist), 0.0, math.sin(twist)])    # leading to trailing edge
            span = le[min(i + 1, len(le) - 1)] - le[max(i - 1, 0)]
            normal = np.cross(chord_axis, span / np.linalg.norm(span))
            normal /= np.linalg.norm(normal)
            c = float(s.chords_m[i])
            thick = le[i] + 0.3 * c * chord_axis
            section = [le[i], le[i] + c * chord_axis, thick + 0.5 * thickness * c * normal,
                       thick - 0.5 * thickness * c * normal]
            out += section
            if s.symmetric:
                out += [p * np.array([1.0, -1.0, 1.0]) for p in section]
    angles = 2.0 * math.pi * np.arange(RING_POINTS) / RING_POINTS
    ring = np.column_stack([np.zeros(RING_POINTS), np.cos(angles), np.sin(angles)])
    for b in geometry.bodies:
        out.append(np.asarray(b.nose_m, dtype=float))
        for xi in (0.5 * b.nose_fraction, b.nose_fraction, 1.0 - b.tail_fraction, 1.0):
            on_axis = b.nose_m - np.array([xi * b.length_m, 0.0, 0.0])
            out += list(on_axis + float(b.radius(xi)) * ring)
    return np.array(out)


def mobility(r_m: np.ndarray, mass_matrix: np.ndarray) -> np.ndarray:
    """``W = [I, -S(r)] M^-1 [I; S(r)]``: the acceleration of the body point ``r`` per unit force
    pushing there (3x3, symmetric positive definite)."""
    r = np.asarray(r_m, dtype=float)
    s = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
    j = np.vstack([np.eye(3), s])                 # a force f at r is the wrench [f; r x f]
    return j.T @ np.linalg.solve(mass_matrix, j)


def contact_from_config(cfg: dict, design) -> ContactSpec:
    """The contact of a (provisional) design from its ``[contact]`` section; see the module
    docstring. ``design`` gives the geometry, the mass centre, the mass matrix and the tether."""
    unknown = set(cfg) - {"points_m", "frequency_hz", "damping_ratio", "friction_coefficient"}
    if unknown:
        raise ValueError(f"contact: unknown keys {sorted(unknown)}; allowed: "
                         "['damping_ratio', 'frequency_hz', 'friction_coefficient', 'points_m']")
    centre = np.asarray(design.mass_centre_design_m, dtype=float)
    if "points_m" in cfg:
        pts = np.asarray(cfg["points_m"], dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ValueError(f"contact.points_m: expected a list of [x, y, z] (design frame, m), got shape "
                             f"{pts.shape}")
        body = check_array("contact.points_m", pts, pts.shape) - centre
    else:
        if design.geometry is not None:
            candidates = geometry_points(design.geometry)
        else:       # no geometry: the reference wing's corners
            b, c = design.reference_span_m, design.reference_chord_m
            candidates = np.array([[x, y, 0.0] for x in (0.25 * c, -0.75 * c) for y in (-0.5 * b, 0.5 * b)])
        body = candidates[[len(d) > 0 for d in lowest_directions(candidates)]] - centre
    body = np.vstack([body, design.tether.attachment_m])
    m_axial = 1.0 / float(np.linalg.inv(design.mass_matrix)[2, 2])
    tether_hz = math.sqrt(design.tether.stiffness_n_per_m / m_axial) / (2.0 * math.pi)
    omega = 2.0 * math.pi * check_positive("contact.frequency_hz", cfg.get("frequency_hz", tether_hz), 1e3)
    zeta = check_number("contact.damping_ratio", cfg.get("damping_ratio", DEFAULT_DAMPING_RATIO), 0.0, 2.0)
    mu = check_number("contact.friction_coefficient", cfg.get("friction_coefficient", DEFAULT_FRICTION), 0.0, 2.0)
    m_normal, m_any = np.empty(len(body)), np.empty(len(body))
    for i, (r, down) in enumerate(zip(body, lowest_directions(body), strict=True)):
        w = mobility(r, design.mass_matrix)
        m_any[i] = 1.0 / float(np.linalg.eigvalsh(w)[-1])
        # a point never lowest (inside the hull; the attachment may be) gets the bound of any direction
        m_normal[i] = 1.0 / float(np.max(np.einsum("ij,jk,ik->i", down, w, down))) if len(down) else m_any[i]
    spec = ContactSpec(body, omega**2 * m_normal, 2.0 * zeta * omega * m_normal, 2.0 * zeta * omega * m_any, mu)
    spec.validate()
    return spec

"""Mass properties from a component breakdown (mass, mass centre, inertia tensor).

Each component of a design's ``[[components]]`` list has a mass and a shape that fixes where the
mass sits and its own inertia:

* ``point``: at ``centre_m``;
* ``box``: uniform box of ``size_m = [lx, ly, lz]`` centred at ``centre_m``;
* ``cylinder``: solid cylinder of ``radius_m`` and ``length_m`` along ``axis`` (x, y or z);
* ``surface``: spread over the strips of a geometry surface in proportion to section area
  (a wing's skin, spar and core);
* ``shell``: spread over the skin of a geometry body of revolution (a nacelle's hull).

The inertia tensor is ``I = sum(I_own + m (|d|^2 E - d d^T))`` about the mass centre, so its
off-diagonal entries are the negative products of inertia, as in the thesis's (4.19).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kite_env._config import check_array, check_choice, check_positive
from kite_env.design.geometry import NACA_AREA_FACTOR, Geometry

_AXES = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True)
class MassProperties:
    mass_kg: float
    centre_m: np.ndarray          # mass centre in the design frame
    inertia_kg_m2: np.ndarray     # about the mass centre, body axes
    breakdown: tuple[tuple[str, float], ...]


def _parallel_axis(m: float, d: np.ndarray) -> np.ndarray:
    return m * (float(d @ d) * np.eye(3) - np.outer(d, d))


def _point_masses(comp: dict, geometry: Geometry | None, where: str):
    """Yield (mass, position, own inertia) triples of a component."""
    m = check_positive(f"{where}.mass_kg", comp.get("mass_kg"))
    shape = check_choice(f"{where}.shape", comp.get("shape", "point"),
                         ("point", "box", "cylinder", "surface", "shell"))
    if shape in ("surface", "shell") and geometry is None:
        raise ValueError(f"{where}.shape: {shape!r} needs a [geometry] section")
    if shape == "point":
        yield m, check_array(f"{where}.centre_m", comp.get("centre_m"), (3,)), np.zeros((3, 3))
    elif shape == "box":
        c = check_array(f"{where}.centre_m", comp.get("centre_m"), (3,))
        lx, ly, lz = check_array(f"{where}.size_m", comp.get("size_m"), (3,))
        yield m, c, m / 12.0 * np.diag([ly**2 + lz**2, lx**2 + lz**2, lx**2 + ly**2])
    elif shape == "cylinder":
        c = check_array(f"{where}.centre_m", comp.get("centre_m"), (3,))
        r = check_positive(f"{where}.radius_m", comp.get("radius_m"))
        length = check_positive(f"{where}.length_m", comp.get("length_m"))
        ax = _AXES[check_choice(f"{where}.axis", comp.get("axis", "x"), tuple(_AXES))]
        own = np.full(3, m * (3.0 * r**2 + length**2) / 12.0)
        own[ax] = 0.5 * m * r**2
        yield m, c, np.diag(own)
    elif shape == "surface":
        strips = [s for s in geometry.strips() if s.surface == comp.get("surface")]
        if not strips:
            raise ValueError(f"{where}.surface: no geometry surface named {comp.get('surface')!r}")
        w = np.array([NACA_AREA_FACTOR * s.thickness_ratio * s.chord_m**2 * s.width_m for s in strips])
        for s, share in zip(strips, w / w.sum(), strict=True):
            ms = m * share
            # a thin plate: chord c along chord_axis, width along span_axis
            basis = np.column_stack([s.chord_axis, s.span_axis, s.normal])
            own_local = ms / 12.0 * np.diag([s.width_m**2, s.chord_m**2, s.chord_m**2 + s.width_m**2])
            yield ms, s.mid_chord_m, basis @ own_local @ basis.T
    else:  # shell
        name = comp.get("body")
        bodies = [b for b in geometry.bodies if b.name == name]
        if not bodies:
            raise ValueError(f"{where}.body: no geometry body named {name!r}")
        body = bodies[0]
        n = 200
        xi = (np.arange(n) + 0.5) / n
        r = body.radius(xi)
        dx = body.length_m / n
        share = r / r.sum()                      # skin area per slice ~ perimeter
        for x_i, r_i, s_i in zip(xi, r, share, strict=True):
            ms = m * s_i
            own = np.diag([ms * r_i**2, 0.5 * ms * r_i**2 + ms * dx**2 / 12.0,
                           0.5 * ms * r_i**2 + ms * dx**2 / 12.0])
            yield ms, body.nose_m - np.array([x_i * body.length_m, 0.0, 0.0]), own


def mass_properties(components: list[dict], geometry: Geometry | None) -> MassProperties:
    """Total mass, mass centre (design frame) and inertia about it from a breakdown."""
    if not components:
        raise ValueError("components: a design without explicit mass properties needs at least one component")
    triples, breakdown = [], []
    for i, comp in enumerate(components):
        where = f"components[{i}:{comp.get('name', '?')}]"
        parts = list(_point_masses(comp, geometry, where))
        triples.extend(parts)
        breakdown.append((comp.get("name", f"component{i}"), float(sum(p[0] for p in parts))))
    m = np.array([t[0] for t in triples])
    pos = np.array([t[1] for t in triples])
    total = float(m.sum())
    centre = (m[:, None] * pos).sum(axis=0) / total
    inertia = np.zeros((3, 3))
    for mi, pi, own in triples:
        inertia += own + _parallel_axis(mi, pi - centre)
    if not math.isfinite(total):
        raise ValueError("components: total mass is not finite")
    return MassProperties(total, centre, 0.5 * (inertia + inertia.T), tuple(breakdown))

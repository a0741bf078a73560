"""Hydrodynamic analysis of a design's geometry with AeroSandbox (needs the ``[hydro]`` extra).

The thesis's "artificial water tunnel": the design's surfaces and bodies are built as an
``asb.Airplane`` (AeroSandbox geometry axes: x aft, y starboard, z up, i.e. the design frame
rotated 180 deg about y), run through ``AeroBuildup`` in seawater over the design's grid of
``(alpha, beta, V, r b/2V, rudder deflection)``, and returned as a body-frame, wind-axis
:class:`~kite_env.hydro.CoefficientTable` with moments about the mass centre.

Two corrections of AeroBuildup's known limits (``NOTES-hydro.md``) are applied and recorded in
the table's provenance:

* rudder effectiveness: AeroBuildup applies the 2-D flap increment with no finite-span
  reduction; every rudder increment ``C(delta) - C(0)`` is scaled by the fin's 3-D/2-D lift-slope
  ratio, with the 3-D slope from AeroBuildup's own isolated fin and the 2-D slope from NeuralFoil
  at the fin's Reynolds number;
* side force of the main wing in sideslip: AeroBuildup takes each section's lift perpendicular to
  the whole free stream, which tilts the wing's lift sideways with beta; the main wing's
  body-axis side force and its moment about the mass centre are replaced by their values at
  zero sideslip (a 2-deg dihedral wing's own side force is negligible), while the fin, tail,
  struts and nacelle keep theirs. The buildup is a sum over components, so this is exact within
  AeroBuildup's model.

The pitch and roll damping derivatives (``Clp``, ``Cmq``) at the trim point come from AeroBuildup's
stability derivatives and are stored in the table's provenance for the plant's damping term.
"""

from __future__ import annotations

import datetime as _dt
import itertools
import math

import numpy as np

from kite_env.hydro import CoefficientTable

SEAWATER = {"density_kg_m3": 1025.0, "dynamic_viscosity_pa_s": 1.22e-3, "speed_of_sound_m_s": 1500.0}


def _asb():
    try:
        import aerosandbox as asb
    except ImportError as e:  # pragma: no cover - exercised only without the extra
        raise ImportError("the hydrodynamic analysis needs AeroSandbox: pip install 'kite-env[hydro]'") from e
    return asb


def seawater_atmosphere(density_kg_m3: float = SEAWATER["density_kg_m3"]):
    """An ``asb.Atmosphere`` that returns seawater properties (the solvers only query these)."""
    asb = _asb()

    class Seawater(asb.Atmosphere):
        def __init__(self):
            super().__init__(altitude=0.0)

        def density(self):
            return density_kg_m3

        def dynamic_viscosity(self):
            return SEAWATER["dynamic_viscosity_pa_s"]

        def kinematic_viscosity(self):
            return SEAWATER["dynamic_viscosity_pa_s"] / density_kg_m3

        def speed_of_sound(self):
            return SEAWATER["speed_of_sound_m_s"]

        def __getitem__(self, index):
            return self

        def __len__(self):
            return 1

    return Seawater()


def _to_asb(p) -> list[float]:
    """Design frame (x fwd, y stbd, z down) to AeroSandbox geometry axes (x aft, y stbd, z up)."""
    return [-float(p[0]), float(p[1]), -float(p[2])]


def build_airplane(design, rudder_deflection_deg=0.0, include=None, exclude=()):
    """The design's geometry as an ``asb.Airplane``, moments about the mass centre.

    ``include``/``exclude`` select surfaces and bodies by name (for component runs).
    """
    asb = _asb()
    g = design.geometry
    if g is None:
        raise ValueError(f"design {design.name!r} has no [geometry] to analyse")

    def wanted(name):
        return (include is None or name in include) and name not in exclude

    wings = []
    for s in g.surfaces:
        if not wanted(s.name):
            continue
        xsecs = []
        for le, chord, twist in zip(s.leading_edges_m, s.chords_m, s.twists_deg, strict=True):
            controls = []
            if s.control_surface is not None:
                controls = [asb.ControlSurface(name=s.control_surface.get("name", "rudder"), symmetric=True,
                                               hinge_point=float(s.control_surface.get("hinge_fraction", 0.7)),
                                               deflection=rudder_deflection_deg)]
            xsecs.append(asb.WingXSec(xyz_le=_to_asb(le), chord=float(chord), twist=float(twist),
                                      airfoil=asb.Airfoil(s.airfoil), control_surfaces=controls))
        wings.append(asb.Wing(name=s.name, xsecs=xsecs, symmetric=s.symmetric))
    fuselages = []
    for b in g.bodies:
        if not wanted(b.name):
            continue
        xi = np.concatenate([np.linspace(0.0, b.nose_fraction, 8), np.linspace(b.nose_fraction, 1.0, 16)[1:]])
        radii = b.radius(xi)
        xsecs = [asb.FuselageXSec(xyz_c=_to_asb(b.nose_m - np.array([x * b.length_m, 0.0, 0.0])),
                                  radius=float(max(r, 1e-3))) for x, r in zip(xi, radii, strict=True)]
        fuselages.append(asb.Fuselage(name=b.name, xsecs=xsecs))
    return asb.Airplane(name=design.name, xyz_ref=_to_asb(design.mass_centre_design_m), wings=wings,
                        fuselages=fuselages, s_ref=design.reference_area_m2, c_ref=design.reference_chord_m,
                        b_ref=design.reference_span_m)


def _run(design, alpha_deg, beta_deg, speed, r, rudder_deg, include=None, exclude=()):
    """AeroBuildup at flat arrays of conditions: CL, CD, CY (wind axes) and Cl, Cm, Cn (body)."""
    asb = _asb()
    plane = build_airplane(design, rudder_deflection_deg=rudder_deg, include=include, exclude=exclude)
    op = asb.OperatingPoint(atmosphere=seawater_atmosphere(design.water_density_kg_m3), velocity=speed,
                            alpha=alpha_deg, beta=beta_deg, p=0.0 * speed, q=0.0 * speed, r=r)
    aero = asb.AeroBuildup(airplane=plane, op_point=op, xyz_ref=plane.xyz_ref).run()
    return np.stack([np.broadcast_to(np.asarray(aero[k], dtype=float), np.shape(speed))
                     for k in ("CD", "CL", "CY", "Cl", "Cm", "Cn")], -1)


def fin_slope_ratio(design, v: float = 10.0) -> tuple[float, dict]:
    """3-D/2-D lift-slope ratio of the rudder's fin (AeroBuildup isolated fin over NeuralFoil)."""
    asb = _asb()
    g = design.geometry
    fin_surface = next((s for s in g.surfaces if s.control_surface is not None), None)
    if fin_surface is None:
        raise ValueError(f"design {design.name!r} has no surface with a control_surface (rudder)")
    db = 2.0
    c = _run(design, np.zeros(2), np.array([-db, db]), np.full(2, v), np.zeros(2), 0.0, include={fin_surface.name})
    area = sum(st.width_m * st.chord_m for st in fin_surface.strips())
    # body-axis side force of the isolated fin per radian of sideslip, on the fin's own area
    cy = c[:, 2] * design.reference_area_m2 / area
    slope_3d = abs(cy[1] - cy[0]) / math.radians(2 * db)
    chord = float(np.mean(fin_surface.chords_m))
    re = design.water_density_kg_m3 * v * chord / SEAWATER["dynamic_viscosity_pa_s"]
    af = asb.Airfoil(fin_surface.airfoil)
    polar = af.get_aero_from_neuralfoil(alpha=np.array([-2.0, 2.0]), Re=re, mach=0.0)
    slope_2d = float((polar["CL"][1] - polar["CL"][0]) / math.radians(4.0))
    return slope_3d / slope_2d, {"fin": fin_surface.name, "fin_slope_3d_per_rad": slope_3d,
                                 "section_slope_2d_per_rad": slope_2d, "reynolds": re}


def _side_force_fix(c, c_wing, c_wing_beta0, alpha, beta, r_wing, span, chord):
    """Hold the main wing's body-axis side force at its beta = 0 value, with its moments.

    The removed force acts at ``r_wing`` (the wing's area centroid, from the mass centre, body
    axes), so its roll, pitch and yaw moments about the mass centre are removed with it.
    """
    from kite_env.hydro import _body_to_wind, _wind_to_body

    f = _wind_to_body(c[:, 0:3], alpha, beta)
    dfy = _wind_to_body(c_wing_beta0[:, 0:3], alpha, np.zeros_like(beta))[:, 1] \
        - _wind_to_body(c_wing[:, 0:3], alpha, beta)[:, 1]
    f[:, 1] += dfy
    dm = np.cross(r_wing, np.column_stack([np.zeros_like(dfy), dfy, np.zeros_like(dfy)]))
    out = c.copy()
    out[:, 0:3] = _body_to_wind(f, alpha, beta)
    out[:, 3:6] += dm / np.array([span, chord, span])
    return out


def analyse(design, grid: dict, progress=None) -> CoefficientTable:
    """Run the design's grid and return the corrected body-frame table."""
    asb = _asb()
    alpha = np.asarray(grid["alpha_deg"], float)
    beta = np.asarray(grid["beta_deg"], float)
    speed = np.asarray(grid["speed_m_s"], float)
    rhat = np.asarray(grid["yaw_rate_hat"], float)
    rudder = np.asarray(grid["rudder_deg"], float)
    main_wing = grid.get("main_wing", "wing")
    pts = np.array(list(itertools.product(alpha, beta, speed, rhat)))
    a, b, v, rh = pts.T
    r = rh * 2.0 * v / design.reference_span_m
    ratio, fin_info = fin_slope_ratio(design, float(np.median(speed)))
    strips = design.geometry.surface(main_wing).strips()
    areas = np.array([st.width_m * st.chord_m for st in strips])
    quarter = np.array([st.mid_chord_m - 0.25 * st.chord_m * st.chord_axis for st in strips])
    r_wing = (areas[:, None] * quarter).sum(0) / areas.sum() - design.mass_centre_design_m
    r_wing[1] = 0.0
    base = _run(design, a, b, v, r, 0.0)
    wing = _run(design, a, b, v, r, 0.0, include={main_wing})
    wing_b0 = _run(design, a, 0.0 * b, v, r, 0.0, include={main_wing})
    rows_in, rows_out = [], []
    a_rad, b_rad = np.radians(a), np.radians(b)
    for k, d in enumerate(rudder):
        full = base if d == 0.0 else _run(design, a, b, v, r, float(d))
        c = _side_force_fix(base + ratio * (full - base), wing, wing_b0, a_rad, b_rad, r_wing,
                            design.reference_span_m, design.reference_chord_m)
        rows_in.append(np.column_stack([a_rad, b_rad, v, r, np.full_like(a, math.radians(d))]))
        rows_out.append(c)
        if progress is not None:
            progress(k + 1, len(rudder))
    inputs = np.concatenate(rows_in)
    outputs = np.concatenate(rows_out)
    prov = {
        "tool": f"AeroSandbox {asb.__version__} AeroBuildup (NeuralFoil sections), seawater rho "
                f"{design.water_density_kg_m3} kg/m^3, mu {SEAWATER['dynamic_viscosity_pa_s']} Pa s",
        "geometry": _relative_source(design.source),
        "date": _dt.date.today().isoformat(),
        "rudder_correction": f"increments scaled by the fin's 3-D/2-D lift-slope ratio {ratio:.3f} "
                             f"({fin_info['fin_slope_3d_per_rad']:.3f} / "
                             f"{fin_info['section_slope_2d_per_rad']:.3f} per rad, "
                             f"Re {fin_info['reynolds']:.2e})",
        "side_force_correction": f"body-axis side force of surface {main_wing!r} held at its beta = 0 value",
        "damping_derivatives": damping_derivatives(design, main_wing),
    }
    return CoefficientTable(inputs, outputs, "body_frd", "wind", "deflection",
                            tuple(design.mass_centre_design_m), prov)


def _relative_source(source: str) -> str:
    from pathlib import Path

    from kite_env._config import configs_dir

    try:
        return str(Path(source).resolve().relative_to(configs_dir().resolve().parent))
    except ValueError:
        return Path(source).name


def damping_derivatives(design, main_wing: str = "wing") -> dict:
    """Roll and pitch damping derivatives Clp (per p b/2V) and Cmq (per q c/2V) at trim."""
    asb = _asb()
    plane = build_airplane(design)
    v = 10.0
    op = asb.OperatingPoint(atmosphere=seawater_atmosphere(design.water_density_kg_m3), velocity=v,
                            alpha=math.degrees(design.trim_alpha_rad), beta=0.0)
    aero = asb.AeroBuildup(airplane=plane, op_point=op, xyz_ref=plane.xyz_ref).run_with_stability_derivatives(
        alpha=False, beta=False, p=True, q=True, r=False)
    return {"roll_clp": float(np.ravel(aero["Clp"])[0]), "pitch_cmq": float(np.ravel(aero["Cmq"])[0])}

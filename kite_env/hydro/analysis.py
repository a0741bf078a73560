"""Hydrodynamic analysis of a design's geometry with AeroSandbox (needs the ``[hydro]`` extra).

The thesis's "artificial water tunnel": the design's surfaces and bodies are built as an
``asb.Airplane`` (AeroSandbox geometry axes: x aft, y starboard, z up, i.e. the design frame
rotated 180 deg about y), run through ``AeroBuildup`` in seawater over the design's grid of
``(alpha, beta, V, r b/2V, rudder deflection)``, and returned as a body-frame, wind-axis
:class:`~kite_env.hydro.table.CoefficientTable` with moments about the mass centre.

AeroBuildup is a sum over components (each surface and body on its own), which is what lets the
corrections below act on one component exactly within its model. Four corrections of its known
limits (:doc:`/physics/hydrodynamics`) are applied and recorded in the table's provenance:

* rudder effectiveness: AeroBuildup applies the 2-D flap increment with no finite-span
  reduction; every rudder increment ``C(delta) - C(0)`` is scaled by the fin's 3-D/2-D lift-slope
  ratio, with the 3-D slope from AeroBuildup's own isolated fin and the 2-D slope from NeuralFoil
  at the fin's Reynolds number;
* side force of the main wing in sideslip: AeroBuildup takes each section's lift perpendicular to
  the whole free stream, which tilts the wing's lift sideways with beta; the main wing's
  body-axis side force and its moment about the mass centre are replaced by their values at
  zero sideslip (a 2-deg dihedral wing's own side force is negligible), while the fin, tail,
  struts and nacelle keep theirs;
* downwash at the tail (:func:`downwash_deg`): AeroBuildup's tail sees the free stream. The
  surfaces named in ``downwash_surfaces`` are run on their own at ``alpha - eps`` and their forces
  turned back into the kite's wind axes, with Prandtl's lifting-line downwash of the main wing
  far behind it, ``eps = 2 CL_w / (pi AR_w)`` (Nelson, *Flight Stability and Automatic Control*,
  2nd ed. 1998, eqs. 2.23-2.24; ``CL_w`` on the wing's own area). Before stall ``CL_w`` is linear,
  so ``eps = eps0 + d eps/d alpha alpha`` with ``eps0 = 2 CL_w0 / (pi AR_w)`` and
  ``d eps/d alpha = 2 CL_alpha,w / (pi AR_w)``, both recorded; past stall the downwash falls
  with the wing's lift. The far-wake value overstates the downwash a tail four chords behind
  the wing feels by some 10-20 %: a conservative (less stable) estimate;
* stall (:class:`PostStall`): AeroBuildup's sections are NeuralFoil blended into a 2-D
  flat-plate model near 20 deg, with the attached-flow finite-wing corrections (its lift-slope
  and induced-drag heuristics, a 2-D drag of about 2 at 90 deg) carried on into separated flow.
  Past the stall of each surface named in ``post_stall_surfaces`` (its AeroBuildup lift
  maximum at zero sideslip, the end of AeroBuildup's validity), its lift and drag blend into
  Viterna and Corrigan's flat-plate model of a stalled finite wing (Viterna & Corrigan, "Fixed
  pitch rotor performance of large horizontal axis wind turbines", NASA CP-2230, 1982):
  ``CL = A1 sin 2a + A2 cos^2 a / sin a``, ``CD = B1 sin^2 a + B2 cos a``, ``B1 = CD_max =
  1.11 + 0.018 AR``, ``A1 = B1/2``, ``A2 = (CL_s - CD_max sin a_s cos a_s) sin a_s / cos^2 a_s``,
  ``B2 = (CD_s - CD_max sin^2 a_s) / cos a_s``, anchored at the stall point ``(a_s, CL_s, CD_s)``
  so both models agree there. The blend weight is the smoothstep ``3u^2 - 2u^3`` of
  ``u = (a - a_s) / stall_blend_deg`` on [0, 1], so lift and drag stay continuously
  differentiable through the join; the force change acts on the line of the surface's own
  AeroBuildup force (its pitching moment follows), at every sideslip, yaw rate and rudder.

The pitch and roll damping derivatives (``Clp``, ``Cmq``) at the trim point come from AeroBuildup's
stability derivatives and are stored in the table's provenance for the plant's damping term, and
so are the drag of each component at trim (:func:`aerobuildup_drag_budget`) and the pitch
stiffness at trim with the tail at the free stream and in the downwash
(:func:`aerobuildup_pitch_stiffness`), which the design's own figures
(:func:`kite_env.design.trim.drag_budget`, :func:`kite_env.design.trim.pitch_stiffness`) read.
"""

from __future__ import annotations

import datetime as _dt
import itertools
import math
from pathlib import Path

import numpy as np

from kite_env._config import configs_dir
from kite_env.hydro.table import CoefficientTable, body_to_wind, wind_to_body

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


def _run(design, alpha_deg, beta_deg, speed, r, rudder_deg, include=None, exclude=(), induced=False):
    """AeroBuildup at flat arrays of conditions: CD, CL, CY (wind axes) and Cl, Cm, Cn (body).

    Without ``induced``, CD leaves out AeroBuildup's induced drag: AeroBuildup takes it for the
    whole airplane at once, ``(L^2 + Y^2) / (q pi b_e^2 e)``, so it does not add up over
    components; :func:`induced_drag_factor` puts it back on the assembled coefficients.
    """
    asb = _asb()
    plane = build_airplane(design, rudder_deflection_deg=rudder_deg, include=include, exclude=exclude)
    op = asb.OperatingPoint(atmosphere=seawater_atmosphere(design.water_density_kg_m3), velocity=speed,
                            alpha=alpha_deg, beta=beta_deg, p=0.0 * speed, q=0.0 * speed, r=r)
    aero = asb.AeroBuildup(airplane=plane, op_point=op, xyz_ref=plane.xyz_ref).run()
    out = np.stack([np.broadcast_to(np.asarray(aero[k], dtype=float), np.shape(speed))
                    for k in ("CD", "CL", "CY", "Cl", "Cm", "Cn")], -1).copy()
    if not induced:
        qs = 0.5 * design.water_density_kg_m3 * np.asarray(speed, float) ** 2 * design.reference_area_m2
        out[:, 0] -= np.asarray(aero["D_induced"], dtype=float) / qs
    return out


# Nita & Scholz's statistical factor for the lift-dependent viscous drag in an Oswald factor, the
# mean AeroBuildup uses (aerosandbox.library.aerodynamics.oswalds_efficiency)
K_E_D0 = float(np.mean([0.873, 0.864, 0.804, 0.804]))


def induced_drag_factor(design) -> tuple[float, dict]:
    """``K`` of the airplane's induced drag ``CD_i = K (CL^2 + CY^2)``, without the double count.

    AeroBuildup's Oswald factor is Nita and Scholz's ``e = e_theo k_e,F k_e,D0`` ("Estimating the
    Oswald factor from basic aircraft geometrical parameters", DLRK 2012), where ``k_e,D0`` (0.80-0.87)
    stands for the rise of profile drag with lift in a parabolic polar. AeroBuildup's sections
    already carry that rise (NeuralFoil's profile drag grows with lift), so it is divided out:
    ``K = K_AeroBuildup k_e,D0``. ``K_AeroBuildup = S / (pi b_e^2 e)`` is read back from a run of
    the whole airplane (its span and Oswald factor are geometry, the same at every condition).
    """
    c = _run(design, np.array([6.0]), np.zeros(1), np.full(1, 10.0), np.zeros(1), 0.0, induced=True)
    c_free = _run(design, np.array([6.0]), np.zeros(1), np.full(1, 10.0), np.zeros(1), 0.0)
    k_ab = float((c[0, 0] - c_free[0, 0]) / (c[0, 1] ** 2 + c[0, 2] ** 2))
    k = k_ab * K_E_D0
    return k, {"aerobuildup_k": round(k_ab, 6), "k_e_d0": round(K_E_D0, 6), "k": round(k, 6),
               "span_efficiency": round(design.reference_area_m2 / (math.pi * design.reference_span_m**2 * k), 5)}


def _with_induced(c: np.ndarray, k: float) -> np.ndarray:
    out = c.copy()
    out[:, 0] += k * (c[:, 1] ** 2 + c[:, 2] ** 2)
    return out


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
    f = wind_to_body(c[:, 0:3], alpha, beta)
    dfy = wind_to_body(c_wing_beta0[:, 0:3], alpha, np.zeros_like(beta))[:, 1] \
        - wind_to_body(c_wing[:, 0:3], alpha, beta)[:, 1]
    f[:, 1] += dfy
    dm = np.cross(r_wing, np.column_stack([np.zeros_like(dfy), dfy, np.zeros_like(dfy)]))
    out = c.copy()
    out[:, 0:3] = body_to_wind(f, alpha, beta)
    out[:, 3:6] += dm / np.array([span, chord, span])
    return out


def _smoothstep(u):
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


class PostStall:
    """Viterna-Corrigan post-stall model of one lifting surface, blended onto AeroBuildup's.

    Per speed: the stall point ``(a_s, CL_s, CD_s)`` (AeroBuildup's lift maximum of the surface
    alone at zero sideslip, located to a fraction of the 0.25-deg search grid by a parabola
    through the largest three; its drag with the airplane's induced-drag factor ``k``) and the
    model's constants; coefficients on the kite's reference area. See the module docstring for the
    formulas and their source.
    """

    SEARCH_DEG = np.arange(0.0, 45.0001, 0.25)

    def __init__(self, design, surface: str, speeds, blend_deg: float, k_induced: float):
        self.design, self.surface, self.blend_deg, self.k = design, surface, float(blend_deg), k_induced
        geo = design.geometry.surface(surface)
        self.area_ratio = geo.area_m2 / design.reference_area_m2        # surface area / S_ref
        self.aspect_ratio = geo.aspect_ratio
        self.cd_max = 1.11 + 0.018 * min(self.aspect_ratio, 50.0)         # on the surface's own area
        self.stall = {}
        a = self.SEARCH_DEG
        for v in np.unique(np.asarray(speeds, float)):
            c = self._aerobuildup(a, np.full_like(a, v))
            k = int(np.argmax(c[:, 1]))
            k = min(max(k, 1), len(a) - 2)
            y0, y1, y2 = c[k - 1:k + 2, 1]
            shift = 0.5 * (y0 - y2) / (y0 - 2.0 * y1 + y2)               # vertex of the parabola, in steps
            a_s = float(a[k] + shift * (a[1] - a[0]))
            cs = self._aerobuildup(np.array([a_s]), np.full(1, v))[0]
            self.stall[float(v)] = (a_s, float(cs[1]) / self.area_ratio, float(cs[0]) / self.area_ratio)

    def _aerobuildup(self, alpha_deg, speed) -> np.ndarray:
        """The surface alone at zero sideslip, its drag with its own induced drag."""
        z = 0.0 * alpha_deg
        return _with_induced(_run(self.design, alpha_deg, z, speed, z, 0.0, include={self.surface}), self.k)

    def viterna(self, alpha_deg, v) -> tuple[np.ndarray, np.ndarray]:
        """Viterna-Corrigan ``CL, CD`` (on the surface's own area) at ``alpha_deg`` for speed ``v``."""
        a_s, cl_s, cd_s = self.stall[float(v)]
        s, c = math.sin(math.radians(a_s)), math.cos(math.radians(a_s))
        b1 = self.cd_max
        a1 = 0.5 * b1
        a2 = (cl_s - b1 * s * c) * s / c**2
        b2 = (cd_s - b1 * s**2) / c
        a = np.radians(np.asarray(alpha_deg, float))
        return a1 * np.sin(2.0 * a) + a2 * np.cos(a) ** 2 / np.sin(a), b1 * np.sin(a) ** 2 + b2 * np.cos(a)

    def weight(self, alpha_deg, v) -> np.ndarray:
        return _smoothstep((np.asarray(alpha_deg, float) - self.stall[float(v)][0]) / self.blend_deg)

    def increment(self, alpha_deg, speed) -> np.ndarray:
        """Change ``[dCD, dCL, dCm]`` (wind axes at zero sideslip, the kite's reference) from the
        surface's AeroBuildup lift and drag to the blended model, at flat arrays of conditions."""
        alpha_deg, speed = np.asarray(alpha_deg, float), np.asarray(speed, float)
        out = np.zeros((len(alpha_deg), 3))
        for v in np.unique(speed):
            on = (speed == v) & (self.weight(alpha_deg, v) > 0.0)
            if not on.any():
                continue
            a = alpha_deg[on]
            ab = self._aerobuildup(a, np.full_like(a, v))
            cl_vc, cd_vc = self.viterna(a, v)
            w = self.weight(a, v)
            d_cd = w * (cd_vc * self.area_ratio - ab[:, 0])
            d_cl = w * (cl_vc * self.area_ratio - ab[:, 1])
            out[on, 0], out[on, 1] = d_cd, d_cl
            out[on, 2] = self._moment_of(ab, a, d_cd, d_cl)
        return out

    def _moment_of(self, ab, alpha_deg, d_cd, d_cl) -> np.ndarray:
        """Pitch moment of a force change on the line of action of the surface's own force: the
        point where that line meets the surface's mean height (body axes, from the mass centre)."""
        d = self.design
        a = np.radians(alpha_deg)
        fx, fz = -ab[:, 0] * np.cos(a) + ab[:, 1] * np.sin(a), -ab[:, 0] * np.sin(a) - ab[:, 1] * np.cos(a)
        dfx, dfz = -d_cd * np.cos(a) + d_cl * np.sin(a), -d_cd * np.sin(a) - d_cl * np.cos(a)
        strips = d.geometry.surface(self.surface).strips()
        areas = np.array([st.width_m * st.chord_m for st in strips])
        z = float(areas @ np.array([st.mid_chord_m[2] for st in strips]) / areas.sum()) - d.mass_centre_design_m[2]
        my = ab[:, 4] * d.reference_chord_m                        # M_y = z F_x - x F_z (per qbar S)
        x = (z * fx - my) / fz
        return (z * dfx - x * dfz) / d.reference_chord_m

    def describe(self) -> dict:
        return {"surface": self.surface, "aspect_ratio": round(self.aspect_ratio, 4),
                "cd_max": round(self.cd_max, 5), "blend_deg": self.blend_deg,
                "stall_alpha_deg": [round(s[0], 4) for s in self.stall.values()],
                "stall_cl": [round(s[1], 5) for s in self.stall.values()],
                "speeds_m_s": list(self.stall)}


def downwash_deg(design, main_wing: str, alpha_deg, speed, post: list[PostStall]) -> np.ndarray:
    """Lifting-line downwash behind the main wing, ``eps = 2 CL_w / (pi AR_w)`` (deg), from the
    wing alone at zero sideslip with its post-stall model; ``CL_w`` on the wing's own area."""
    alpha_deg, speed = np.asarray(alpha_deg, float), np.asarray(speed, float)
    geo = design.geometry.surface(main_wing)
    cl = _run(design, alpha_deg, 0.0 * alpha_deg, speed, 0.0 * speed, 0.0, include={main_wing})[:, 1]
    for ps in post:
        if ps.surface == main_wing:
            cl = cl + ps.increment(alpha_deg, speed)[:, 1]
    cl_own = cl * design.reference_area_m2 / geo.area_m2
    return np.degrees(2.0 * cl_own / (math.pi * geo.aspect_ratio))


def _in_downwash(design, surfaces, alpha_deg, beta_deg, speed, r, eps_deg) -> np.ndarray:
    """The surfaces at ``alpha - eps``, their lift, side force and profile drag taken as the kite's.

    The lift is not tilted back by ``eps``: that tilt, the tail's drag in the wing's downwash, is
    the cross term ``2 CL_w CL_t / (pi AR e) = CL_t eps / e`` of the airplane's induced drag
    ``(CL_w + CL_t)^2 / (pi AR e)`` (:func:`induced_drag_factor`), which has it already.
    """
    return _run(design, alpha_deg - eps_deg, beta_deg, speed, r, 0.0, include=set(surfaces))


def _reference_speed(speed) -> float:
    """The grid's middle speed level (the lower of the two middle ones for an even count): the
    summaries at one speed need a level the post-stall blend was anchored at, which a median of
    an even count is not."""
    levels = np.unique(np.asarray(speed, dtype=float))
    return float(levels[(levels.size - 1) // 2])


def analyse(design, grid: dict, progress=None) -> CoefficientTable:
    """Run the design's grid and return the corrected body-frame table.

    ``grid`` is the design file's ``[hydro.analysis]``: the five levels, ``main_wing`` (the wing
    whose side force is corrected and whose lift sets the downwash; default ``"wing"``),
    ``downwash_surfaces`` (default none), ``post_stall_surfaces`` (default ``[main_wing]``) and
    ``stall_blend_deg`` (default 4).
    """
    alpha = np.asarray(grid["alpha_deg"], float)
    beta = np.asarray(grid["beta_deg"], float)
    speed = np.asarray(grid["speed_m_s"], float)
    rhat = np.asarray(grid["yaw_rate_hat"], float)
    rudder = np.asarray(grid["rudder_deg"], float)
    main_wing = grid.get("main_wing", "wing")
    washed = tuple(grid.get("downwash_surfaces", ()))
    k_induced, induced_info = induced_drag_factor(design)
    post = [PostStall(design, s, speed, grid.get("stall_blend_deg", 4.0), k_induced)
            for s in grid.get("post_stall_surfaces", [main_wing])]
    pts = np.array(list(itertools.product(alpha, beta, speed, rhat)))
    a, b, v, rh = pts.T
    r = rh * 2.0 * v / design.reference_span_m
    ratio, fin_info = fin_slope_ratio(design, _reference_speed(speed))
    r_wing = _quarter_chord_centroid(design, main_wing)
    base = _run(design, a, b, v, r, 0.0, exclude=washed)
    tail = _in_downwash(design, washed, a, b, v, r, downwash_deg(design, main_wing, a, v, post)) if washed else 0.0
    stall = _post_stall_rows(post, a, b, v)
    wing = _run(design, a, b, v, r, 0.0, include={main_wing})
    wing_b0 = _run(design, a, 0.0 * b, v, r, 0.0, include={main_wing})
    rows_in, rows_out = [], []
    a_rad, b_rad = np.radians(a), np.radians(b)
    for k, d in enumerate(rudder):
        full = base if d == 0.0 else _run(design, a, b, v, r, float(d), exclude=washed)
        c = _side_force_fix(base + ratio * (full - base) + tail, wing, wing_b0, a_rad, b_rad, r_wing,
                            design.reference_span_m, design.reference_chord_m)
        c = _with_induced(c, k_induced) + stall
        rows_in.append(np.column_stack([a_rad, b_rad, v, r, np.full_like(a, math.radians(d))]))
        rows_out.append(c)
        if progress is not None:
            progress(k + 1, len(rudder))
    prov = _provenance(design, main_wing, washed, speed, post, k_induced, induced_info, ratio, fin_info)
    return CoefficientTable(np.concatenate(rows_in), np.concatenate(rows_out), "body_frd", "wind", "deflection",
                            tuple(design.mass_centre_design_m), prov)


def _quarter_chord_centroid(design, surface: str) -> np.ndarray:
    """The area centroid of a surface's quarter-chord points, from the mass centre (body axes), in
    the symmetry plane (``y = 0``): where its side force acts (:func:`_side_force_fix`)."""
    strips = design.geometry.surface(surface).strips()
    areas = np.array([st.width_m * st.chord_m for st in strips])
    quarter = np.array([st.mid_chord_m - 0.25 * st.chord_m * st.chord_axis for st in strips])
    r = (areas[:, None] * quarter).sum(0) / areas.sum() - design.mass_centre_design_m
    r[1] = 0.0
    return r


def _provenance(design, main_wing, washed, speed, post, k_induced, induced_info, ratio, fin_info) -> dict:
    """The table's provenance: the tool, the geometry, the corrections with their figures, the
    damping derivatives, and the drag budget and (with a downwash) the pitch stiffness at trim."""
    prov = {
        "tool": f"AeroSandbox {_asb().__version__} AeroBuildup (NeuralFoil sections), seawater rho "
                f"{design.water_density_kg_m3} kg/m^3, mu {SEAWATER['dynamic_viscosity_pa_s']} Pa s",
        "geometry": _relative_source(design.source),
        "date": _dt.date.today().isoformat(),
        "rudder_correction": f"increments scaled by the fin's 3-D/2-D lift-slope ratio {ratio:.3f} "
                             f"({fin_info['fin_slope_3d_per_rad']:.3f} / "
                             f"{fin_info['section_slope_2d_per_rad']:.3f} per rad, "
                             f"Re {fin_info['reynolds']:.2e})",
        "side_force_correction": f"body-axis side force of surface {main_wing!r} held at its beta = 0 value",
        "induced_drag": {"model": "(CL^2 + CY^2) k of the whole airplane, AeroBuildup's k times Nita and "
                                  "Scholz's k_e,D0 (profile drag's rise with lift is in the sections)",
                         **induced_info},
        "post_stall": {"model": "Viterna-Corrigan flat plate (NASA CP-2230, 1982), CD_max = 1.11 + 0.018 AR, "
                                "anchored at the AeroBuildup lift maximum, smoothstep blend",
                       "surfaces": [ps.describe() for ps in post]},
        "damping_derivatives": damping_derivatives(design, main_wing),
    }
    prov["drag_budget"] = aerobuildup_drag_budget(design, main_wing, washed, _reference_speed(speed), post,
                                                  k_induced)
    if washed:
        prov["downwash"] = downwash_summary(design, main_wing, washed, speed, post)
        prov["pitch_stiffness"] = aerobuildup_pitch_stiffness(design, main_wing, washed, _reference_speed(speed),
                                                              post, k_induced)
    return prov


def _post_stall_rows(post, a, b, v) -> np.ndarray:
    """The post-stall increments of every surface at the table's rows: a body-axis force change in
    the x-z plane (the same at any sideslip), turned into the row's wind axes, and its moment."""
    out = np.zeros((len(a), 6))
    for ps in post:
        inc = ps.increment(a, v)
        ar = np.radians(a)
        fx = -inc[:, 0] * np.cos(ar) + inc[:, 1] * np.sin(ar)
        fz = -inc[:, 0] * np.sin(ar) - inc[:, 1] * np.cos(ar)
        out[:, 0:3] += body_to_wind(np.column_stack([fx, 0.0 * fx, fz]), ar, np.radians(b))
        out[:, 4] += inc[:, 2]
    return out


def downwash_summary(design, main_wing, washed, speed, post) -> dict:
    """``eps0`` and ``d eps / d alpha`` of the lifting-line downwash (linear part, -4..8 deg)."""
    a = np.arange(-4.0, 8.01, 1.0)
    v = np.full_like(a, _reference_speed(speed))
    eps = downwash_deg(design, main_wing, a, v, post)
    slope, eps0 = np.polyfit(a, eps, 1)
    return {"model": "eps = 2 CL_w / (pi AR_w), Prandtl lifting line, far wake (Nelson 1998, eqs. 2.23-2.24)",
            "surfaces": list(washed), "wing_aspect_ratio": round(design.geometry.surface(main_wing).aspect_ratio, 4),
            "eps0_deg": round(float(eps0), 5), "deps_dalpha": round(float(slope), 5)}


def aerobuildup_drag_budget(design, main_wing, washed, v, post, k_induced) -> dict:
    """Drag per qbar S at trim (beta, r, rudder 0) by component: each surface's and body's profile
    drag (the washed surfaces at ``alpha - eps``), the airplane's induced drag, and the post-stall
    change (zero below the stall); they add up to the table's CD there."""
    a = np.array([math.degrees(design.trim_alpha_rad)])
    z, vv = np.zeros(1), np.full(1, v)
    eps = downwash_deg(design, main_wing, a, vv, post) if washed else 0.0 * a
    parts, total = {}, np.zeros(6)
    for name in [s.name for s in design.geometry.surfaces] + [b.name for b in design.geometry.bodies]:
        e = eps if name in washed else 0.0 * a
        c = _run(design, a - e, z, vv, z, 0.0, include={name})[0]
        parts[name] = round(float(c[0]), 6)
        total += c
    parts["induced"] = round(float(k_induced * (total[1] ** 2 + total[2] ** 2)), 6)
    parts["post_stall"] = round(float(sum(ps.increment(a, vv)[0, 0] for ps in post)), 6)
    return {"alpha_deg": float(a[0]), "speed_m_s": v, "parts": parts}


def aerobuildup_pitch_stiffness(design, main_wing, washed, v, post, k_induced, half_step_deg: float = 0.5) -> dict:
    """Longitudinal coefficients at trim (beta, r, rudder 0) with the downwash surfaces at the
    free stream (as AeroBuildup has them) and in the downwash: body-axis ``CX, CZ``, ``Cm`` about
    the mass centre, their alpha derivatives (per rad), the kite's ``CL_alpha`` and the washed
    surfaces' share of it, by central differences of AeroBuildup."""
    a0 = math.degrees(design.trim_alpha_rad)
    a = np.array([a0 - half_step_deg, a0, a0 + half_step_deg])
    z = np.zeros(3)
    vv = np.full(3, v)
    rest = _run(design, a, z, vv, z, 0.0, exclude=set(washed))
    eps = downwash_deg(design, main_wing, a, vv, post)
    out = {}
    for label, e in (("free_stream_tail", 0.0 * eps), ("downwash", eps)):
        tail = _in_downwash(design, washed, a, z, vv, z, e)
        c = _with_induced(rest + tail, k_induced)
        f = wind_to_body(c[:, 0:3], np.radians(a), z)
        h = math.radians(2.0 * half_step_deg)
        tail_cl = tail[:, 1]
        out[label] = {"cx": float(f[1, 0]), "cz": float(f[1, 2]), "cm": float(c[1, 4]),
                      "dcx_dalpha": float(f[2, 0] - f[0, 0]) / h, "dcz_dalpha": float(f[2, 2] - f[0, 2]) / h,
                      "dcm_dalpha": float(c[2, 4] - c[0, 4]) / h,
                      "cl_alpha": float(c[2, 1] - c[0, 1]) / h, "tail_cl_alpha": float(tail_cl[2] - tail_cl[0]) / h}
    return {"alpha_deg": a0, "speed_m_s": v, **out}


def _relative_source(source: str) -> str:
    """The design file's path relative to the repository (its name alone outside it)."""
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

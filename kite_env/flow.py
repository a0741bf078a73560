"""Tidal flow: speed and direction in time, shear with height, turbulence (DESIGN.md section 7).

``v_c(t, p)`` in NED is a pure function of time and place given the seed, so RK4 stages, replays
and the vector env agree:

* tidal speed ``s(t) = speed + amplitude sin(2 pi t / period + phase)
  + s2_amplitude sin(2 pi t / s2_period + s2_phase)``, signed: the water flows towards
  ``direction_deg`` (flood) while ``s >= 0`` and towards ``ebb_direction_deg`` while ``s < 0``
  (two angles, as in the thesis). The first constituent is M2 by default, the optional second
  S2, whose beat with M2 is the spring-neap cycle (14.77 days). Or speed and direction from a
  site table over time and height (bilinear);
* shear with height ``h`` above the seabed (z = 0; the surface is z = -water_depth_m), a power
  law ``(h / h_ref)^shear_exponent`` with ``h_ref`` the surface by default, so ``speed`` is the
  surface speed; ``h`` is held within [0.5 m, water depth];
* turbulence: three Ornstein-Uhlenbeck components with integral time scale
  ``turbulence_time_s``, standard deviations ``turbulence_intensity * |mean speed|`` times 1,
  0.75, 0.56 (longitudinal, lateral, vertical; ratios measured in tidal channels), sampled
  exactly on knots 1/4 of the time scale apart (at most 1 s) from the seeded generator and
  interpolated linearly; spatially uniform (frozen over the kite's figure eight).

The same compiled kernel :func:`flow_eval_t` serves :meth:`TidalFlow.velocity` and the plant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from kite_env._config import check_array, check_number

_JIT = {"cache": True, "nogil": True}

# Layout of a flow's parameter row (what the compiled plant sees, one row per kite).
F_MEAN, F_AMP, F_OMEGA, F_PHASE = 0, 1, 2, 3
F_FLOOD_C, F_FLOOD_S, F_EBB_C, F_EBB_S = 4, 5, 6, 7
F_SHEAR, F_HREF, F_DEPTH, F_TI = 8, 9, 10, 11
F_KNOT_DT, F_KNOT_N, F_SITE = 12, 13, 14
F_AMP2, F_OMEGA2, F_PHASE2 = 15, 16, 17      # the second tidal constituent (S2: spring-neap)
FLOW_ROW_SIZE = 18

TURBULENCE_RATIOS = (1.0, 0.75, 0.56)
MIN_HEIGHT_M = 0.5


@njit(**_JIT)
def _knot_interp(knots, n_knots, dt_knot, t):
    """Unit OU sample (3 components) and its time derivative, linear between knots."""
    if n_knots < 2:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    u = t / dt_knot
    if u < 0.0:
        u = 0.0
    i = int(u)
    if i > n_knots - 2:
        i = n_knots - 2
    f = u - i
    if f > 1.0:
        f = 1.0
    a0 = knots[i, 0] + f * (knots[i + 1, 0] - knots[i, 0])
    a1 = knots[i, 1] + f * (knots[i + 1, 1] - knots[i, 1])
    a2 = knots[i, 2] + f * (knots[i + 1, 2] - knots[i, 2])
    return (a0, a1, a2, (knots[i + 1, 0] - knots[i, 0]) / dt_knot,
            (knots[i + 1, 1] - knots[i, 1]) / dt_knot, (knots[i + 1, 2] - knots[i, 2]) / dt_knot)


@njit(**_JIT)
def _site_mean(site_v, site_t, site_h, k, t, h):
    """Bilinear north/east velocity of site table ``k`` and its t and h derivatives."""
    nt = site_t.shape[1]
    nh = site_h.shape[1]
    # time index (clamped)
    i = 0
    while i < nt - 2 and site_t[k, i + 1] <= t:
        i += 1
    j = 0
    while j < nh - 2 and site_h[k, j + 1] <= h:
        j += 1
    dt = site_t[k, i + 1] - site_t[k, i]
    dh = site_h[k, j + 1] - site_h[k, j]
    ft = min(max((t - site_t[k, i]) / dt, 0.0), 1.0)
    fh = min(max((h - site_h[k, j]) / dh, 0.0), 1.0)
    in_t = 1.0 if site_t[k, 0] < t < site_t[k, nt - 1] else 0.0
    in_h = 1.0 if site_h[k, 0] < h < site_h[k, nh - 1] else 0.0
    n00, n01, n10, n11 = site_v[k, i, j, 0], site_v[k, i, j + 1, 0], site_v[k, i + 1, j, 0], site_v[k, i + 1, j + 1, 0]
    e00, e01, e10, e11 = site_v[k, i, j, 1], site_v[k, i, j + 1, 1], site_v[k, i + 1, j, 1], site_v[k, i + 1, j + 1, 1]
    vn = (1 - ft) * ((1 - fh) * n00 + fh * n01) + ft * ((1 - fh) * n10 + fh * n11)
    ve = (1 - ft) * ((1 - fh) * e00 + fh * e01) + ft * ((1 - fh) * e10 + fh * e11)
    vn_t = in_t * ((1 - fh) * (n10 - n00) + fh * (n11 - n01)) / dt
    ve_t = in_t * ((1 - fh) * (e10 - e00) + fh * (e11 - e01)) / dt
    vn_h = in_h * ((1 - ft) * (n01 - n00) + ft * (n11 - n10)) / dh
    ve_h = in_h * ((1 - ft) * (e01 - e00) + ft * (e11 - e10)) / dh
    return vn, ve, vn_t, ve_t, vn_h, ve_h


@njit(**_JIT)
def mean_flow_t(t, z, row, site_v, site_t, site_h):
    """The mean (not turbulent) flow at time ``t`` and depth coordinate ``z`` with its rates.

    Returns ``(vn, ve, vn_t, ve_t, vn_h, ve_h, speed, speed_t, speed_h, ec, es, ec_t, es_t, ec_h,
    es_h)``: north and east velocity and their derivatives in time and in height ``h = -z`` above
    the seabed, the speed and the unit direction (ec, es) with their derivatives.
    """
    depth = row[F_DEPTH]
    h = -z
    shear_active = 1.0
    if h < MIN_HEIGHT_M:
        h = MIN_HEIGHT_M
        shear_active = 0.0
    elif h > depth:
        h = depth
        shear_active = 0.0
    alpha = row[F_SHEAR]
    if alpha != 0.0:
        shear = (h / row[F_HREF]) ** alpha
        dshear = shear_active * alpha * shear / h
    else:
        shear = 1.0
        dshear = 0.0
    site = int(row[F_SITE])
    ec_t = es_t = ec_h = es_h = 0.0
    if site >= 0:
        vn, ve, vn_t, ve_t, vn_h, ve_h = _site_mean(site_v, site_t, site_h, site, t, h)
        speed = math.sqrt(vn * vn + ve * ve)
        if speed > 1e-9:
            ec, es = vn / speed, ve / speed
            speed_t = (vn * vn_t + ve * ve_t) / speed
            speed_h = (vn * vn_h + ve * ve_h) / speed
            ec_t, es_t = (vn_t - ec * speed_t) / speed, (ve_t - es * speed_t) / speed
            ec_h, es_h = (vn_h - ec * speed_h) / speed, (ve_h - es * speed_h) / speed
        else:
            ec, es = row[F_FLOOD_C], row[F_FLOOD_S]
            speed_t = 0.0
            speed_h = 0.0
    else:                                           # the direction is fixed between the tides
        ph = row[F_OMEGA] * t + row[F_PHASE]
        ph2 = row[F_OMEGA2] * t + row[F_PHASE2]
        s = row[F_MEAN] + row[F_AMP] * math.sin(ph) + row[F_AMP2] * math.sin(ph2)
        s_t = row[F_AMP] * row[F_OMEGA] * math.cos(ph) + row[F_AMP2] * row[F_OMEGA2] * math.cos(ph2)
        if s >= 0.0:
            ec, es = row[F_FLOOD_C], row[F_FLOOD_S]
        else:
            ec, es = row[F_EBB_C], row[F_EBB_S]
            s, s_t = -s, -s_t
        speed = s * shear
        speed_t = s_t * shear
        speed_h = s * dshear
        vn, ve = speed * ec, speed * es
        vn_t, ve_t = speed_t * ec, speed_t * es
        vn_h, ve_h = speed_h * ec, speed_h * es
    return vn, ve, vn_t, ve_t, vn_h, ve_h, speed, speed_t, speed_h, ec, es, ec_t, es_t, ec_h, es_h


@njit(**_JIT)
def flow_eval_t(t, z, row, knots, site_v, site_t, site_h):
    """Flow velocity (NED) at time ``t`` and depth coordinate ``z``, with its partial derivatives.

    Returns ``(vn, ve, vd, dvn/dt, dve/dt, dvd/dt, dvn/dh, dve/dh, dvd/dh)`` where ``h = -z`` is
    the height above the seabed.
    """
    (vn, ve, vn_t, ve_t, vn_h, ve_h, speed, speed_t, speed_h,
     ec, es, ec_t, es_t, ec_h, es_h) = mean_flow_t(t, z, row, site_v, site_t, site_h)
    vd = 0.0
    vd_t = 0.0
    vd_h = 0.0
    ti = row[F_TI]
    if ti > 0.0:
        a0, a1, a2, a0t, a1t, a2t = _knot_interp(knots, int(row[F_KNOT_N]), row[F_KNOT_DT], t)
        # longitudinal along the local mean direction, lateral 90 deg to its right, vertical down
        sig = ti * speed
        sig_t = ti * speed_t
        sig_h = ti * speed_h
        l0 = TURBULENCE_RATIOS[0]
        l1 = TURBULENCE_RATIOS[1]
        l2 = TURBULENCE_RATIOS[2]
        tn = l0 * a0 * ec - l1 * a1 * es
        te = l0 * a0 * es + l1 * a1 * ec
        tn_t = l0 * (a0t * ec + a0 * ec_t) - l1 * (a1t * es + a1 * es_t)
        te_t = l0 * (a0t * es + a0 * es_t) + l1 * (a1t * ec + a1 * ec_t)
        tn_h = l0 * a0 * ec_h - l1 * a1 * es_h
        te_h = l0 * a0 * es_h + l1 * a1 * ec_h
        vn += sig * tn
        ve += sig * te
        vd += sig * l2 * a2
        vn_t += sig_t * tn + sig * tn_t
        ve_t += sig_t * te + sig * te_t
        vd_t += sig_t * l2 * a2 + sig * l2 * a2t
        vn_h += sig_h * tn + sig * tn_h
        ve_h += sig_h * te + sig * te_h
        vd_h += sig_h * l2 * a2
    return vn, ve, vd, vn_t, ve_t, vd_t, vn_h, ve_h, vd_h


@njit(**_JIT)
def _ou_recursion(noise, a, start, continued):
    """Exact Ornstein-Uhlenbeck samples of unit variance from unit normals: ``x_k = a x_{k-1} +
    sqrt(1 - a^2) n_k``, starting from ``start`` when continuing a series, else from ``n_0``."""
    out = np.empty_like(noise)
    b = math.sqrt(1.0 - a * a)
    for j in range(noise.shape[1]):
        out[0, j] = a * start[j] + b * noise[0, j] if continued else noise[0, j]
    for i in range(1, noise.shape[0]):
        for j in range(noise.shape[1]):
            out[i, j] = a * out[i - 1, j] + b * noise[i, j]
    return out


@dataclass(frozen=True)
class SiteTable:
    """Measured flow at a site: speed (m/s) and direction (deg, towards) over time and height."""

    time_s: np.ndarray          # (nt,), increasing
    height_m: np.ndarray        # (nh,), increasing, above the seabed
    speed_m_s: np.ndarray       # (nt, nh)
    direction_deg: np.ndarray   # (nt, nh)

    def __post_init__(self):
        t = check_array("site.time_s", self.time_s, np.shape(self.time_s))
        h = check_array("site.height_m", self.height_m, np.shape(self.height_m))
        for name, a in (("site.time_s", t), ("site.height_m", h)):
            if a.ndim != 1 or a.size < 2 or np.any(np.diff(a) <= 0):
                raise ValueError(f"{name}: must be a strictly increasing 1-D array of at least 2 values")
        check_array("site.speed_m_s", self.speed_m_s, (t.size, h.size))
        check_array("site.direction_deg", self.direction_deg, (t.size, h.size))
        if np.any(np.asarray(self.speed_m_s) < 0):
            raise ValueError("site.speed_m_s: must be in [0, inf)")

    @classmethod
    def read_csv(cls, path) -> SiteTable:
        """A CSV with columns ``time_s, height_m, speed_m_s, direction_deg`` on a full grid, checked
        row by row (:func:`kite_env.site.read_site_table`)."""
        from kite_env.site import read_site_table

        return read_site_table(path)

    def velocity_grid(self) -> np.ndarray:
        """North/east components on the grid, shape (nt, nh, 2)."""
        rad = np.radians(self.direction_deg)
        return np.stack([self.speed_m_s * np.cos(rad), self.speed_m_s * np.sin(rad)], -1)


class TidalFlow:
    """Steady, tidal, sheared and turbulent flow; see the module docstring.

    Arguments (SI, angles in degrees): ``speed`` mean (surface) speed, m/s, signed;
    ``direction_deg`` flood direction (towards, 0 = north, 90 = east); ``ebb_direction_deg`` (default
    the opposite of the flood); ``amplitude`` tidal amplitude, m/s; ``period_s`` tidal period (M2
    44 714 s); ``phase_deg``; ``s2_amplitude``, ``s2_period_s`` (S2 43 200 s), ``s2_phase_deg`` a
    second constituent (the spring-neap modulation); ``shear_exponent`` power-law exponent (1/7 typical, 0 = uniform);
    ``shear_reference_height_m`` (default the surface); ``turbulence_intensity`` (0..0.5);
    ``turbulence_time_s`` integral time scale; ``seed`` of the turbulence; ``water_depth_m``;
    ``site`` a :class:`SiteTable` replacing speed, direction and tide.
    """

    KNOT_FRACTION = 0.25        # knot spacing as a fraction of the turbulence time scale
    MAX_KNOT_DT_S = 1.0
    CHUNK_KNOTS = 512

    def __init__(self, speed: float = 1.6, direction_deg: float = 0.0, ebb_direction_deg: float | None = None,
                 amplitude: float = 0.0, period_s: float = 44714.0, phase_deg: float = 0.0,
                 s2_amplitude: float = 0.0, s2_period_s: float = 43200.0, s2_phase_deg: float = 0.0,
                 shear_exponent: float = 0.0, shear_reference_height_m: float | None = None,
                 turbulence_intensity: float = 0.0, turbulence_time_s: float = 10.0, seed: int | None = 0,
                 water_depth_m: float = 100.0, site: SiteTable | None = None):
        self.speed = check_number("flow.speed", speed, -5.0, 5.0)
        self.direction_deg = check_number("flow.direction_deg", direction_deg, -360.0, 720.0)
        ebb = (self.direction_deg + 180.0) if ebb_direction_deg is None else ebb_direction_deg
        self.ebb_direction_deg = check_number("flow.ebb_direction_deg", ebb, -360.0, 720.0)
        self.amplitude = check_number("flow.amplitude", amplitude, 0.0, 5.0)
        self.period_s = check_number("flow.period_s", period_s, 1.0, 1e7)
        self.phase_deg = check_number("flow.phase_deg", phase_deg, -360.0, 360.0)
        self.s2_amplitude = check_number("flow.s2_amplitude", s2_amplitude, 0.0, 5.0)
        self.s2_period_s = check_number("flow.s2_period_s", s2_period_s, 1.0, 1e7)
        self.s2_phase_deg = check_number("flow.s2_phase_deg", s2_phase_deg, -360.0, 360.0)
        self.shear_exponent = check_number("flow.shear_exponent", shear_exponent, 0.0, 1.0)
        self.water_depth_m = check_number("flow.water_depth_m", water_depth_m, 5.0, 1000.0)
        href = self.water_depth_m if shear_reference_height_m is None else shear_reference_height_m
        self.shear_reference_height_m = check_number("flow.shear_reference_height_m", href, MIN_HEIGHT_M, 1000.0)
        self.turbulence_intensity = check_number("flow.turbulence_intensity", turbulence_intensity, 0.0, 0.5)
        self.turbulence_time_s = check_number("flow.turbulence_time_s", turbulence_time_s, 0.1, 3600.0)
        self.seed = seed
        self.site = site
        self._knots = np.zeros((0, 3))
        self._rng = np.random.default_rng(seed)
        self._row = self._make_row()
        if site is not None:
            grid = site.velocity_grid()
            self._site = (grid[None], np.asarray(site.time_s, float)[None], np.asarray(site.height_m, float)[None])
        else:
            self._site = empty_site_arrays()

    @classmethod
    def from_config(cls, cfg: dict | None = None, **overrides) -> TidalFlow:
        cfg = dict(cfg or {}, **overrides)
        site = cfg.pop("site", None)
        if isinstance(site, str):
            site = SiteTable.read_csv(site)
        try:
            return cls(site=site, **cfg)
        except TypeError as e:
            raise ValueError(f"flow: {e}") from None

    @property
    def knot_dt_s(self) -> float:
        return min(self.KNOT_FRACTION * self.turbulence_time_s, self.MAX_KNOT_DT_S)

    def _make_row(self) -> np.ndarray:
        row = np.zeros(FLOW_ROW_SIZE)
        row[F_MEAN] = self.speed
        row[F_AMP] = self.amplitude
        row[F_OMEGA] = 2.0 * math.pi / self.period_s
        row[F_PHASE] = math.radians(self.phase_deg)
        row[F_AMP2] = self.s2_amplitude
        row[F_OMEGA2] = 2.0 * math.pi / self.s2_period_s
        row[F_PHASE2] = math.radians(self.s2_phase_deg)
        fl, eb = math.radians(self.direction_deg), math.radians(self.ebb_direction_deg)
        row[F_FLOOD_C], row[F_FLOOD_S] = math.cos(fl), math.sin(fl)
        row[F_EBB_C], row[F_EBB_S] = math.cos(eb), math.sin(eb)
        row[F_SHEAR] = self.shear_exponent
        row[F_HREF] = self.shear_reference_height_m
        row[F_DEPTH] = self.water_depth_m
        row[F_TI] = self.turbulence_intensity
        row[F_KNOT_DT] = self.knot_dt_s
        row[F_SITE] = 0.0 if self.site is not None else -1.0
        return row

    def ensure_horizon(self, t_max: float) -> None:
        """Generate turbulence knots covering [0, t_max] (extends, never redraws)."""
        if self.turbulence_intensity <= 0.0:
            return
        needed = int(math.ceil(t_max / self.knot_dt_s)) + 2
        while self._knots.shape[0] < needed:
            # the first chunk covers the horizon asked for; later ones extend it in fixed chunks
            n = needed if self._knots.shape[0] == 0 else self.CHUNK_KNOTS
            self._knots = np.concatenate([self._knots, self._ou_chunk(n)])
        self._row[F_KNOT_N] = self._knots.shape[0]

    def _ou_chunk(self, n: int) -> np.ndarray:
        a = math.exp(-self.knot_dt_s / self.turbulence_time_s)
        noise = self._rng.standard_normal((n, 3))
        start = self._knots[-1] if self._knots.shape[0] else np.zeros(3)
        return _ou_recursion(noise, a, start, self._knots.shape[0] > 0)

    def arrays(self, t_max: float):
        """``(row, knots, site_v, site_t, site_h)`` for the compiled plant, valid up to ``t_max``."""
        self.ensure_horizon(t_max)
        knots = self._knots if self._knots.shape[0] else np.zeros((1, 3))
        return (self._row, knots) + self._site

    def velocity(self, t: float, p_ned) -> np.ndarray:
        """Flow velocity (NED, m/s) at time ``t`` (s) and NED position ``p_ned`` (m)."""
        row, knots, sv, st, sh = self.arrays(float(t) + self.knot_dt_s)
        return np.array(flow_eval_t(float(t), float(np.asarray(p_ned)[2]), row, knots, sv, st, sh)[:3])

    def mean_direction_rad(self, t: float = 0.0) -> float:
        """Direction the mean flow (no turbulence) flows towards at time ``t`` (rad)."""
        m = mean_flow_t(float(t), -0.5 * self.water_depth_m, self._row, *self._site)
        return math.atan2(m[10], m[9])

    def __repr__(self) -> str:
        return (f"TidalFlow(speed={self.speed}, direction_deg={self.direction_deg}, amplitude={self.amplitude}, "
                f"s2_amplitude={self.s2_amplitude}, "
                f"shear_exponent={self.shear_exponent}, turbulence_intensity={self.turbulence_intensity}, "
                f"water_depth_m={self.water_depth_m}, site={'yes' if self.site else None})")


def empty_site_arrays():
    """Placeholder site arrays for flows without a site table (the kernel never reads them)."""
    return np.zeros((1, 2, 2, 2)), np.array([[0.0, 1.0]]), np.array([[0.0, 1.0]])

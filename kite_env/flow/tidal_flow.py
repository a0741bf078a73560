"""Tidal flow: speed and direction in time, shear with height, frozen turbulence (:doc:`/physics/flow`).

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
* turbulence, a frozen field carried by one convection velocity (Taylor's hypothesis): ``u'(t, p)
  = sigma(t) g(p - X_c(t))`` with ``g`` the random-mode field of :mod:`kite_env.flow.turbulence`
  (von Karman spectrum of integral length ``turbulence_length_m`` cut at ``turbulence_cutoff_m``,
  the kite's span; divergence-free with the anisotropy 1 : 0.75 : 0.56 along the flow's axis),
  ``U_c(t)`` the mean flow at the convection height ``turbulence_height_m``, ``sigma =
  turbulence_intensity x |U_c|`` and ``X_c(t) = int_0^t U_c dtau`` the water's displacement there,
  in closed form: for the tide ``X_c = f(h_c) (e_flood int s+ + e_ebb int s-)`` (the positive and
  negative parts of the sinusoid integrated piecewise between its zero crossings), for a site
  table the exact integral of its piecewise-linear time series (from the record time at t = 0).
  One velocity for every height keeps the field's gradients what its modes make them for hours
  (advected by each height's own mean flow, a sheared field's vertical gradients grow linearly
  with time). The field's length is fixed when the flow is built: ``turbulence_length_m``, by
  default ``turbulence_time_s`` times the flow's RMS speed (the tide's ``sqrt(speed^2 +
  amplitude^2 / 2)``, or a site table's RMS), so a fixed observer sees the integral time scale
  ``L / |U_c|`` shorten as the tide runs faster.

The same compiled kernel :func:`flow_eval_t` serves :class:`TidalFlow` and the plant; it returns
the flow and its rate along a path, ``dv/dt + (p_dot . grad) v``, which the added mass needs.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kite_env._config import check_number
from kite_env._numba import JIT_BORROW, JIT_INLINE
from kite_env._numba.layout import Layout
from kite_env.flow.site import SiteTable
from kite_env.flow.turbulence import SCRATCH_SIZE, draw_modes, empty_modes, min_length_m, mode_sum_t

# The flow's parameter row: what the compiled plant sees of a flow, one row per kite (kite_env._numba.layout;
# @njit kernels compile the offsets in)
FLOW_ROW = Layout(
    ("mean_speed", 1, "tidal speed's mean (surface), m/s, signed"),
    ("amplitude", 1, "first constituent's amplitude (M2), m/s"),
    ("angular_frequency", 1, "its 2 pi / period, rad/s"),
    ("phase", 1, "its phase, rad"),
    ("flood_cos", 1, "cos of the flood direction (towards, from north)"),
    ("flood_sin", 1, "sin of the flood direction"),
    ("ebb_cos", 1, "cos of the ebb direction"),
    ("ebb_sin", 1, "sin of the ebb direction"),
    ("shear_exponent", 1, "power-law exponent of the shear"),
    ("shear_reference_height", 1, "height above the seabed where the shear factor is 1, m"),
    ("water_depth", 1, "m"),
    ("turbulence_intensity", 1, "of the longitudinal component, a fraction of the local mean speed"),
    ("site_index", 1, "index of the site record in the site arrays; -1: none (tide and shear)"),
    # the tide's |s| integral (for the advection): phases of its up and down zero crossings, the
    # integrals over a positive half and a whole period (in phase), its value at t = 0
    ("tide_up_crossing", 1, "phase of the speed's up zero crossing, rad"),
    ("tide_down_crossing", 1, "phase of its down zero crossing, rad"),
    ("tide_positive_half_integral", 1, "int |s| dphase over the positive half"),
    ("tide_period_integral", 1, "int |s| dphase over a period; -1: the speed keeps its sign"),
    ("tide_integral_at_0", 1, "the |s| integral's value at t = 0"),
    ("cos_phase", 1, "cos of the first constituent's phase"),
    ("amplitude_2", 1, "second constituent's amplitude (S2: spring-neap), m/s"),
    ("angular_frequency_2", 1, "its 2 pi / period, rad/s"),
    ("phase_2", 1, "its phase, rad"),
    ("site_start_time", 1, "the site record's time at t = 0, s"),
    ("convection_height", 1, "height above the seabed whose mean flow carries the turbulence, m"),
    ("convection_shear", 1, "the shear factor at that height"),
)
F_MEAN_SPEED = FLOW_ROW["mean_speed"]
F_AMPLITUDE = FLOW_ROW["amplitude"]
F_ANGULAR_FREQUENCY = FLOW_ROW["angular_frequency"]
F_PHASE = FLOW_ROW["phase"]
F_FLOOD_COS = FLOW_ROW["flood_cos"]
F_FLOOD_SIN = FLOW_ROW["flood_sin"]
F_EBB_COS = FLOW_ROW["ebb_cos"]
F_EBB_SIN = FLOW_ROW["ebb_sin"]
F_SHEAR_EXPONENT = FLOW_ROW["shear_exponent"]
F_SHEAR_REFERENCE_HEIGHT = FLOW_ROW["shear_reference_height"]
F_WATER_DEPTH = FLOW_ROW["water_depth"]
F_TURBULENCE_INTENSITY = FLOW_ROW["turbulence_intensity"]
F_SITE_INDEX = FLOW_ROW["site_index"]
F_TIDE_UP_CROSSING = FLOW_ROW["tide_up_crossing"]
F_TIDE_DOWN_CROSSING = FLOW_ROW["tide_down_crossing"]
F_TIDE_POSITIVE_HALF_INTEGRAL = FLOW_ROW["tide_positive_half_integral"]
F_TIDE_PERIOD_INTEGRAL = FLOW_ROW["tide_period_integral"]
F_TIDE_INTEGRAL_AT_0 = FLOW_ROW["tide_integral_at_0"]
F_COS_PHASE = FLOW_ROW["cos_phase"]
F_AMPLITUDE_2 = FLOW_ROW["amplitude_2"]
F_ANGULAR_FREQUENCY_2 = FLOW_ROW["angular_frequency_2"]
F_PHASE_2 = FLOW_ROW["phase_2"]
F_SITE_START_TIME = FLOW_ROW["site_start_time"]
F_CONVECTION_HEIGHT = FLOW_ROW["convection_height"]
F_CONVECTION_SHEAR = FLOW_ROW["convection_shear"]
FLOW_ROW_SIZE = FLOW_ROW.size
FLOW_ROW.check_bound(globals(), "F_")

MIN_HEIGHT_M = 0.5


@njit(**JIT_BORROW)
def _segment(site_t, k, t):
    """Index ``i`` of the record segment ``[site_t[k, i], site_t[k, i + 1])`` holding ``t``, clamped
    to the first and last segments (bisection: records are days long)."""
    lo, hi = 0, site_t.shape[1] - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if site_t[k, mid] <= t:
            lo = mid
        else:
            hi = mid
    return lo


@njit(**JIT_BORROW)
def _site_mean(site_v, site_t, site_h, k, t, h):
    """Bilinear north/east velocity of site table ``k`` at record time ``t`` and its t and h
    derivatives."""
    nt = site_t.shape[1]
    nh = site_h.shape[1]
    i = _segment(site_t, k, t)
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


@njit(**JIT_INLINE)
def _constituent(t, s, s_t, amplitude, omega, phase):
    """``s`` and ``s_t`` with a constituent ``amplitude sin(omega t + phase)`` added."""
    ph = omega * t + phase
    return s + amplitude * math.sin(ph), s_t + amplitude * omega * math.cos(ph)


@njit(**JIT_INLINE)
def mean_flow_t(t, z, row, site_v, site_t, site_h):
    """The mean (not turbulent) flow at time ``t`` and depth coordinate ``z`` with its rates.

    Returns ``(vn, ve, vn_t, ve_t, vn_h, ve_h, speed, speed_t, speed_h, ec, es, ec_t, es_t, ec_h,
    es_h, h, shear, dshear)``: north and east velocity and their derivatives in time and in height
    ``h = -z`` above the seabed, the speed and the unit direction (ec, es) with their derivatives,
    the height held within [MIN_HEIGHT_M, depth], the shear factor and its derivative in height.
    """
    depth = row[F_WATER_DEPTH]
    h = -z
    shear_active = 1.0
    if h < MIN_HEIGHT_M:
        h = MIN_HEIGHT_M
        shear_active = 0.0
    elif h > depth:
        h = depth
        shear_active = 0.0
    alpha = row[F_SHEAR_EXPONENT]
    if alpha != 0.0:
        shear = (h / row[F_SHEAR_REFERENCE_HEIGHT]) ** alpha
        dshear = shear_active * alpha * shear / h
    else:
        shear = 1.0
        dshear = 0.0
    site = int(row[F_SITE_INDEX])
    ec_t = es_t = ec_h = es_h = 0.0
    if site >= 0:
        vn, ve, vn_t, ve_t, vn_h, ve_h = _site_mean(site_v, site_t, site_h, site, t + row[F_SITE_START_TIME], h)
        speed = math.sqrt(vn * vn + ve * ve)
        if speed > 1e-9:
            ec, es = vn / speed, ve / speed
            speed_t = (vn * vn_t + ve * ve_t) / speed
            speed_h = (vn * vn_h + ve * ve_h) / speed
            ec_t, es_t = (vn_t - ec * speed_t) / speed, (ve_t - es * speed_t) / speed
            ec_h, es_h = (vn_h - ec * speed_h) / speed, (ve_h - es * speed_h) / speed
        else:
            ec, es = row[F_FLOOD_COS], row[F_FLOOD_SIN]
            speed_t = 0.0
            speed_h = 0.0
    else:                                           # the direction is fixed between the tides
        s, s_t = row[F_MEAN_SPEED], 0.0
        # a constituent of zero amplitude adds nothing: its sine and cosine (a fifth of a steady
        # flow's right-hand side when evaluated) are skipped
        if row[F_AMPLITUDE] != 0.0:
            s, s_t = _constituent(t, s, s_t, row[F_AMPLITUDE], row[F_ANGULAR_FREQUENCY], row[F_PHASE])
        if row[F_AMPLITUDE_2] != 0.0:
            s, s_t = _constituent(t, s, s_t, row[F_AMPLITUDE_2], row[F_ANGULAR_FREQUENCY_2], row[F_PHASE_2])
        if s >= 0.0:
            ec, es = row[F_FLOOD_COS], row[F_FLOOD_SIN]
        else:
            ec, es = row[F_EBB_COS], row[F_EBB_SIN]
            s, s_t = -s, -s_t
        speed = s * shear
        speed_t = s_t * shear
        speed_h = s * dshear
        vn, ve = speed * ec, speed * es
        vn_t, ve_t = speed_t * ec, speed_t * es
        vn_h, ve_h = speed_h * ec, speed_h * es
    return vn, ve, vn_t, ve_t, vn_h, ve_h, speed, speed_t, speed_h, ec, es, ec_t, es_t, ec_h, es_h, h, shear, dshear


@njit(**JIT_BORROW)
def _site_displacement(site_v, site_t, k, j, t):
    """Displacement (north, east) of the water at record height columns ``j`` and ``j + 1`` of site
    table ``k`` from its first time to record time ``t`` (one segment lookup for both): the running
    integral at the segment's start (the grid's channels 2, 3) plus the exact integral of the linear
    velocity within it (the velocity is held before the first and after the last time)."""
    nt = site_t.shape[1]
    if t <= site_t[k, 0]:
        i = 0
    elif t >= site_t[k, nt - 1]:
        i = nt - 1
    else:
        i = _segment(site_t, k, t)
    tau = t - site_t[k, i]
    g = 0.5 * tau * tau / (site_t[k, i + 1] - site_t[k, i]) if 0.0 < tau and i < nt - 1 else 0.0
    i1 = min(i + 1, nt - 1)
    return (_segment_integral(site_v, k, i, i1, j, 0, tau, g), _segment_integral(site_v, k, i, i1, j, 1, tau, g),
            _segment_integral(site_v, k, i, i1, j + 1, 0, tau, g),
            _segment_integral(site_v, k, i, i1, j + 1, 1, tau, g))


@njit(**JIT_BORROW)
def _segment_integral(site_v, k, i, i1, col, axis, tau, g):
    """Running integral at record time ``i`` plus ``tau v_i + g (v_i1 - v_i)``, of one component."""
    v0 = site_v[k, i, col, axis]
    return site_v[k, i, col, 2 + axis] + tau * v0 + g * (site_v[k, i1, col, axis] - v0)


@njit(**JIT_BORROW)
def _site_advection(site_v, site_t, site_h, k, t0, t, h):
    """Displacement (north, east) of the water at height ``h`` from record time ``t0`` to ``t0 + t``
    in site table ``k`` (the exact integral of its bilinear velocity)."""
    nh = site_h.shape[1]
    j = 0
    while j < nh - 2 and site_h[k, j + 1] <= h:
        j += 1
    fh = min(max((h - site_h[k, j]) / (site_h[k, j + 1] - site_h[k, j]), 0.0), 1.0)
    a0n, a0e, a1n, a1e = _site_displacement(site_v, site_t, k, j, t0 + t)
    b0n, b0e, b1n, b1e = _site_displacement(site_v, site_t, k, j, t0)
    return ((1.0 - fh) * (a0n - b0n) + fh * (a1n - b1n), (1.0 - fh) * (a0e - b0e) + fh * (a1e - b1e))


@njit(**JIT_BORROW)
def _abs_tide_integral(theta, row):
    """``int |m + A sin(th)| dth`` from the up-crossing ``F_TIDE_UP_CROSSING`` to ``theta`` (a tide whose
    speed changes sign): whole periods, then the positive part and the negative part."""
    m, amp = row[F_MEAN_SPEED], row[F_AMPLITUDE]
    up, down = row[F_TIDE_UP_CROSSING], row[F_TIDE_DOWN_CROSSING]
    turns = math.floor((theta - up) / (2.0 * math.pi))
    r = theta - up - 2.0 * math.pi * turns
    if r <= down - up:
        part = m * r - amp * (math.cos(theta) - math.cos(up))
    else:
        part = row[F_TIDE_POSITIVE_HALF_INTEGRAL] - (m * (up + r - down) - amp * (math.cos(theta) - math.cos(down)))
    return turns * row[F_TIDE_PERIOD_INTEGRAL] + part


@njit(**JIT_INLINE)
def tide_advection_t(t, row):
    """``(int_0^t s+ dt, int_0^t s- dt)``: the water's travel towards the flood and towards the ebb
    direction since t = 0, per unit shear factor (``s+``, ``s-`` the positive and negative parts
    of the tidal speed)."""
    m, amp, omega = row[F_MEAN_SPEED], row[F_AMPLITUDE], row[F_ANGULAR_FREQUENCY]
    signed = m * t
    if amp != 0.0:
        signed -= amp / omega * (math.cos(omega * t + row[F_PHASE]) - row[F_COS_PHASE])
    amp2 = row[F_AMPLITUDE_2]
    if amp2 != 0.0:
        # a second constituent: its ebb flows opposite to its flood (TidalFlow checks it), so the
        # displacement is the signed integral along the flood direction, whatever the sign changes
        omega2, phase2 = row[F_ANGULAR_FREQUENCY_2], row[F_PHASE_2]
        signed -= amp2 / omega2 * (math.cos(omega2 * t + phase2) - math.cos(phase2))
        return 0.5 * signed, -0.5 * signed
    if row[F_TIDE_PERIOD_INTEGRAL] < 0.0:                   # the speed keeps its sign
        travel = signed if m >= 0.0 else -signed
    else:
        travel = (_abs_tide_integral(omega * t + row[F_PHASE], row) - row[F_TIDE_INTEGRAL_AT_0]) / omega
    return 0.5 * (travel + signed), 0.5 * (travel - signed)


@njit(**JIT_INLINE)
def advection_t(t, row, site_v, site_t, site_h):
    """The frozen field's displacement ``X_c(t)`` (north, east) since t = 0: the water's at the
    convection height (a site table: since its record time at t = 0)."""
    if int(row[F_SITE_INDEX]) >= 0:
        return _site_advection(site_v, site_t, site_h, int(row[F_SITE_INDEX]), row[F_SITE_START_TIME], t,
                               row[F_CONVECTION_HEIGHT])
    flood, ebb = tide_advection_t(t, row)
    shear = row[F_CONVECTION_SHEAR]
    return (shear * (flood * row[F_FLOOD_COS] + ebb * row[F_EBB_COS]),
            shear * (flood * row[F_FLOOD_SIN] + ebb * row[F_EBB_SIN]))


@njit(**JIT_INLINE)
def _convection(t, vn, ve, speed, speed_t, shear, row, site_v, site_t, site_h):
    """The convection velocity ``U_c(t)`` (north, east), the mean flow at the convection height,
    with its speed and the speed's rate; ``vn, ve, speed, speed_t, shear`` are the tide's at the
    kite's height (a tide's velocity at another height is the same times the ratio of the shear
    factors)."""
    if int(row[F_SITE_INDEX]) >= 0:
        cn, ce, cn_t, ce_t, _, _ = _site_mean(site_v, site_t, site_h, int(row[F_SITE_INDEX]),
                                              t + row[F_SITE_START_TIME], row[F_CONVECTION_HEIGHT])
        speed_c = math.sqrt(cn * cn + ce * ce)
        speed_c_t = (cn * cn_t + ce * ce_t) / speed_c if speed_c > 1e-9 else 0.0
        return cn, ce, speed_c, speed_c_t
    ratio = row[F_CONVECTION_SHEAR] / shear
    return vn * ratio, ve * ratio, speed * ratio, speed_t * ratio


@njit(**JIT_BORROW)
def flow_eval_t(t, pn, pe, pd, vel_n, vel_e, vel_d, row, modes, site_v, site_t, site_h, scratch):
    """Flow velocity (NED) at time ``t`` and NED position ``p``, and its rate of change along a
    path through ``p`` at velocity ``p_dot = vel`` (NED): ``dv/dt + (p_dot . grad) v``;
    ``scratch`` holds at least :data:`~kite_env.flow.turbulence.SCRATCH_SIZE` floats.

    Returns ``(vn, ve, vd, an, ae, ad)``.
    """
    (vn, ve, vn_t, ve_t, vn_h, ve_h, speed, speed_t, speed_h,
     ec, es, ec_t, es_t, ec_h, es_h, h, shear, dshear) = mean_flow_t(t, pd, row, site_v, site_t, site_h)
    hdot = -vel_d
    an = vn_t + vn_h * hdot
    ae = ve_t + ve_h * hdot
    vd = 0.0
    ad = 0.0
    ti = row[F_TURBULENCE_INTENSITY]
    if ti > 0.0:
        ucn, uce, speed_c, speed_c_t = _convection(t, vn, ve, speed, speed_t, shear, row, site_v, site_t, site_h)
        xn, xe = advection_t(t, row, site_v, site_t, site_h)
        # the frozen coordinates p - X_c(t) and their rate along the path, p_dot - U_c
        gn, ge, gd, rn, re, rd = mode_sum_t(modes, pn - xn, pe - xe, pd, vel_n - ucn, vel_e - uce, vel_d, scratch)
        sig = ti * speed_c
        sig_t = ti * speed_c_t
        vn += sig * gn
        ve += sig * ge
        vd += sig * gd
        an += sig_t * gn + sig * rn
        ae += sig_t * ge + sig * re
        ad += sig_t * gd + sig * rd
    return vn, ve, vd, an, ae, ad


class TidalFlow:
    """Steady, tidal, sheared and turbulent flow; see the module docstring.

    Arguments (SI, angles in degrees): ``speed`` mean (surface) speed, m/s, signed;
    ``direction_deg`` flood direction (towards, 0 = north, 90 = east); ``ebb_direction_deg`` (default
    the opposite of the flood); ``amplitude`` tidal amplitude, m/s; ``period_s`` tidal period (M2
    44 714 s); ``phase_deg``; ``s2_amplitude``, ``s2_period_s`` (S2 43 200 s), ``s2_phase_deg`` a
    second constituent (the spring-neap modulation; with turbulence its ebb must flow opposite to
    the flood, so that the frozen field's advection stays in closed form); ``shear_exponent`` power-law exponent
    (1/7 typical, 0 = uniform);
    ``shear_reference_height_m`` (default the surface); ``turbulence_intensity`` (0..0.5) of the
    longitudinal component, a fraction of the mean speed at the convection height;
    ``turbulence_length_m`` the field's longitudinal integral length, von Karman's (default
    ``turbulence_time_s`` times the flow's RMS speed, at least 0.119 of the cutoff);
    ``turbulence_time_s`` the integral time scale that sets that default; ``turbulence_cutoff_m``
    the shortest wavelength kept, the kite's span (default ``CUTOFF_M``, deep_green's); the
    integral length must be at least 0.119 of it; ``turbulence_height_m`` the convection height
    above the seabed, whose mean flow carries the frozen field and sets its intensity (default
    half the water depth); ``seed`` of the turbulence's modes; ``water_depth_m``; ``site`` a
    :class:`SiteTable` replacing speed, direction, tide and shear; ``site_start_s`` the record's
    time at t = 0 (s, within the record's times; default its first time).
    """

    MIN_LENGTH_M = 0.1
    CUTOFF_M = 12.0

    def __init__(self, speed: float = 1.6, direction_deg: float = 0.0, ebb_direction_deg: float | None = None,
                 amplitude: float = 0.0, period_s: float = 44714.0, phase_deg: float = 0.0,
                 s2_amplitude: float = 0.0, s2_period_s: float = 43200.0, s2_phase_deg: float = 0.0,
                 shear_exponent: float = 0.0, shear_reference_height_m: float | None = None,
                 turbulence_intensity: float = 0.0, turbulence_time_s: float = 10.0,
                 turbulence_length_m: float | None = None, turbulence_cutoff_m: float = CUTOFF_M,
                 turbulence_height_m: float | None = None, seed: int | None = 0,
                 water_depth_m: float = 100.0, site: SiteTable | None = None, site_start_s: float | None = None):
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
        opposite = abs((self.ebb_direction_deg - self.direction_deg) % 360.0 - 180.0) < 1e-9
        if self.s2_amplitude > 0.0 and self.turbulence_intensity > 0.0 and not opposite:
            raise ValueError(f"flow.ebb_direction_deg: {self.ebb_direction_deg} must be direction_deg + 180 "
                             f"({(self.direction_deg + 180.0) % 360.0}) for a tide with s2_amplitude > 0 and "
                             "turbulence (the frozen field's advection is in closed form only then)")
        self.seed = seed
        self.site = site
        if site is None and site_start_s is not None:
            raise ValueError("flow.site_start_s: a record time needs a site table (flow.site)")
        if site is not None:
            t0 = float(site.time_s[0]) if site_start_s is None else site_start_s
            self.site_start_s = check_number("flow.site_start_s", t0, float(site.time_s[0]), float(site.time_s[-1]))
            self._site = site.kernel_arrays()
            rms_speed = float(np.sqrt(np.mean(np.asarray(site.speed_m_s, float) ** 2)))
        else:
            self.site_start_s = 0.0
            self._site = empty_site_arrays()
            rms_speed = math.sqrt(self.speed**2 + 0.5 * self.amplitude**2 + 0.5 * self.s2_amplitude**2)
        self.turbulence_cutoff_m = check_number("flow.turbulence_cutoff_m", turbulence_cutoff_m, 0.1, 1000.0)
        shortest = min_length_m(self.turbulence_cutoff_m)
        if turbulence_length_m is None:         # slack water's own length would be none: held at the shortest
            turbulence_length_m = max(self.turbulence_time_s * rms_speed, shortest, self.MIN_LENGTH_M)
        self.turbulence_length_m = check_number("flow.turbulence_length_m", turbulence_length_m,
                                                self.MIN_LENGTH_M, 1e4)
        if self.turbulence_intensity > 0.0 and self.turbulence_length_m < shortest:
            raise ValueError(f"flow.turbulence_length_m: {self.turbulence_length_m!r} is outside the allowed range "
                             f"[{shortest:.4g}, 10000.0] for flow.turbulence_cutoff_m = {self.turbulence_cutoff_m!r} "
                             "(the band of eddies longer than the cutoff must reach von Karman's peak)")
        convection = 0.5 * self.water_depth_m if turbulence_height_m is None else turbulence_height_m
        self.turbulence_height_m = check_number("flow.turbulence_height_m", convection, MIN_HEIGHT_M,
                                                self.water_depth_m)
        self._row = self._make_row()
        if self.turbulence_intensity > 0.0:
            self._modes = draw_modes(np.random.default_rng(seed), self.turbulence_length_m, self.turbulence_cutoff_m,
                                     self._anisotropy_axis_rad())
        else:
            self._modes = empty_modes()
        self._modes.setflags(write=False)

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

    def _make_row(self) -> np.ndarray:
        row = np.zeros(FLOW_ROW_SIZE)
        m, amp = self.speed, self.amplitude
        row[F_MEAN_SPEED] = m
        row[F_AMPLITUDE] = amp
        row[F_ANGULAR_FREQUENCY] = 2.0 * math.pi / self.period_s
        row[F_PHASE] = math.radians(self.phase_deg)
        row[F_AMPLITUDE_2] = self.s2_amplitude
        row[F_ANGULAR_FREQUENCY_2] = 2.0 * math.pi / self.s2_period_s
        row[F_PHASE_2] = math.radians(self.s2_phase_deg)
        fl, eb = math.radians(self.direction_deg), math.radians(self.ebb_direction_deg)
        row[F_FLOOD_COS], row[F_FLOOD_SIN] = math.cos(fl), math.sin(fl)
        row[F_EBB_COS], row[F_EBB_SIN] = math.cos(eb), math.sin(eb)
        row[F_SHEAR_EXPONENT] = self.shear_exponent
        row[F_SHEAR_REFERENCE_HEIGHT] = self.shear_reference_height_m
        row[F_WATER_DEPTH] = self.water_depth_m
        row[F_TURBULENCE_INTENSITY] = self.turbulence_intensity
        row[F_SITE_INDEX] = 0.0 if self.site is not None else -1.0
        row[F_SITE_START_TIME] = self.site_start_s
        if amp > abs(m):
            # zero crossings of m + A sin(th): up at asin(-m/A), down at pi minus it
            up = math.asin(-m / amp)
            row[F_TIDE_UP_CROSSING], row[F_TIDE_DOWN_CROSSING] = up, math.pi - up
            row[F_TIDE_POSITIVE_HALF_INTEGRAL] = m * (math.pi - 2.0 * up) + 2.0 * amp * math.cos(up)
            row[F_TIDE_PERIOD_INTEGRAL] = 4.0 * amp * math.cos(up) - 4.0 * m * up
            row[F_TIDE_INTEGRAL_AT_0] = _abs_tide_integral(row[F_PHASE], row)
        else:
            row[F_TIDE_PERIOD_INTEGRAL] = -1.0
        row[F_COS_PHASE] = math.cos(row[F_PHASE])
        row[F_CONVECTION_HEIGHT] = self.turbulence_height_m
        row[F_CONVECTION_SHEAR] = (self.turbulence_height_m / self.shear_reference_height_m) ** self.shear_exponent
        return row

    def _anisotropy_axis_rad(self) -> float:
        """The turbulence's longitudinal axis (rad from north): the flood direction, or for a site
        record the principal axis of its velocity at the convection height (over the record),
        ``0.5 atan2(2 <v_n v_e>, <v_n^2 - v_e^2>)``. The axis is fixed: turning it with the
        flow would swing the frozen field, far from where it started, through the kite's water."""
        if self.site is None:
            return math.radians(self.direction_deg)
        grid = self.site.velocity_grid()
        heights = np.asarray(self.site.height_m, float)
        north, east = (np.array([np.interp(self.turbulence_height_m, heights, row) for row in grid[:, :, i]])
                       for i in (0, 1))
        return 0.5 * math.atan2(2.0 * float(np.sum(north * east)), float(np.sum(north**2 - east**2)))

    def arrays(self):
        """``(row, modes, site_v, site_t, site_h)`` for the compiled plant (fixed-size arrays)."""
        return (self._row, self._modes) + self._site

    @property
    def modes(self) -> np.ndarray:
        """The turbulence's modes, ``(MODE_ROWS, N_MODES)``: rows ``k_north, k_east, k_down`` (rad/m),
        ``phase`` (rad), ``a_north, a_east, a_down`` (unit field; read-only)."""
        return self._modes

    def _eval(self, t, p_ned, p_dot_ned):
        p = np.asarray(p_ned, dtype=float)
        v = np.asarray(p_dot_ned, dtype=float)
        return flow_eval_t(float(t), p[0], p[1], p[2], v[0], v[1], v[2], *self.arrays(),
                           np.empty(SCRATCH_SIZE))

    def velocity(self, t: float, p_ned) -> np.ndarray:
        """Flow velocity (NED, m/s) at time ``t`` (s) and NED position ``p_ned`` (m)."""
        return np.array(self._eval(t, p_ned, (0.0, 0.0, 0.0))[:3])

    def rate(self, t: float, p_ned, p_dot_ned) -> np.ndarray:
        """Rate of change of the flow (NED, m/s^2) seen along a path through ``p_ned`` at velocity
        ``p_dot_ned``: ``dv/dt + (p_dot . grad) v``."""
        return np.array(self._eval(t, p_ned, p_dot_ned)[3:])

    def mean_velocity(self, t: float, p_ned) -> np.ndarray:
        """The mean flow (NED, m/s; no turbulence) at time ``t`` and position ``p_ned``."""
        m = mean_flow_t(float(t), float(np.asarray(p_ned)[2]), self._row, *self._site)
        return np.array([m[0], m[1], 0.0])

    def advection_m(self, t: float) -> np.ndarray:
        """The frozen field's displacement ``X_c`` (NED, m) since t = 0, the water's at the
        convection height: the turbulence at ``p`` and ``t`` is the one at ``p - X_c`` at the start."""
        x = advection_t(float(t), self._row, *self._site)
        return np.array([x[0], x[1], 0.0])

    def mean_direction_rad(self, t: float = 0.0) -> float:
        """Direction the mean flow (no turbulence) flows towards at time ``t`` (rad)."""
        m = mean_flow_t(float(t), -0.5 * self.water_depth_m, self._row, *self._site)
        return math.atan2(m[10], m[9])

    def __repr__(self) -> str:
        return (f"TidalFlow(speed={self.speed}, direction_deg={self.direction_deg}, amplitude={self.amplitude}, "
                f"s2_amplitude={self.s2_amplitude}, "
                f"shear_exponent={self.shear_exponent}, turbulence_intensity={self.turbulence_intensity}, "
                f"turbulence_length_m={self.turbulence_length_m:.3g}, turbulence_cutoff_m={self.turbulence_cutoff_m}, "
                f"turbulence_height_m={self.turbulence_height_m:.3g}, water_depth_m={self.water_depth_m}, "
                f"site={f'yes, site_start_s={self.site_start_s}' if self.site else None})")


def empty_site_arrays():
    """Placeholder site arrays for flows without a site table (the kernel never reads them)."""
    return np.zeros((1, 2, 2, 4)), np.array([[0.0, 1.0]]), np.array([[0.0, 1.0]])

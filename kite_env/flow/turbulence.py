"""Frozen turbulence: a seeded sum of random Fourier modes with a von Karman spectrum (:doc:`/physics/flow`).

The field ``g(xi) = sum_n b_n cos(k_n . xi + phi_n)`` (NED components, in units of the
longitudinal standard deviation) is frozen in coordinates ``xi`` carried by one convection
velocity (:mod:`kite_env.flow.tidal_flow` advects it and scales it by the intensity). Every mode is
divergence-free, ``k_n . b_n = 0``, so the field is.

How the modes are drawn (one fixed-size set per flow, from the flow's seeded generator), first as
an isotropic unit field ``sum_n a_n cos(q_n . xi + phi_n)``:

* spectrum: von Karman's isotropic energy spectrum ``E(k) ~ (k/k_e)^4 / (1 + (k/k_e)^2)^(17/6)``
  with von Karman's ``k_e L = sqrt(pi) Gamma(5/6) / Gamma(1/3) = 0.7468`` for the integral length
  ``L`` asked, kept over ``Y_LO k_e <= k <= 2 pi / cutoff``: the shortest wavelength kept is the
  ``cutoff`` (the kite's span: shorter eddies average out over the wing, and a point evaluation
  would overstate them). The modes carry the asked variance: the intensity asked is the kept
  band's (:func:`kept_band` gives the share of von Karman's variance it holds);
* wavenumber magnitudes: one mode in each of ``n`` equal-energy bands of the kept spectrum, at a
  uniformly drawn quantile within its band (stratified: every mode carries the same variance);
* directions, in groups of four consecutive modes: the amplitudes along the four vertices of a
  regular tetrahedron turned by a uniformly drawn rotation, each ``q_n`` uniform on the circle
  normal to its amplitude; phases uniform. Each mode is Kraichnan's (``q`` uniform on the sphere,
  ``a`` uniform in the plane normal to it), and since a tetrahedron's vertices ``d`` have
  ``sum d d^T = 4/3 I``, each group's covariance is exactly isotropic: the realised field's
  covariance over all space, ``sum_n a_n a_n^T / 2``, is the identity for every seed (no
  whitening, which would break ``q . a = 0``);
* anisotropy by stretching (Smirnov, Shi & Celik's scaling): with ``A`` the intensities
  1 : 0.75 : 0.56 (longitudinal, lateral, vertical) along the flow's axis, ``b_n = A a_n`` and
  ``k_n = A^-1 q_n``, so ``k_n . b_n = q_n . a_n = 0`` and the covariance is ``A^2``; along the
  axis the wavenumbers are unchanged (the longitudinal spectrum and integral length are
  von Karman's), across it the eddies are shorter in the ratio of the intensities.

Evaluation (:func:`mode_sum_t`) costs about 2.5 ns per mode: the sine and cosine come from
polynomials of the half angle (absolute error under 1e-14 over [-pi, pi]) that the compiler
vectorises, where the library's scalar calls take about 12 ns per mode.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kite_env._numba import JIT, JIT_BORROW, JIT_INLINE
from kite_env._numba.simd import dot_3x2, fma

N_MODES = 64                       # 16 groups of four (each group's covariance is isotropic)
GROUP = 4
MODE_ROWS = 7                      # k_north, k_east, k_down (rad/m), phase (rad), b_north, b_east, b_down
Y_LO = 0.1                         # the kept band's low end, k / k_e (wavelengths up to 84 L)
Y_HI_MIN = 1.0                     # its high end at least k_e: the energy-containing range kept
ANISOTROPY = (1.0, 0.75, 0.56)     # standard deviations: longitudinal, lateral, vertical (tidal channels)
KE_TIMES_L = math.sqrt(math.pi) * math.gamma(5.0 / 6.0) / math.gamma(1.0 / 3.0)   # von Karman's k_e L

# a regular tetrahedron's vertices (sum d d^T = 4/3 I) and, for each, two unit vectors spanning
# the plane normal to it (the wave vector's circle)
_TETRAHEDRON = np.array([[1.0, 1.0, 1.0], [1.0, -1.0, -1.0], [-1.0, 1.0, -1.0], [-1.0, -1.0, 1.0]]) / math.sqrt(3.0)
_NORMAL_1 = np.array([[1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [1.0, -1.0, 0.0]]) / math.sqrt(2.0)
_NORMAL_2 = np.cross(_TETRAHEDRON, _NORMAL_1)


@njit(**JIT)
def energy_spectrum_shape(y):
    """von Karman's ``E(k)`` up to a constant, ``y = k / k_e`` (a number or an array)."""
    return np.power(y, 4.0) / np.power(1.0 + y * y, 17.0 / 6.0)


def band_top(length_m: float, cutoff_m: float) -> float:
    """The kept band's high end ``k_max / k_e`` for integral length ``length_m`` and shortest
    wavelength ``cutoff_m``."""
    return 2.0 * math.pi / cutoff_m / (KE_TIMES_L / length_m)


def min_length_m(cutoff_m: float) -> float:
    """The shortest integral length a field with shortest wavelength ``cutoff_m`` may have: its
    kept band must reach ``Y_HI_MIN k_e``."""
    return Y_HI_MIN * KE_TIMES_L * cutoff_m / (2.0 * math.pi)


BAND_POINTS = 4097                 # the band's table: 4096 equal steps in ln y
_KNOT_EVERY = 16                   # table points per exact power (BAND_POINTS - 1 a multiple of it)


@njit(**JIT)
def _band_table(y_hi: float):
    """``y`` over the kept band (:data:`BAND_POINTS` geometric steps from ``Y_LO``, as
    ``np.geomspace`` spaces them) and the band's cumulative energy there (0 to 1), by trapezoids in
    ``ln y``; and the band's ``int E / k`` over ``int E`` (in units of ``1 / k_e``) and ``int E``
    itself. A reset draws a field's modes from it, so it avoids a library power per point:

    * the steps in ``ln y`` are all ``h``, and ``y`` is the exponential at every
      ``_KNOT_EVERY``-th point (a knot) times ``exp(k h)`` between (two roundings);
    * ``E y = y^5 / s^(17/6)`` with ``s = 1 + y^2`` and ``s^(17/6) = s^3 w``, ``w = s^(-1/6)``: the
      library's power at the knots, between them Newton's division-free steps
      ``w <- w + w (1 - s w^6) / 6`` from the knots' linear interpolation. The interpolation errs
      by at most ``d^2 / 8`` times ``|(ln w)'' + (ln w)'^2| <= 1/6 + 1/9`` (derivatives in
      ``ln y``) over a knot interval ``d = 16 h``: 1.2e-5 for the env's fields (``h`` near 1.2e-3),
      1.4e-4 for the widest band the flow accepts (``h`` 3.9e-3). Each step takes a relative error
      ``e`` to ``3.5 e^2``; as many steps as that bound needs to reach rounding (two for the env's
      fields, three for the widest).

    The table differs from the library's powers and logarithms per point by a few roundings
    (tests/flow/test_mode_draw.py compares the modes with a numpy construction)."""
    ln_lo = math.log(Y_LO)
    h = (math.log(y_hi) - ln_lo) / (BAND_POINTS - 1)
    knots = (BAND_POINTS - 1) // _KNOT_EVERY
    step_ratio = np.empty(_KNOT_EVERY)
    for k in range(_KNOT_EVERY):
        step_ratio[k] = math.exp(k * h)
    y = np.empty(BAND_POINTS)
    w_knot = np.empty(knots + 1)
    for j in range(knots + 1):
        y_knot = Y_LO if j == 0 else (y_hi if j == knots else math.exp(ln_lo + j * _KNOT_EVERY * h))
        y[j * _KNOT_EVERY] = y_knot
        w_knot[j] = math.pow(1.0 + y_knot * y_knot, -1.0 / 6.0)
    newton_steps, guess_error = 0, 0.035 * (_KNOT_EVERY * h) ** 2
    while guess_error > 1e-17:
        newton_steps, guess_error = newton_steps + 1, 3.5 * guess_error * guess_error
    e_log = np.empty(BAND_POINTS)             # E dk = E y d(ln y)
    e_over_y = np.empty(BAND_POINTS)          # E dk / k
    for j in range(knots + 1):
        y_knot, w_lo, w_hi = y[j * _KNOT_EVERY], w_knot[j], w_knot[min(j + 1, knots)]
        for k in range(_KNOT_EVERY if j < knots else 1):
            i = j * _KNOT_EVERY + k
            y_i = y_knot * step_ratio[k]          # step_ratio[0] is 1: the knot itself
            y[i] = y_i
            y2 = y_i * y_i
            s = 1.0 + y2
            w = w_lo + (w_hi - w_lo) * (k / _KNOT_EVERY)
            for _ in range(newton_steps):
                w2 = w * w
                w = w + w * (1.0 - s * (w2 * w2 * w2)) / 6.0
            e_over_y[i] = y2 * y2 / (s * s * s * w)
            e_log[i] = e_over_y[i] * y_i
    cdf = np.empty(BAND_POINTS)
    cdf[0] = 0.0
    over_k = 0.0
    for i in range(1, BAND_POINTS):
        cdf[i] = cdf[i - 1] + 0.5 * (e_log[i] + e_log[i - 1]) * h
        over_k += 0.5 * (e_over_y[i] + e_over_y[i - 1]) * h
    total = cdf[BAND_POINTS - 1]
    for i in range(BAND_POINTS):
        cdf[i] = cdf[i] / total
    return y, cdf, over_k / total, total


_FULL_VARIANCE = 0.5 * math.gamma(2.5) * math.gamma(1.0 / 3.0) / math.gamma(17.0 / 6.0)   # int_0^inf E dy


def kept_band(length_m: float, cutoff_m: float) -> dict:
    """What the kept band holds for integral length ``length_m`` and shortest wavelength
    ``cutoff_m``: its ends in wavenumber (rad/m), the share of von Karman's variance in it, and
    the longitudinal integral length of the field it makes, ``(3 pi / 4) int E / k dk / int E dk``
    (m; above ``length_m`` once the cutoff removes the short eddies)."""
    y_hi = band_top(length_m, cutoff_m)
    _, _, over_k, variance = _band_table(y_hi)
    k_e = KE_TIMES_L / length_m
    return {"k_low": Y_LO * k_e, "k_high": y_hi * k_e, "variance_fraction": variance / _FULL_VARIANCE,
            "integral_length_m": 0.75 * math.pi * over_k / k_e}


@njit(**JIT)
def anisotropy_matrix(axis_rad: float, power: float = 1.0) -> np.ndarray:
    """``A^power``, ``A`` the standard deviations ``ANISOTROPY`` along the horizontal axis at
    ``axis_rad`` (from north towards east), across it and down, as a symmetric NED matrix: the sum
    of ``r^power e e^T`` over the three axes."""
    c, s = math.cos(axis_rad), math.sin(axis_rad)
    axes = ((c, s, 0.0), (-s, c, 0.0), (0.0, 0.0, 1.0))      # longitudinal, lateral, down
    out = np.zeros((3, 3))
    for k in range(3):
        r = math.pow(ANISOTROPY[k], power)
        e = axes[k]
        for i in range(3):
            for j in range(3):
                out[i, j] += r * (e[i] * e[j])
    return out


def draw_modes(rng: np.random.Generator, length_m: float, cutoff_m: float, axis_rad: float,
               n_modes: int = N_MODES) -> np.ndarray:
    """``(MODE_ROWS, n_modes)`` modes of a field of unit longitudinal standard deviation with
    integral length ``length_m`` (von Karman's), shortest wavelength ``cutoff_m`` and the
    anisotropy's axis at ``axis_rad``; every draw from ``rng``: one rotation per group (four
    normals), then a band quantile, an angle on the circle and a phase per mode."""
    if n_modes % GROUP:
        raise ValueError(f"turbulence n_modes: {n_modes} must be a multiple of {GROUP}")
    if length_m < min_length_m(cutoff_m):
        raise ValueError(f"turbulence length_m: {length_m} m is too short for the cutoff {cutoff_m} m "
                         f"(at least {min_length_m(cutoff_m):.4g} m)")
    quaternions = rng.normal(size=(n_modes // GROUP, 4))
    u = rng.random((3, n_modes))                      # band quantile, angle on the circle, phase
    psi = 2.0 * math.pi * u[1]
    # numpy's sine and cosine, not the compiled library's: the same bits as before they were compiled
    return _modes_from_draws(quaternions, u, np.cos(psi), np.sin(psi), band_top(length_m, cutoff_m),
                             KE_TIMES_L / length_m, anisotropy_matrix(axis_rad, -1.0), anisotropy_matrix(axis_rad))


@njit(**JIT_INLINE)
def _turned(rotation_row, vector):
    """One component of a rotated vector, summed left to right."""
    return (rotation_row[0] * vector[0] + rotation_row[1] * vector[1]) + rotation_row[2] * vector[2]


@njit(**JIT)
def _modes_from_draws(quaternions, u, cos_psi, sin_psi, y_hi, k_e, a_inverse, a):
    """The modes of :func:`draw_modes` from its draws: ``q_n`` from the band's quantiles along the
    circle normal to ``a_n``, both turned by their group's rotation, then ``k = A^-1 q``,
    ``b = A a``; ``y_hi`` the band's top over ``k_e`` (rad/m). Sums run left to right, as numpy's
    over three or four terms do."""
    n = u.shape[1]
    y_table, cdf_table, _, _ = _band_table(y_hi)
    quantiles = np.empty(n)
    for m in range(n):
        quantiles[m] = (m + u[0, m]) / n
    q = np.interp(quantiles, cdf_table, y_table) * k_e
    amplitude = math.sqrt(6.0 / n)                    # 1/2 sum a a^T = I
    modes = np.empty((MODE_ROWS, n))
    rotation = np.empty((3, 3))
    q_ned = np.empty(3)
    a_ned = np.empty(3)
    for g in range(n // GROUP):
        w, x, y, z = quaternions[g]
        norm = math.sqrt(((w * w + x * x) + y * y) + z * z)     # normalised: a uniform rotation
        w, x, y, z = w / norm, x / norm, y / norm, z / norm
        rotation[0, 0], rotation[0, 1] = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z)
        rotation[0, 2], rotation[1, 0] = 2 * (x * z + w * y), 2 * (x * y + w * z)
        rotation[1, 1], rotation[1, 2] = 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
        rotation[2, 0], rotation[2, 1] = 2 * (x * z - w * y), 2 * (y * z + w * x)
        rotation[2, 2] = 1 - 2 * (x * x + y * y)
        for v in range(GROUP):
            m = GROUP * g + v
            for r in range(3):
                n1 = _turned(rotation[r], _NORMAL_1[v])
                n2 = _turned(rotation[r], _NORMAL_2[v])
                d = _turned(rotation[r], _TETRAHEDRON[v])
                q_ned[r] = q[m] * (cos_psi[m] * n1 + sin_psi[m] * n2)
                a_ned[r] = amplitude * d
            for r in range(3):
                modes[r, m] = (a_inverse[r, 0] * q_ned[0] + a_inverse[r, 1] * q_ned[1]) + a_inverse[r, 2] * q_ned[2]
                modes[4 + r, m] = (a[r, 0] * a_ned[0] + a[r, 1] * a_ned[1]) + a[r, 2] * a_ned[2]
            modes[3, m] = 2.0 * math.pi * u[2, m]
    return modes


def empty_modes() -> np.ndarray:
    """The mode array of a flow without turbulence (the kernel never reads it)."""
    return np.zeros((MODE_ROWS, N_MODES))


_INV_TWO_PI = 1.0 / (2.0 * math.pi)
SCRATCH_SIZE = 2 * N_MODES          #: floats of scratch :func:`mode_sum_t` needs


@njit(**JIT_INLINE)
def _sincos(theta):
    """``(cos, sin)`` of ``theta``: reduced to [-pi, pi], the half angle's ``sin(h) / h`` and
    ``cos(h)`` as polynomials of degree 7 in ``h^2`` (least-squares fits at Chebyshev nodes over
    [-pi/2, pi/2]) by Horner's rule in fused multiply-adds, then doubled: absolute error under
    1e-14 over [-pi, pi], and beyond it the reduction's, about ``|theta|`` times 1.2e-16 (the
    rounding ``theta`` carries itself; tests/flow/test_flow.py)."""
    # np.floor keeps the turn count a float: math.floor's integer costs a round trip through the
    # integer unit, lane by lane, which the vectorised loop cannot do in its vectors
    h = fma(-math.pi, np.floor(fma(theta, _INV_TWO_PI, 0.5)), 0.5 * theta)
    h2 = h * h
    s = fma(h2, -7.352921759714556e-13, 1.604611306168664e-10)
    s = fma(h2, s, -2.5051803091204754e-08)
    s = fma(h2, s, 2.7557315072880714e-06)
    s = fma(h2, s, -0.0001984126980896311)
    s = fma(h2, s, 0.008333333333198602)
    s = fma(h2, s, -0.1666666666666401)
    s = h * fma(h2, s, 0.9999999999999984)
    c = fma(h2, -1.1009349841211289e-11, 2.0858439150242257e-09)
    c = fma(h2, c, -2.75569395469824e-07)
    c = fma(h2, c, 2.4801582939393112e-05)
    c = fma(h2, c, -0.0013888888861681142)
    c = fma(h2, c, 0.04166666666583436)
    c = fma(h2, c, -0.4999999999999036)
    c = fma(h2, c, 0.9999999999999981)
    return fma(c, c, -(s * s)), (s + s) * c


@njit(**JIT_BORROW)
def mode_sum_t(modes, xi_n, xi_e, xi_d, w_n, w_e, w_d, scratch):
    """The unit field at ``xi`` (NED, m) and its rate when ``xi`` moves at ``w`` (m/s);
    ``scratch`` holds at least :data:`~kite_env.flow.turbulence.SCRATCH_SIZE` floats.

    Two passes: each mode's cosine and rate into ``scratch`` (independent iterations, which the
    compiler vectorises), then the six sums over the modes in one pass (``kite_env._numba.simd.dot_3x2``).

    Returns ``(g_n, g_e, g_d, gdot_n, gdot_e, gdot_d)``.
    """
    n = modes.shape[1]
    cosines = scratch[:n]
    rates = scratch[n:2 * n]
    kn, ke, kd, phase = modes[0], modes[1], modes[2], modes[3]
    for i in range(n):
        # fused: without fastmath the compiler keeps each product and sum apart
        c, s = _sincos(fma(kn[i], xi_n, fma(ke[i], xi_e, fma(kd[i], xi_d, phase[i]))))
        cosines[i] = c
        rates[i] = s * fma(kn[i], w_n, fma(ke[i], w_e, kd[i] * w_d))
    gn, ge, gd, rn, re, rd = dot_3x2(modes[4], modes[5], modes[6], cosines, rates)
    return gn, ge, gd, -rn, -re, -rd

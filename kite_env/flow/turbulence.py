"""Frozen turbulence: a seeded sum of random Fourier modes with a von Karman spectrum (:doc:`/physics/flow`).

The unit field ``g(xi) = sum_n a_n cos(k_n . xi + phi_n)`` (NED components, dimensionless) is
frozen in the coordinates ``xi`` that move with the mean flow (:mod:`kite_env.flow.tidal_flow` advects it:
Taylor's hypothesis); :mod:`kite_env.flow.tidal_flow` scales it by the intensity and the anisotropy.

How the modes are drawn (one fixed-size set per flow, from the flow's seeded generator):

* spectrum: von Karman's isotropic energy spectrum ``E(k) ~ (k/k_e)^4 / (1 + (k/k_e)^2)^(17/6)``,
  kept over ``Y_LO <= k/k_e <= Y_HI`` (77 % of its variance; wavelengths from 66 L down to
  0.41 L: eddies much smaller than the kite's span, which the wing averages out and a point
  evaluation would overstate, are left out, and the field is normalised to the full intensity);
* wavenumber magnitudes: one mode in each of ``N_MODES`` equal-energy bands of that spectrum,
  at a uniformly drawn quantile within its band (stratified sampling: every mode carries the same
  variance, so the few modes give the most independent samples of the energy-containing range);
* directions of ``k`` uniform on the sphere; each amplitude ``a_n`` normal to its ``k_n``
  (divergence-free, Kraichnan's construction) at a uniform angle; phases uniform;
* integral length: ``k_e`` is set so that the longitudinal integral length of the truncated
  spectrum, ``L = (3 pi / 4) int E(k)/k dk / int E(k) dk``, is the one asked for (the untruncated
  von Karman value is ``k_e L = 0.747``; the truncation raises it to ``KE_TIMES_L``);
* normalisation: the amplitudes are whitened so that the field's covariance over all space,
  ``sum_n a_n a_n^T / 2``, is exactly the identity: the realised intensity is the requested one
  in every direction, not only on average over seeds.

Evaluation (:func:`mode_sum_t`) costs about 3 ns per mode: the sine and cosine come from a
polynomial on the half angle (absolute error under 1e-13) that the compiler vectorises, where
the library's scalar calls take about 12 ns per mode.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kite_env._numba import JIT, JIT_INLINE
from kite_env._numba.simd import dot, fma

N_MODES = 64
MODE_ROWS = 7                      # k_north, k_east, k_down (rad/m), phase (rad), a_north, a_east, a_down
Y_LO, Y_HI = 0.1, 16.0             # the kept band of k / k_e



def energy_spectrum_shape(y):
    """von Karman's ``E(k)`` up to a constant, ``y = k / k_e``."""
    return y**4 / (1.0 + y * y) ** (17.0 / 6.0)


def _band_tables(points: int = 4097):
    """The kept band's cumulative energy over ``y`` (for the equal-energy bands) and ``k_e L``."""
    y = np.geomspace(Y_LO, Y_HI, points)
    e_log = energy_spectrum_shape(y) * y               # E dk = E y d(ln y)
    dln = np.diff(np.log(y))
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (e_log[1:] + e_log[:-1]) * dln)])
    over_k = np.sum(0.5 * (e_log[1:] / y[1:] + e_log[:-1] / y[:-1]) * dln)
    return y, cdf / cdf[-1], 0.75 * math.pi * over_k / cdf[-1]


_Y_TABLE, _CDF_TABLE, KE_TIMES_L = _band_tables()


def draw_modes(rng: np.random.Generator, length_m: float, n_modes: int = N_MODES) -> np.ndarray:
    """``(MODE_ROWS, n_modes)`` modes of a unit frozen field with integral length ``length_m``."""
    modes = _modes_from_uniforms(rng.random((5, n_modes)), KE_TIMES_L / length_m, _Y_TABLE, _CDF_TABLE)
    amp = modes[4:7]
    w, v = np.linalg.eigh(0.5 * amp @ amp.T)
    modes[4:7] = (v @ np.diag(w**-0.5) @ v.T) @ amp          # whitened: 1/2 sum a a^T = I
    return modes


@njit(**JIT)
def _modes_from_uniforms(u, k_e, y_table, cdf_table):
    """The modes before whitening from five rows of uniform draws: the quantile within each
    equal-energy band, the direction of k (cosine of its polar angle, azimuth), the amplitude's
    angle about k, the phase."""
    n = u.shape[1]
    out = np.empty((MODE_ROWS, n))
    scale = math.sqrt(6.0 / n)               # unit variance per component for isotropic amplitudes
    ks = np.interp((np.arange(n) + u[0]) / n, cdf_table, y_table) * k_e
    for i in range(n):
        k = ks[i]
        cos_polar = 2.0 * u[1, i] - 1.0
        sin_polar = math.sqrt(1.0 - cos_polar * cos_polar)
        azimuth = 2.0 * math.pi * u[2, i]
        ca, sa = math.cos(azimuth), math.sin(azimuth)
        out[0, i] = k * sin_polar * ca
        out[1, i] = k * sin_polar * sa
        out[2, i] = k * cos_polar
        out[3, i] = 2.0 * math.pi * u[4, i]
        # the amplitude in the plane normal to k, spanned by the sphere's polar and azimuthal directions
        cg, sg = scale * math.cos(2.0 * math.pi * u[3, i]), scale * math.sin(2.0 * math.pi * u[3, i])
        out[4, i] = cg * cos_polar * ca - sg * sa
        out[5, i] = cg * cos_polar * sa + sg * ca
        out[6, i] = -cg * sin_polar
    return out


def empty_modes() -> np.ndarray:
    """The mode array of a flow without turbulence (the kernel never reads it)."""
    return np.zeros((MODE_ROWS, N_MODES))


_INV_TWO_PI = 1.0 / (2.0 * math.pi)
SCRATCH_SIZE = 2 * N_MODES          #: floats of scratch :func:`mode_sum_t` needs


@njit(**JIT_INLINE)
def _sincos(theta):
    """``(cos, sin)`` of ``theta``: reduced to [-pi, pi], Taylor series of the half angle (to its
    17th and 18th powers, absolute error under 1e-13 over [-pi/2, pi/2]) by Horner's rule in fused
    multiply-adds, then doubled."""
    h = 0.5 * (theta - 2.0 * math.pi * math.floor(theta * _INV_TWO_PI + 0.5))
    h2 = h * h
    s = fma(h2, 2.8114572543455206e-15, -7.6471637318198164e-13)
    s = fma(h2, s, 1.6059043836821613e-10)
    s = fma(h2, s, -2.5052108385441720e-08)
    s = fma(h2, s, 2.7557319223985893e-06)
    s = fma(h2, s, -1.9841269841269841e-04)
    s = fma(h2, s, 8.3333333333333332e-03)
    s = fma(h2, s, -1.6666666666666666e-01)
    s = h * fma(h2, s, 1.0)
    c = fma(h2, -1.5619206968586225e-16, 4.7794773323873853e-14)
    c = fma(h2, c, -1.1470745597729725e-11)
    c = fma(h2, c, 2.0876756987868100e-09)
    c = fma(h2, c, -2.7557319223985888e-07)
    c = fma(h2, c, 2.4801587301587302e-05)
    c = fma(h2, c, -1.3888888888888889e-03)
    c = fma(h2, c, 4.1666666666666664e-02)
    c = fma(h2, c, -0.5)
    c = fma(h2, c, 1.0)
    return c * c - s * s, 2.0 * s * c


@njit(**JIT)
def mode_sum_t(modes, xi_n, xi_e, xi_d, w_n, w_e, w_d, scratch):
    """The unit field at ``xi`` (NED, m) and its rate when ``xi`` moves at ``w`` (m/s);
    ``scratch`` holds at least :data:`~kite_env.flow.turbulence.SCRATCH_SIZE` floats.

    Two passes: each mode's cosine and rate into ``scratch`` (independent iterations, which the
    compiler vectorises), then the sums over the modes (``kite_env._numba.simd.dot``).

    Returns ``(g_n, g_e, g_d, gdot_n, gdot_e, gdot_d)``.
    """
    n = modes.shape[1]
    cosines = scratch[:n]
    rates = scratch[n:2 * n]
    kn, ke, kd, phase = modes[0], modes[1], modes[2], modes[3]
    for i in range(n):
        c, s = _sincos(kn[i] * xi_n + ke[i] * xi_e + kd[i] * xi_d + phase[i])
        cosines[i] = c
        rates[i] = s * (kn[i] * w_n + ke[i] * w_e + kd[i] * w_d)
    an, ae, ad = modes[4], modes[5], modes[6]
    return (dot(an, cosines), dot(ae, cosines), dot(ad, cosines),
            -dot(an, rates), -dot(ae, rates), -dot(ad, rates))

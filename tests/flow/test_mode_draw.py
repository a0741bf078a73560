"""The compiled draw of the turbulence's modes against the same draw written in numpy array
operations (the form it had before it was compiled): the same generator, the same draws in the
same order, the same modes to rounding. The bits are not asserted: the compiled band table takes
its powers from Newton steps between knots (a few roundings per point from numpy's), and numpy's
and the compiled library's powers may round differently on another CPU."""

import math

import numpy as np
import pytest

from kite_env.flow.turbulence import (
    ANISOTROPY,
    GROUP,
    KE_TIMES_L,
    MODE_ROWS,
    Y_LO,
    _band_table,
    band_top,
    draw_modes,
)

TETRAHEDRON = np.array([[1.0, 1.0, 1.0], [1.0, -1.0, -1.0], [-1.0, 1.0, -1.0], [-1.0, -1.0, 1.0]]) / math.sqrt(3.0)
NORMAL_1 = np.array([[1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [1.0, -1.0, 0.0]]) / math.sqrt(2.0)
NORMAL_2 = np.cross(TETRAHEDRON, NORMAL_1)


def anisotropy(axis_rad, power):
    c, s = math.cos(axis_rad), math.sin(axis_rad)
    axes = (np.array([c, s, 0.0]), np.array([-s, c, 0.0]), np.array([0.0, 0.0, 1.0]))
    return sum(r**power * np.outer(e, e) for r, e in zip(ANISOTROPY, axes, strict=True))


def band_in_numpy(y_hi):
    """``y``, the unnormalised cumulative energy by trapezoids in ``ln y`` and ``int E / k`` on
    4097 points, by numpy's powers and logarithms."""
    y = np.geomspace(Y_LO, y_hi, 4097)
    e_log = y**4 / (1.0 + y * y) ** (17.0 / 6.0) * y
    d_ln = np.diff(np.log(y))
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (e_log[1:] + e_log[:-1]) * d_ln)])
    over_k = np.sum(0.5 * (e_log[1:] / y[1:] + e_log[:-1] / y[:-1]) * d_ln)
    return y, cdf, over_k


def modes_in_numpy(rng, length_m, cutoff_m, axis_rad, n_modes=64):
    """The field's modes by array operations: the band's cumulative energy on 4097 points in
    ``ln y``, rotations from normalised normal quaternions, ``k = A^-1 q``, ``b = A a``."""
    y, cdf, _ = band_in_numpy(band_top(length_m, cutoff_m))
    quat = rng.normal(size=(n_modes // GROUP, 4))
    w, x, yq, z = (quat / np.linalg.norm(quat, axis=1, keepdims=True)).T
    rot = np.stack([np.stack([1 - 2 * (yq * yq + z * z), 2 * (x * yq - w * z), 2 * (x * z + w * yq)], axis=1),
                    np.stack([2 * (x * yq + w * z), 1 - 2 * (x * x + z * z), 2 * (yq * z - w * x)], axis=1),
                    np.stack([2 * (x * z - w * yq), 2 * (yq * z + w * x), 1 - 2 * (x * x + yq * yq)], axis=1)], axis=1)
    rot = np.repeat(rot, GROUP, axis=0)
    u = rng.random((3, n_modes))
    q = np.interp((np.arange(n_modes) + u[0]) / n_modes, cdf / cdf[-1], y) * (KE_TIMES_L / length_m)
    vertex = np.arange(n_modes) % GROUP
    turned = [np.einsum("nij,nj->in", rot, v[vertex]) for v in (NORMAL_1, NORMAL_2, TETRAHEDRON)]
    psi = 2.0 * math.pi * u[1]
    q_ned = q * (np.cos(psi) * turned[0] + np.sin(psi) * turned[1])
    modes = np.empty((MODE_ROWS, n_modes))
    modes[0:3] = anisotropy(axis_rad, -1.0) @ q_ned
    modes[3] = 2.0 * math.pi * u[2]
    modes[4:7] = anisotropy(axis_rad, 1.0) @ (math.sqrt(6.0 / n_modes) * turned[2])
    return modes


@pytest.mark.parametrize(("length_m", "cutoff_m", "axis_rad"), [(16.0, 12.0, 0.3), (5.0, 12.0, -2.0),
                                                                (40.0, 0.5, 4.0), (200.0, 3.0, 1.1)])
def test_the_compiled_draw_is_the_numpy_draw(length_m, cutoff_m, axis_rad):
    """Eight seeds each: the modes agree to 1e-12 of their scale and the generators end in the same
    state (the same draws, in the same order)."""
    for seed in range(8):
        rng_compiled, rng_numpy = np.random.default_rng(seed), np.random.default_rng(seed)
        compiled = draw_modes(rng_compiled, length_m, cutoff_m, axis_rad)
        reference = modes_in_numpy(rng_numpy, length_m, cutoff_m, axis_rad)
        scale = np.max(np.abs(reference), axis=1, keepdims=True)
        np.testing.assert_allclose(compiled / scale, reference / scale, rtol=0.0, atol=1e-12)
        assert rng_compiled.bit_generator.state == rng_numpy.bit_generator.state


@pytest.mark.parametrize(("length_m", "cutoff_m"), [(16.0, 12.0), (5.0, 12.0), (200.0, 3.0), (10000.0, 0.1)])
def test_the_band_table_is_numpys(length_m, cutoff_m):
    """The compiled table (powers by Newton steps between knots) against numpy's powers and
    logarithms, up to the widest band the flow accepts (L = 10 km, cutoff 0.1 m, where the knots'
    guesses are worst): every point's ``y`` and cumulative energy, the band's ``int E / k`` and
    its total to 1e-14, some 50 roundings (each side's own rounding is a few per point; one
    Newton step short leaves 1e-9 at the widest band)."""
    y_hi = band_top(length_m, cutoff_m)
    y, cdf, over_k, total = _band_table(y_hi)
    y_ref, cdf_ref, over_k_ref = band_in_numpy(y_hi)
    np.testing.assert_allclose(y, y_ref, rtol=1e-14, atol=0.0)
    np.testing.assert_allclose(cdf, cdf_ref / cdf_ref[-1], rtol=0.0, atol=1e-14)
    np.testing.assert_allclose([over_k, total], [over_k_ref / cdf_ref[-1], cdf_ref[-1]], rtol=1e-14)

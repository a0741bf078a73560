"""The compiled response surface (kite_env.hydro.surface) against a straightforward evaluation of
its definition: the fit's design matrix (kite_env.hydro.fit.design_matrix, one column per stored
term) of Legendre polynomials from numpy (numpy.polynomial.legendre) and, for a spline alpha, the
uniform cubic B-splines, times the stored coefficients."""

import itertools

import numpy as np
import pytest
from numpy.polynomial import legendre

from kite_env.hydro.basis import bspline_values, is_spline
from kite_env.hydro.fit import design_matrix

POINTS = 400


def _reference(surface, alpha, beta, speed, yaw_rate, rudder):
    """``(coefficients (N, 6), scale (N, 6))``: the sum over the stored terms, and the sum of the
    terms' magnitudes, the scale of the sum's rounding."""
    x = np.stack([alpha, beta, speed, yaw_rate * surface.span_m / (2.0 * speed), rudder], axis=1)
    lo, hi = surface.envelope[:, 0], surface.envelope[:, 1]
    s = np.clip(2.0 * (x - lo) / (hi - lo) - 1.0, -1.0, 1.0)
    values = []
    for v, n in enumerate(surface.shape):
        if v == 0 and is_spline(n):
            values.append(bspline_values(s[:, 0], n - 3))
        else:
            values.append(legendre.legvander(s[:, v], n - 1))
    a = design_matrix(values, list(itertools.product(*(range(n) for n in surface.shape))))
    return a @ surface.coef.T, np.abs(a) @ np.abs(surface.coef.T)


@pytest.mark.parametrize("name", ["deep_green", "ncsu_fullscale", "flying_square"])
def test_compiled_surface_is_its_design_matrix_times_its_coefficients(name, designs, rng):
    """At random points across the envelope (every alpha segment of a spline, both signs of every
    odd input) the compiled evaluation is the reference sum to 1e-12 of the scale of its terms:
    reordered partial sums and the recurrence's constant ratios round within a few units of
    1e-16 of it, a wrong basis value, weight or row by far more."""
    surface = designs[name].hydro
    env = surface.envelope
    pts = [rng.uniform(env[k, 0], env[k, 1], POINTS) for k in range(5)]
    pts[3] = pts[3] * 2.0 * pts[2] / surface.span_m          # the yaw rate in rad/s
    got = surface.coefficients(*pts)
    want, scale = _reference(surface, *pts)
    assert np.all(scale > 0.0)
    np.testing.assert_array_less(np.abs(got - want), 1e-12 * scale)

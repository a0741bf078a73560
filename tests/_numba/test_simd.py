"""kite_env._numba.simd: the explicit fused multiply-adds and vector sums the kernels use without
fastmath, against exact arithmetic."""

from fractions import Fraction

import numpy as np
import pytest
from numba import njit

from kite_env._numba.simd import LANES, dot, dot_3x2, fma, weighted_rows


@njit
def _fma(a, b, c):
    return fma(a, b, c)


@njit
def _dot(a, b):
    return dot(a, b)


@njit
def _dot_3x2(a0, a1, a2, b0, b1):
    return dot_3x2(a0, a1, a2, b0, b1)


@njit
def _weighted_rows(rows, t0, weights, q0, q1, basis, u0, n4):
    return weighted_rows(rows, t0, weights, q0, q1, basis, u0, n4)


def test_fma_rounds_once():
    a, b, c = 1.0 + 2.0**-30, 1.0 - 2.0**-30, -1.0          # a b = 1 - 2^-60: 1.0 once rounded
    assert a * b + c == 0.0
    assert _fma(a, b, c) == -(2.0**-60)


@pytest.mark.parametrize("n", [1, 3, 4, 7, 64, 65])
def test_dot_is_the_sum_of_products_with_its_tail(n, rng):
    a, b = rng.normal(size=n), rng.normal(size=n + 2)          # b may be longer: a's length counts
    exact = float(sum(Fraction(x) * Fraction(y) for x, y in zip(a, b[:n], strict=True)))
    scale = float(np.abs(a) @ np.abs(b[:n]))
    assert abs(_dot(a, b) - exact) <= 4 * n * np.finfo(float).eps * scale


@pytest.mark.parametrize("n", [3, 64, 66])
def test_dot_3x2_is_dot_of_each_pair_bit_for_bit(n, rng):
    a = [rng.normal(size=n) for _ in range(3)]
    b = [rng.normal(size=n + 1) for _ in range(2)]
    want = [_dot(a[i], b[j]) for j in range(2) for i in range(3)]
    assert _dot_3x2(*a, *b) == tuple(want)


def test_weighted_rows_is_the_two_level_sum_lane_by_lane(rng):
    n4, q0, q1, t0, u0 = 3, 2, 7, 5, 1
    rows = rng.normal(size=(t0 + (q1 - q0) * n4 + 4, LANES))
    weights = rng.normal(size=q1 + 1)
    basis = rng.normal(size=u0 + n4 + 1)
    got = _weighted_rows(rows, t0, weights, q0, q1, basis, u0, n4)
    block = rows[t0:t0 + (q1 - q0) * n4].reshape(q1 - q0, n4, LANES)
    want = np.einsum("q,u,qul->l", weights[q0:q1], basis[u0:u0 + n4], block)
    assert len(got) == 6
    np.testing.assert_allclose(got, want[:6], rtol=1e-13, atol=1e-13)

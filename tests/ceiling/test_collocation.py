"""The collocation's Radau scheme: exact on polynomials of its degree (derivatives at the points,
the end value, the quadrature); its quadrature is exact to degree 2d - 2, Radau's."""

import numpy as np
import pytest

pytest.importorskip("casadi")

from kite_env.ceiling.collocation import radau_points  # noqa: E402


@pytest.mark.parametrize("degree", [2, 3, 4])
def test_radau_scheme_is_exact_on_polynomials(degree):
    tau, c, d, b = radau_points(degree)
    assert tau[0] == 0.0 and tau[-1] == pytest.approx(1.0)            # Radau IIA: the end is a point
    rng = np.random.default_rng(degree)
    poly = np.poly1d(rng.normal(size=degree + 1))                      # degree d: interpolated exactly
    values = poly(tau)
    np.testing.assert_allclose(values @ c, np.polyder(poly)(tau), rtol=1e-10, atol=1e-10)
    assert values @ d == pytest.approx(poly(1.0), rel=1e-12)
    # quadrature through the collocation points only (b[0] is 0): exact to degree 2d - 2
    high = np.poly1d(rng.normal(size=2 * degree - 1))
    assert b[0] == pytest.approx(0.0, abs=1e-12)
    assert high(tau) @ b == pytest.approx(np.polyint(high)(1.0), rel=1e-10)


def test_without_casadi_the_ceiling_names_the_extra_and_the_core_imports(monkeypatch):
    import sys

    from kite_env.ceiling import require_casadi
    monkeypatch.setitem(sys.modules, "casadi", None)          # as if the [hydro] extra were missing
    with pytest.raises(ImportError, match=r"\[hydro\]"):
        require_casadi()
    import kite_env.ceiling.api  # noqa: F401  (imports casadi only when a ceiling is computed)

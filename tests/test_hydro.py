"""Coefficient tables, response-surface fitting and evaluation (DESIGN.md 6)."""

import itertools
import json
import math

import numpy as np
import pytest

from kite_env.hydro import (
    COEFFICIENTS,
    CoefficientTable,
    ResponseSurface,
    _basis,
    fit_inputs,
    fit_response_surface,
    legendre_values,
)

SPAN = 12.0


def grid_inputs(levels=(5, 5, 3, 5, 5)):
    a = np.radians(np.linspace(-6, 18, levels[0]))
    b = np.radians(np.linspace(-12, 12, levels[1]))
    v = np.linspace(5, 20, levels[2])
    rh = np.linspace(-0.3, 0.3, levels[3])
    d = np.radians(np.linspace(-20, 20, levels[4]))
    g = np.array(list(itertools.product(a, b, v, rh, d)))
    g[:, 3] = g[:, 3] * 2 * g[:, 2] / SPAN        # yaw rate in rad/s, r b / 2V on a grid
    return g


def legendre_of_table(inputs, symmetric):
    x = fit_inputs(inputs, SPAN)
    lo, hi = x.min(0), x.max(0)
    if symmetric:
        for v in (1, 3, 4):
            m = np.abs(x[:, v]).max()
            lo[v], hi[v] = -m, m
    s = 2 * (x - lo) / (hi - lo) - 1
    return np.stack([legendre_values(s[:, v]) for v in range(5)])


def known_polynomials(inputs, rng, orders_per_coef, symmetric):
    """Each coefficient a random polynomial with every term of its tensor orders present."""
    lv = legendre_of_table(inputs, symmetric)
    out = np.zeros((len(inputs), 6))
    for k, orders in enumerate(orders_per_coef):
        idx = list(itertools.product(*(range(o + 1) for o in orders)))
        if symmetric:
            odd = COEFFICIENTS[k] in ("CSF", "Croll", "Cyaw")
            idx = [m for m in idx if ((m[1] + m[3] + m[4]) % 2 == 1) == odd]
        c = rng.uniform(0.5, 1.5, len(idx)) * rng.choice([-1, 1], len(idx))
        out[:, k] = _basis(lv, idx) @ c
    return out


def test_fit_recovers_known_polynomials_and_their_orders(rng):
    inputs = grid_inputs()
    orders = [(2, 1, 0, 3, 1), (3, 0, 1, 0, 0), (1, 2, 2, 1, 3), (0, 0, 0, 1, 0), (3, 3, 0, 0, 2), (1, 1, 1, 1, 1)]
    table = CoefficientTable(inputs, known_polynomials(inputs, rng, orders, symmetric=False))
    surface = fit_response_surface(table, SPAN, symmetric=False, max_terms=1024)
    for k, name in enumerate(COEFFICIENTS):
        assert tuple(surface.orders[name]) == orders[k], name
    assert surface.shape == tuple(max(o[v] for o in orders) + 1 for v in range(5))
    fitted = surface.coefficients(*inputs.T)
    scale = np.abs(table.outputs).max(axis=0)
    assert np.max(np.abs(fitted - table.outputs) / scale) < 1e-10
    for name in COEFFICIENTS:
        assert surface.report[name]["r2"] > 1 - 1e-14


def test_parity_is_respected_for_symmetric_kites(rng):
    inputs = grid_inputs()
    orders = [(2, 2, 1, 2, 2), (3, 2, 0, 2, 0), (1, 3, 0, 3, 1), (2, 1, 0, 1, 1), (3, 2, 1, 0, 2), (1, 3, 1, 1, 3)]
    outputs = known_polynomials(inputs, rng, orders, symmetric=True)
    # noise without parity: the fit must still keep exact parity
    outputs += 1e-3 * rng.normal(size=outputs.shape)
    surface = fit_response_surface(CoefficientTable(inputs, outputs), SPAN, symmetric=True)
    a, v = np.radians(7.0), 11.0
    for b, r, d in rng.uniform(-0.15, 0.15, (20, 3)):
        plus = surface.coefficients(a, b, v, r, d)
        minus = surface.coefficients(a, -b, v, -r, -d)
        np.testing.assert_allclose(minus[[0, 1, 4]], plus[[0, 1, 4]], rtol=0, atol=1e-13)   # even
        np.testing.assert_allclose(minus[[2, 3, 5]], -plus[[2, 3, 5]], rtol=0, atol=1e-13)  # odd
    zero = surface.coefficients(np.radians([0, 5, 10]), 0.0, 10.0, 0.0, 0.0)
    assert np.all(zero[:, [2, 3, 5]] == 0.0)


def test_compiled_evaluation_matches_numpy_basis(designs, rng):
    from tests.reference_model import surface_numpy

    for design in designs.values():
        s = design.hydro
        for _ in range(20):
            pt = [rng.uniform(*s.envelope[0]), rng.uniform(*s.envelope[1]), rng.uniform(*s.envelope[2]), 0.0,
                  rng.uniform(*s.envelope[4])]
            pt[3] = rng.uniform(*s.envelope[3]) * 2 * pt[2] / s.span_m
            np.testing.assert_allclose(s.coefficients(*pt), surface_numpy(s, *pt), rtol=1e-12, atol=1e-14)


def test_inputs_outside_the_envelope_are_clamped_and_flagged(designs):
    s = designs["deep_green"].hydro
    a_hi = s.envelope[0, 1]
    inside, flag_in = s.coefficients(a_hi, 0.0, 10.0, 0.0, 0.0, return_clamped=True)
    beyond, flag_out = s.coefficients(a_hi + 0.3, 0.0, 10.0, 0.0, 0.0, return_clamped=True)
    assert not flag_in and flag_out
    np.testing.assert_allclose(beyond, inside, rtol=0, atol=1e-15)


def test_frame_import_round_trip(designs, tmp_path):
    """A body-frame table written in the thesis's analysis frame (rotated 180 deg about y, body-axis
    forces) and read back gives the same body-frame table and the same fitted surface."""
    original = designs["flying_square"].hydro.table.to_body_frame()
    foreign = original.from_body_frame("geometry_rot_y180", "body")
    # what the thesis says of its analysis frame: the yaw rate is defined the opposite way
    np.testing.assert_allclose(foreign.inputs[:, 3], -original.inputs[:, 3])
    # a kite yawing nose-right (positive Cyaw in the body frame) is negative about the aft x-up frame
    np.testing.assert_allclose(foreign.outputs[:, 5], -original.outputs[:, 5])
    path = tmp_path / "thesis_frame.csv"
    foreign.write_csv(path)
    back = CoefficientTable.read_csv(path)
    assert back.frame == "geometry_rot_y180" and back.force_axes == "body"
    body = back.to_body_frame()
    np.testing.assert_allclose(body.inputs, original.inputs, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(body.outputs, original.outputs, rtol=1e-7, atol=1e-9)
    a = fit_response_surface(original, 2.0, True)
    b = fit_response_surface(back, 2.0, True)
    pts = original.inputs[::37]
    np.testing.assert_allclose(b.coefficients(*pts.T), a.coefficients(*pts.T), atol=1e-7)


def test_table_validation_names_the_problem(tmp_path):
    inputs = grid_inputs((3, 3, 2, 3, 3))
    outputs = np.zeros((len(inputs), 6))
    outputs[7, 2] = np.nan
    with pytest.raises(ValueError, match="outputs.*row 7 column 'CSF'"):
        CoefficientTable(inputs, outputs)
    with pytest.raises(ValueError, match=r"expected shape \(N, 5\)"):
        CoefficientTable(inputs[:, :4], np.zeros((len(inputs), 6)))
    bad = inputs.copy()
    bad[0, 2] = 0.0
    with pytest.raises(ValueError, match="speed_m_s must be in"):
        CoefficientTable(bad, np.zeros((len(inputs), 6)))
    with pytest.raises(ValueError, match="table.frame"):
        CoefficientTable(inputs, np.zeros((len(inputs), 6)), frame="wind_up")


def test_fit_with_more_orders_than_levels_is_rejected(rng):
    inputs = grid_inputs((5, 5, 3, 5, 5))
    table = CoefficientTable(inputs, rng.normal(size=(len(inputs), 6)))
    surface = fit_response_surface(table, SPAN, symmetric=False)
    data = surface.to_json()
    data["orders"]["CL"] = [1, 1, 3, 1, 1]            # speed has 3 levels: order 3 is not identifiable
    with pytest.raises(ValueError, match="order 3 in speed_m_s needs at least 4 distinct levels"):
        ResponseSurface.from_json(data, table)


@pytest.mark.parametrize("name", ["deep_green", "ncsu_fullscale", "flying_square"])
def test_stored_fit_matches_a_fresh_fit_of_the_stored_table(name, designs):
    design = designs[name]
    stored = design.hydro
    fresh = fit_response_surface(stored.table, design.reference_span_m, design.symmetric)
    assert fresh.shape == stored.shape
    assert {k: tuple(v) for k, v in fresh.orders.items()} == {k: tuple(v) for k, v in stored.orders.items()}
    np.testing.assert_allclose(fresh.coef, stored.coef, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(fresh.envelope, stored.envelope, rtol=1e-12)


@pytest.mark.parametrize("name", ["deep_green", "ncsu_fullscale", "flying_square"])
def test_stored_fit_reproduces_its_table(name, designs):
    """R^2 measured here against the table, not read from the fit's own report."""
    s = designs[name].hydro
    table = s.table.to_body_frame()
    pred = s.coefficients(*table.inputs.T)
    y = table.outputs
    r2 = 1 - ((pred - y) ** 2).sum(0) / ((y - y.mean(0)) ** 2).sum(0)
    limits = {"CD": 0.995, "CL": 0.995, "Cpitch": 0.995, "CSF": 0.99, "Croll": 0.99, "Cyaw": 0.99}
    for k, name_c in enumerate(COEFFICIENTS):
        assert r2[k] >= limits[name_c], (name_c, r2[k])
        assert r2[k] == pytest.approx(s.report[name_c]["r2"], abs=1e-9)


def test_flying_square_lateral_coefficients_vanish_when_symmetric(designs):
    s = designs["flying_square"].hydro
    a = np.radians(np.linspace(-6, 14, 11))
    for v in (1.0, 3.0, 7.0):
        c = s.coefficients(a, 0.0, v, 0.0, 0.0)
        assert np.max(np.abs(c[:, [2, 3, 5]])) < 1e-12
    # and so does the analysis itself (the table, not only the fit's parity)
    t = s.table.to_body_frame()
    sym = (t.inputs[:, 1] == 0) & (t.inputs[:, 3] == 0) & (t.inputs[:, 4] == 0)
    assert sym.sum() >= 10
    assert np.max(np.abs(t.outputs[sym][:, [2, 3, 5]])) < 1e-6


def test_stored_fit_file_is_what_the_design_reads(designs):
    design = designs["deep_green"]
    data = json.loads((__import__("pathlib").Path(design.source).parent / "deep_green.fit.json").read_text())
    assert data["table_sha256"] == design.hydro.table.sha256()
    assert math.isclose(data["span_m"], design.reference_span_m)

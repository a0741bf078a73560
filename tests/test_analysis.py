"""The stored tables are what the AeroSandbox analysis of the design files gives (needs [hydro])."""

import numpy as np
import pytest

pytest.importorskip("aerosandbox")

from kite_env.analysis import analyse  # noqa: E402
from kite_env.design import load_design_basis  # noqa: E402
from kite_env.hydro import CoefficientTable  # noqa: E402


@pytest.mark.parametrize("name", ["flying_square", "deep_green"])
def test_stored_table_is_reproduced_by_the_analysis(name):
    basis = load_design_basis(name)
    grid = dict(basis.config["hydro"]["analysis"])
    for key in ("alpha_deg", "beta_deg", "yaw_rate_hat"):
        grid[key] = [grid[key][1], grid[key][-2]]
    grid["rudder_deg"] = [0.0, grid["rudder_deg"][-1]]
    fresh = analyse(basis, grid)
    stored = CoefficientTable.read_csv(basis.config_path(basis.config["hydro"]["table"]))
    index = {tuple(np.round(row, 9)): k for k, row in enumerate(stored.inputs)}
    rows = [index[tuple(np.round(row, 9))] for row in fresh.inputs]
    np.testing.assert_allclose(fresh.outputs, stored.outputs[rows], rtol=1e-6, atol=1e-8)
    assert fresh.provenance["damping_derivatives"] == pytest.approx(stored.provenance["damping_derivatives"], rel=1e-6)


def test_aerobuildup_signs_in_the_body_frame():
    """Positive sideslip: side force to port and a weathercock yaw moment; positive rudder: nose
    right (starboard); positive yaw rate: damped and rolling the advancing wing up."""
    basis = load_design_basis("deep_green")
    grid = {"alpha_deg": [6.0], "beta_deg": [0.0, 6.0], "speed_m_s": [10.0], "yaw_rate_hat": [0.0, 0.15],
            "rudder_deg": [0.0, 10.0]}
    t = analyse(basis, grid)
    c = {tuple(np.round(np.degrees(r[[1, 4]]), 6)) + (round(float(r[3]), 6),): o
         for r, o in zip(t.inputs, t.outputs, strict=True)}
    r_hat = 0.15 * 2 * 10.0 / basis.reference_span_m
    beta, rud, rate = c[(6.0, 0.0, 0.0)], c[(0.0, 10.0, 0.0)], c[(0.0, 0.0, round(r_hat, 6))]
    assert beta[2] < 0 and beta[5] > 0
    assert rud[5] > 0
    assert rate[5] < 0 and rate[3] > 0

"""The stored tables are what the AeroSandbox analysis of the design files gives (needs [hydro])."""

import math

import numpy as np
import pytest

pytest.importorskip("aerosandbox")

from kite_env.design.kite_design import load_design_basis  # noqa: E402
from kite_env.hydro.analysis import K_E_D0, PostStall, _run, analyse, induced_drag_factor  # noqa: E402
from kite_env.hydro.table import CoefficientTable  # noqa: E402


@pytest.mark.parametrize("name", ["flying_square", "deep_green", "ncsu_fullscale"])
def test_stored_table_is_reproduced_by_the_analysis(name):
    basis = load_design_basis(name)
    grid = dict(basis.config["hydro"]["analysis"])
    for key in ("alpha_deg", "beta_deg", "yaw_rate_hat"):
        grid[key] = [grid[key][1], grid[key][-2]]
    grid["rudder_deg"] = [0.0, grid["rudder_deg"][-1]]
    fresh = analyse(basis, grid)
    stored = CoefficientTable.read_csv(basis.config_path(basis.config["hydro"]["table"]))
    # the stored inputs keep the CSV's nine significant digits (a yaw rate above 1 rad/s keeps
    # eight decimals), so both sides are compared at that precision
    key = lambda row: tuple(float(f"{v:.9g}") for v in row)                    # noqa: E731
    index = {key(row): k for k, row in enumerate(stored.inputs)}
    rows = [index[key(row)] for row in fresh.inputs]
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


def test_viterna_corrigan_post_stall_model():
    """The stalled wing's model against Viterna and Corrigan's formulas: it meets AeroBuildup at
    the stall point, gives CD_max = 1.11 + 0.018 AR and no lift at 90 deg, and its blend weight
    rises from 0 to 1 over the blend with zero slope at both ends."""
    basis = load_design_basis("deep_green")
    k, _ = induced_drag_factor(basis)
    ps = PostStall(basis, "wing", [12.0], 4.0, k)
    a_s, cl_s, cd_s = ps.stall[12.0]
    assert 14.0 < a_s < 22.0 and 1.2 < cl_s < 2.2
    geo = basis.geometry.surface("wing")
    ar = (2 * max(abs(geo.leading_edges_m[:, 1]))) ** 2 / geo.area_m2
    cd_max = 1.11 + 0.018 * ar
    cl, cd = ps.viterna(np.array([a_s, 90.0]), 12.0)
    np.testing.assert_allclose([cl[0], cd[0]], [cl_s, cd_s], rtol=1e-12)
    assert cd[1] == pytest.approx(cd_max, rel=1e-12) and abs(cl[1]) < 1e-12
    w = ps.weight(np.array([a_s - 1.0, a_s, a_s + 1e-4, a_s + 2.0, a_s + 4.0 - 1e-4, a_s + 4.0, a_s + 9.0]), 12.0)
    np.testing.assert_allclose(w[[0, 1, 3, 5, 6]], [0.0, 0.0, 0.5, 1.0, 1.0], atol=1e-12)
    assert w[2] < 1e-6 and 1.0 - w[4] < 1e-6            # zero slope at both ends of the blend
    # the lift change past the stall: the blended lift meets the model from a_s + 4 deg on
    inc = ps.increment(np.array([a_s + 6.0]), np.array([12.0]))
    ab = _run(basis, np.array([a_s + 6.0]), np.zeros(1), np.full(1, 12.0), np.zeros(1), 0.0, include={"wing"})[0]
    cl6, _ = ps.viterna(np.array([a_s + 6.0]), 12.0)
    assert ab[1] + inc[0, 1] == pytest.approx(cl6[0] * geo.area_m2 / basis.reference_area_m2, rel=1e-9)


def test_downwash_is_prandtls_lifting_line_value():
    """d eps / d alpha recorded by the analysis is 2 CL_alpha,w / (pi AR_w), with the wing's lift
    slope from its own AeroBuildup run here and its aspect ratio from the design's sections."""
    basis = load_design_basis("deep_green")
    grid = dict(basis.config["hydro"]["analysis"])
    grid.update({"alpha_deg": [6.0], "beta_deg": [0.0], "speed_m_s": [12.0], "yaw_rate_hat": [0.0],
                 "rudder_deg": [0.0]})
    dw = analyse(basis, grid).provenance["downwash"]
    a = np.array([-2.0, 6.0])
    cl = _run(basis, a, np.zeros(2), np.full(2, 12.0), np.zeros(2), 0.0, include={"wing"})[:, 1]
    geo = basis.geometry.surface("wing")
    le, chords = geo.leading_edges_m, geo.chords_m
    area = 2 * float(np.sum(np.hypot(np.diff(le[:, 1]), np.diff(le[:, 2])) * 0.5 * (chords[1:] + chords[:-1])))
    ar = (2 * le[-1, 1]) ** 2 / area
    cl_alpha_own = (cl[1] - cl[0]) / math.radians(8.0) * basis.reference_area_m2 / area     # per rad
    assert dw["deps_dalpha"] == pytest.approx(2 * cl_alpha_own / (math.pi * ar), rel=0.03)


def test_induced_drag_is_the_whole_airplanes_without_the_double_count():
    """Assembled from component runs, the table's drag at zero sideslip (below the stall, no
    tail in the downwash) is AeroBuildup's whole-airplane drag with its induced drag times
    Nita and Scholz's k_e,D0."""
    basis = load_design_basis("deep_green")
    grid = {"alpha_deg": [0.0, 6.0, 10.0], "beta_deg": [0.0], "speed_m_s": [12.0], "yaw_rate_hat": [0.0],
            "rudder_deg": [0.0], "downwash_surfaces": [], "post_stall_surfaces": []}
    t = analyse(basis, grid)
    a = np.array([0.0, 6.0, 10.0])
    z = np.zeros(3)
    full = _run(basis, a, z, np.full(3, 12.0), z, 0.0, induced=True)
    free = _run(basis, a, z, np.full(3, 12.0), z, 0.0)
    expected = free[:, 0] + K_E_D0 * (full[:, 0] - free[:, 0])
    np.testing.assert_allclose(t.outputs[:, 0], expected, rtol=1e-9)
    np.testing.assert_allclose(t.outputs[:, 1:], full[:, 1:], rtol=1e-9, atol=1e-12)

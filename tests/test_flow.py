"""Tidal flow: tide, flood/ebb directions, shear, turbulence statistics, site tables."""

import math

import numpy as np
import pytest

from kite_env.flow import SiteTable, TidalFlow, flow_eval_t


def at_height(h):
    return np.array([0.0, 0.0, -h])


def test_steady_flow_speed_and_direction():
    flow = TidalFlow(speed=1.8, direction_deg=90.0, water_depth_m=80.0)
    np.testing.assert_allclose(flow.velocity(12.0, at_height(30.0)), [0.0, 1.8, 0.0], atol=1e-15)
    assert flow.mean_direction_rad() == pytest.approx(math.pi / 2)


def test_tide_switches_between_flood_and_ebb_directions():
    flow = TidalFlow(speed=0.0, amplitude=2.0, period_s=1000.0, direction_deg=30.0, ebb_direction_deg=200.0)
    flood = flow.velocity(250.0, at_height(50))          # s = +2
    ebb = flow.velocity(750.0, at_height(50))            # s = -2
    np.testing.assert_allclose(flood, 2.0 * np.array([math.cos(math.radians(30)), math.sin(math.radians(30)), 0]),
                               atol=1e-12)
    np.testing.assert_allclose(ebb, 2.0 * np.array([math.cos(math.radians(200)), math.sin(math.radians(200)), 0]),
                               atol=1e-12)
    assert np.linalg.norm(flow.velocity(500.0, at_height(50))) < 1e-12      # slack water


def test_power_law_shear_with_height():
    flow = TidalFlow(speed=2.0, shear_exponent=1 / 7, water_depth_m=100.0)
    for h in (5.0, 25.0, 50.0, 99.0):
        assert np.linalg.norm(flow.velocity(0.0, at_height(h))) == pytest.approx(2.0 * (h / 100.0) ** (1 / 7))
    assert np.linalg.norm(flow.velocity(0.0, at_height(150.0))) == pytest.approx(2.0)   # held at the surface
    ref = TidalFlow(speed=2.0, shear_exponent=1 / 7, shear_reference_height_m=40.0, water_depth_m=100.0)
    assert np.linalg.norm(ref.velocity(0.0, at_height(40.0))) == pytest.approx(2.0)


def test_turbulence_statistics():
    speed, ti, t_l = 1.5, 0.1, 8.0
    flow = TidalFlow(speed=speed, direction_deg=0.0, turbulence_intensity=ti, turbulence_time_s=t_l, seed=7)
    t = np.arange(0.0, 40000.0, 2.0)
    v = np.array([flow.velocity(tt, at_height(50.0)) for tt in t])
    fluct = v - [speed, 0.0, 0.0]
    np.testing.assert_allclose(fluct.std(axis=0), ti * speed * np.array([1.0, 0.75, 0.56]), rtol=0.08)
    np.testing.assert_allclose(fluct.mean(axis=0), 0.0, atol=0.1 * ti * speed)
    u = fluct[:, 0]
    lag = int(t_l / 2.0)
    rho = np.corrcoef(u[:-lag], u[lag:])[0, 1]
    assert rho == pytest.approx(math.exp(-1.0), abs=0.06)      # exponential autocorrelation at one time scale


def test_turbulence_is_reproducible_and_a_pure_function_of_time():
    a = TidalFlow(speed=1.5, turbulence_intensity=0.1, seed=11)
    b = TidalFlow(speed=1.5, turbulence_intensity=0.1, seed=11)
    c = TidalFlow(speed=1.5, turbulence_intensity=0.1, seed=12)
    late_first = b.velocity(2500.3, at_height(40))              # b extends its series out of order
    np.testing.assert_array_equal(a.velocity(2500.3, at_height(40)), late_first)
    np.testing.assert_array_equal(a.velocity(10.0, at_height(40)), b.velocity(10.0, at_height(40)))
    assert not np.allclose(a.velocity(10.0, at_height(40)), c.velocity(10.0, at_height(40)))


@pytest.mark.parametrize("site", [False, True])
def test_analytic_rates_match_finite_differences(site):
    if site:
        t = np.array([0.0, 100.0, 250.0])
        h = np.array([0.0, 30.0, 80.0])
        table = SiteTable(t, h, np.array([[1.0, 1.4, 1.6], [0.5, 0.9, 1.2], [-0.2, 0.1, 0.3]]) ** 2,
                          np.array([[10.0, 12.0, 14.0], [20.0, 25.0, 30.0], [180.0, 185.0, 190.0]]))
        flow = TidalFlow(site=table, turbulence_intensity=0.08, seed=2, water_depth_m=80.0)
    else:
        flow = TidalFlow(speed=1.2, amplitude=0.8, period_s=700.0, phase_deg=20.0, direction_deg=70.0,
                         shear_exponent=0.15, turbulence_intensity=0.1, turbulence_time_s=6.0, seed=5,
                         water_depth_m=90.0)
    row, knots, sv, st, sh = flow.arrays(400.0)
    eps = 1e-6
    for tt, hh in ((37.3, 22.1), (120.4, 55.5), (211.9, 61.7)):
        out = np.array(flow_eval_t(tt, -hh, row, knots, sv, st, sh))
        d_t = (np.array(flow_eval_t(tt + eps, -hh, row, knots, sv, st, sh)[:3])
               - np.array(flow_eval_t(tt - eps, -hh, row, knots, sv, st, sh)[:3])) / (2 * eps)
        d_h = (np.array(flow_eval_t(tt, -(hh + eps), row, knots, sv, st, sh)[:3])
               - np.array(flow_eval_t(tt, -(hh - eps), row, knots, sv, st, sh)[:3])) / (2 * eps)
        np.testing.assert_allclose(out[3:6], d_t, rtol=1e-5, atol=1e-8)
        np.testing.assert_allclose(out[6:9], d_h, rtol=1e-5, atol=1e-8)


def test_site_table_interpolates_bilinearly(tmp_path):
    path = tmp_path / "site.csv"
    rows = ["time_s,height_m,speed_m_s,direction_deg"]
    for t in (0.0, 600.0):
        for h in (10.0, 60.0):
            rows.append(f"{t},{h},{1.0 + t / 600.0 + h / 100.0},{90.0}")
    path.write_text("\n".join(rows) + "\n")
    flow = TidalFlow(site=SiteTable.read_csv(path), water_depth_m=70.0)
    np.testing.assert_allclose(flow.velocity(600.0, at_height(60.0)), [0.0, 2.6, 0.0], atol=1e-12)
    np.testing.assert_allclose(flow.velocity(300.0, at_height(35.0)), [0.0, 1.85, 0.0], atol=1e-12)


def test_flow_validation_names_the_field():
    with pytest.raises(ValueError, match=r"flow.turbulence_intensity: 0.9 is outside the allowed range \[0.0, 0.5\]"):
        TidalFlow(turbulence_intensity=0.9)
    with pytest.raises(ValueError, match="flow.speed: must be finite"):
        TidalFlow(speed=float("nan"))
    with pytest.raises(ValueError, match="flow: .*unexpected keyword argument 'sped'"):
        TidalFlow.from_config({"sped": 1.0})
    with pytest.raises(ValueError, match="site.time_s: must be a strictly increasing"):
        SiteTable(np.array([0.0, 0.0]), np.array([0.0, 1.0]), np.ones((2, 2)), np.zeros((2, 2)))

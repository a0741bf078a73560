"""Tidal flow: tide, flood/ebb directions, shear, frozen turbulence, site tables."""

import math

import numpy as np
import pytest
from numba import njit

from kite_env.flow.tidal_flow import SiteTable, TidalFlow, flow_eval_t
from kite_env.flow.turbulence import KE_TIMES_L, N_MODES, SCRATCH_SIZE, _sincos, energy_spectrum_shape, kept_band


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


def local_components(flow, t, p):
    """Turbulent part of the flow in the local mean axes (longitudinal, lateral, down)."""
    u = flow.mean_velocity(t, p)
    c, s = u[0] / np.linalg.norm(u), u[1] / np.linalg.norm(u)
    d = flow.velocity(t, p) - u
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]])


@pytest.mark.parametrize("seed", range(6))
def test_measured_turbulence_intensity_matches_the_request(seed):
    """At a fixed point (the field sweeping past) and over space at a fixed time, the standard
    deviations are the requested intensity times 1 : 0.75 : 0.56, within 5 % for every seed (the
    amplitudes' whitening makes each realisation's intensity exact, up to the sampling of a finite
    record; without it, single seeds miss by 10-15 %)."""
    speed, ti = 1.5, 0.1
    flow = TidalFlow(speed=speed, direction_deg=40.0, turbulence_intensity=ti, turbulence_time_s=8.0, seed=seed)
    want = ti * speed * np.array([1.0, 0.75, 0.56])
    series = np.array([local_components(flow, t, at_height(50.0)) for t in np.arange(0.0, 40000.0, 2.0)])
    np.testing.assert_allclose(series.std(axis=0), want, rtol=0.05)
    np.testing.assert_allclose(series.mean(axis=0), 0.0, atol=0.1 * ti * speed)
    rng = np.random.default_rng(seed)
    points = rng.uniform(-3000.0, 3000.0, (20000, 3))
    points[:, 2] = -50.0
    space = np.array([local_components(flow, 100.0, p) for p in points])
    np.testing.assert_allclose(space.std(axis=0), want, rtol=0.05)


def turbulent_part(flow, t, p):
    """``u'``: the flow less its mean."""
    return flow.velocity(t, p) - flow.mean_velocity(t, p)


def test_frozen_field_is_carried_by_one_convection_velocity():
    """``u'(t + dt, p + U_c dt) == u'(t, p)`` at every height, ``U_c`` the mean flow at the
    convection height (so a sheared flow does not shear the field); and the field does vary in
    space."""
    flow = TidalFlow(speed=1.8, direction_deg=120.0, shear_exponent=1 / 7, turbulence_intensity=0.1,
                     turbulence_time_s=10.0, turbulence_height_m=35.0, seed=4, water_depth_m=100.0)
    u_c = flow.mean_velocity(0.0, at_height(35.0))
    assert np.linalg.norm(u_c - flow.mean_velocity(0.0, at_height(90.0))) > 0.1          # sheared
    rng = np.random.default_rng(1)
    for _ in range(20):
        p = np.array([rng.uniform(-200, 200), rng.uniform(-200, 200), -rng.uniform(5.0, 95.0)])
        t, dt = rng.uniform(0.0, 300.0), rng.uniform(0.1, 100.0)
        np.testing.assert_allclose(turbulent_part(flow, t + dt, p + u_c * dt), turbulent_part(flow, t, p),
                                   rtol=0, atol=1e-11)
        # a kite crossing the field sees it change: 20 m crosswind is about one integral length
        cross = np.cross(u_c / np.linalg.norm(u_c), [0.0, 0.0, 1.0]) * 20.0
        assert np.linalg.norm(flow.velocity(t, p + cross) - flow.velocity(t, p)) > 1e-3


def central_gradient(flow, t, p, eps=1e-3):
    """``d u'_i / d x_j`` (NED) at ``p`` by central differences."""
    grad = np.empty((3, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = eps
        grad[:, j] = (turbulent_part(flow, t, p + e) - turbulent_part(flow, t, p - e)) / (2.0 * eps)
    return grad


def test_vertical_gradients_stay_bounded_over_three_hours_of_sheared_flow():
    """Carried by one convection velocity, the field at any time is the start's translated, so the
    rms of ``d u'/dz`` over a region the kite flies in (400 m square, 20-80 m above the seabed,
    800 points) stays what the modes give for all space, ``sigma^2 sum_n b_n^2 k_z,n^2 / 2``:
    within 25 % of it, and of the start, at every hour of a 3 h steady sheared flow (a field
    sheared by each height's own mean flow grows its vertical gradients linearly with time,
    by 40x over 3 h)."""
    flow = TidalFlow(speed=1.6, direction_deg=30.0, shear_exponent=1 / 7, turbulence_intensity=0.1,
                     turbulence_time_s=10.0, seed=7, water_depth_m=100.0)
    m = flow.modes
    sigma = flow.turbulence_intensity * np.linalg.norm(flow.mean_velocity(0.0, at_height(flow.turbulence_height_m)))
    want = sigma * math.sqrt(0.5 * np.sum(m[4:7] ** 2 * m[2] ** 2))
    rng = np.random.default_rng(3)
    points = np.column_stack([rng.uniform(-200.0, 200.0, (800, 2)), -rng.uniform(20.0, 80.0, 800)])
    rms = []
    for t in (0.0, 3600.0, 7200.0, 10800.0):
        dz = np.array([central_gradient(flow, t, p)[:, 2] for p in points])
        rms.append(math.sqrt(np.mean(np.sum(dz**2, axis=1))))
    np.testing.assert_allclose(rms, want, rtol=0.25)
    np.testing.assert_allclose(rms, rms[0], rtol=0.25)


def advection_by_quadrature(flow, t, p, t0=0.0, panels=4000, kinks=()):
    """``int_t0^t U(tau, h) dtau`` by Gauss-Legendre panels over the mean velocity, with panel edges
    also at the ``kinks`` (times where the velocity's slope jumps)."""
    x, w = np.polynomial.legendre.leggauss(8)
    edges = np.union1d(np.linspace(t0, t, panels + 1), [k for k in kinks if t0 < k < t])
    total = np.zeros(3)
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        for xi, wi in zip(x, w, strict=True):
            total += 0.5 * (b - a) * wi * flow.mean_velocity(0.5 * (b - a) * xi + 0.5 * (a + b), p)
    return total


SITE = SiteTable(np.array([0.0, 100.0, 250.0]), np.array([0.0, 30.0, 80.0]),
                 np.array([[1.0, 1.4, 1.6], [0.5, 0.9, 1.2], [-0.2, 0.1, 0.3]]) ** 2,
                 np.array([[10.0, 12.0, 14.0], [20.0, 25.0, 30.0], [180.0, 185.0, 190.0]]))

ADVECTED = {
    "steady sheared": dict(speed=1.4, direction_deg=20.0, shear_exponent=0.12),
    "tide keeping its sign": dict(speed=1.2, amplitude=0.6, period_s=500.0, phase_deg=40.0, direction_deg=70.0),
    "tide through slack, own ebb direction": dict(speed=0.4, amplitude=1.3, period_s=400.0, phase_deg=-30.0,
                                                  direction_deg=10.0, ebb_direction_deg=230.0, shear_exponent=0.1),
    "site table": dict(site=SITE, water_depth_m=80.0),
    "site table from a later record time": dict(site=SITE, site_start_s=130.0, water_depth_m=80.0),
}


@pytest.mark.parametrize("case", list(ADVECTED))
def test_advection_is_the_time_integral_of_the_mean_flow(case):
    """The closed forms of the water's displacement (tide through its zero crossings, site table
    segments and the held ends) against quadrature of the mean velocity."""
    flow = TidalFlow(turbulence_intensity=0.05, turbulence_height_m=44.0, seed=1, **ADVECTED[case])
    kinks = SITE.time_s - flow.site_start_s if flow.site is not None else ()
    for t in (37.0, 333.3, 1234.5):
        want = advection_by_quadrature(flow, t, at_height(44.0), kinks=kinks)   # to about 5e-9 at kinks (slack water)
        np.testing.assert_allclose(flow.advection_m(t), want, rtol=0, atol=2e-8 * np.linalg.norm(want))


def test_frozen_field_through_a_changing_tide():
    """The unit field moves with the water at the convection height through a tide whose speed
    changes: what passes p at t1 passes p + X_c(t2) - X_c(t1) at t2, scaled by the intensity's
    share of the mean speed there."""
    flow = TidalFlow(speed=1.2, amplitude=0.6, period_s=600.0, direction_deg=70.0, shear_exponent=1 / 7,
                     turbulence_intensity=0.1, turbulence_time_s=8.0, seed=9, water_depth_m=100.0)
    p1 = np.array([30.0, -40.0, -60.0])
    centre = at_height(flow.turbulence_height_m)
    for t1, t2 in ((10.0, 90.0), (100.0, 250.0), (260.0, 400.0)):
        p2 = p1 + flow.advection_m(t2) - flow.advection_m(t1)
        g1 = turbulent_part(flow, t1, p1) / np.linalg.norm(flow.mean_velocity(t1, centre))
        g2 = turbulent_part(flow, t2, p2) / np.linalg.norm(flow.mean_velocity(t2, centre))
        np.testing.assert_allclose(g2, g1, rtol=0, atol=1e-11)
        assert np.linalg.norm(g1) > 1e-3


DIVERGENCE_FLOWS = {
    "steady, sheared": dict(speed=1.7, direction_deg=250.0, shear_exponent=1 / 7, turbulence_intensity=0.1,
                            turbulence_time_s=8.0, seed=21, water_depth_m=100.0),
    "tide through slack, own ebb direction": dict(speed=0.3, amplitude=1.4, period_s=900.0, direction_deg=80.0,
                                                  ebb_direction_deg=275.0, shear_exponent=0.1,
                                                  turbulence_intensity=0.1, turbulence_length_m=9.0, seed=22,
                                                  water_depth_m=100.0),
    "site table": dict(site=SITE, turbulence_intensity=0.1, turbulence_length_m=20.0, seed=2, water_depth_m=80.0),
}


@pytest.mark.parametrize("case", list(DIVERGENCE_FLOWS))
def test_turbulence_is_divergence_free(case):
    """Central differences of ``u'`` at 300 points and times: the rms of ``div u'`` is below 2 % of
    the rms of the terms that sum to it, ``d u'_i / d x_i`` (each mode's amplitude is normal to its
    wave vector after the anisotropy; applied to the amplitudes alone, the anisotropy leaves
    divergences of 0.2-0.4 of the gradients)."""
    flow = TidalFlow(**DIVERGENCE_FLOWS[case])
    rng = np.random.default_rng(8)
    divergence, terms = [], []
    for _ in range(300):
        p = np.array([rng.uniform(-150.0, 150.0), rng.uniform(-150.0, 150.0), -rng.uniform(10.0, 70.0)])
        diagonal = np.diag(central_gradient(flow, rng.uniform(0.0, 1200.0), p))
        divergence.append(diagonal.sum())
        terms.extend(diagonal)
    assert math.sqrt(np.mean(np.square(terms))) > 1e-3             # the field has gradients to see
    assert math.sqrt(np.mean(np.square(divergence))) < 0.02 * math.sqrt(np.mean(np.square(terms)))


@njit
def _sincos_of(theta):
    out = np.empty((2, theta.size))
    for i in range(theta.size):
        out[0, i], out[1, i] = _sincos(theta[i])
    return out


@pytest.mark.parametrize("span", [math.pi, 1e4])
def test_the_modes_sincos_is_accurate_to_its_stated_bound(span):
    """The modes' sine and cosine against extended-precision ones: under 1e-14 over [-pi, pi],
    and beyond it within the reduction's rounding, ``|theta|`` times 1.2e-16 (there ``theta``
    itself is rounded by as much; 2.5e-16 allowed)."""
    theta = np.concatenate([np.linspace(-span, span, 400_001), [-math.pi, -0.5 * math.pi, 0.0, 0.5 * math.pi]])
    reference = theta.astype(np.longdouble)
    got = _sincos_of(theta)
    bound = 1e-14 + 2.5e-16 * np.abs(theta)
    assert np.all(np.abs(got[0] - np.cos(reference)) < bound)
    assert np.all(np.abs(got[1] - np.sin(reference)) < bound)


def pooled_correlation(separation_m, length_m, seeds=range(12), pairs=1500):
    """Correlation of the longitudinal component between points ``separation_m`` apart (random
    directions), pooled over seeds: the ensemble statistic."""
    a_all, b_all = [], []
    for seed in seeds:
        flow = TidalFlow(speed=1.5, turbulence_intensity=0.1, turbulence_length_m=length_m, seed=seed,
                         water_depth_m=1000.0)
        rng = np.random.default_rng(100 + seed)
        for _ in range(pairs):
            p = rng.uniform(-5000.0, 5000.0, 3)
            p[2] = -500.0 + rng.uniform(-100.0, 100.0)
            d = rng.normal(size=3)
            q = p + separation_m * d / np.linalg.norm(d)
            a_all.append(flow.velocity(0.0, p)[0] - 1.5)
            b_all.append(flow.velocity(0.0, q)[0] - 1.5)
    return float(np.corrcoef(a_all, b_all)[0, 1])


def test_points_several_integral_lengths_apart_are_uncorrelated():
    length = 12.0
    assert pooled_correlation(0.05 * length, length) > 0.95       # the test can see correlation
    assert abs(pooled_correlation(5.0 * length, length)) < 0.05


def von_karman_integral(power):
    """``int_0^inf y^power E(y) dy`` by quadrature to ``y = 1e6`` and the tail beyond."""
    y = np.geomspace(1e-7, 1e6, 400001)
    tail_power = power - 5.0 / 3.0 + 1.0
    return np.trapezoid(y**power * energy_spectrum_shape(y), y) - 1e6**tail_power / tail_power


def band_by_quadrature(length_m, cutoff_m):
    """The kept band of von Karman's spectrum by this test's own quadrature: ``k_e L`` of the full
    spectrum, the band ``[0.1 k_e, 2 pi / cutoff]``'s share of the variance and the longitudinal
    integral length ``(3 pi / 4) int E / k / int E`` of a field made of it. Beyond ``y = 1e6``
    the integrals are the tail's, ``E ~ y^(-5/3)``."""
    ke_l = 0.75 * math.pi * von_karman_integral(-1) / von_karman_integral(0)
    k_e = ke_l / length_m
    k = np.geomspace(0.1 * k_e, 2.0 * math.pi / cutoff_m, 200001)
    e_band = energy_spectrum_shape(k / k_e)
    fraction = np.trapezoid(e_band, k) / (k_e * von_karman_integral(0))
    return ke_l, fraction, 0.75 * math.pi * np.trapezoid(e_band / k, k) / np.trapezoid(e_band, k)


def test_the_kept_band_is_von_karmans_cut_at_the_cutoff():
    """``k_e L`` is von Karman's 0.7468 (the closed form against quadrature of ``E(k)``), and the
    band's share of the variance and its integral length are the quadrature's; the shorter the
    integral length against the cutoff, the less of von Karman's variance the band holds."""
    assert KE_TIMES_L == pytest.approx(0.7468, abs=1e-4)
    fractions = []
    for length, cutoff in ((5.0, 12.0), (16.0, 12.0), (50.0, 12.0), (12.0, 0.5)):
        ke_l, fraction, band_length = band_by_quadrature(length, cutoff)
        assert KE_TIMES_L == pytest.approx(ke_l, rel=1e-6)
        band = kept_band(length, cutoff)
        assert band["variance_fraction"] == pytest.approx(fraction, rel=1e-4)
        assert band["integral_length_m"] == pytest.approx(band_length, rel=1e-4)
        fractions.append(fraction)
    assert fractions[0] < fractions[1] < fractions[2] < fractions[3]


@pytest.mark.parametrize(("length", "cutoff"), [(12.0, 0.5), (16.0, 12.0)])
def test_integral_length_of_the_ensemble_is_the_kept_bands(length, cutoff):
    """The longitudinal correlation along the flow, averaged over seeds and integrated over 20
    integral lengths (each mode's ``int cos(k_x r) dr = sin(k_x R) / k_x``), is the kept band's
    integral length: within 5 % of the one asked for when the cutoff is a twentieth of it, longer
    when the cutoff removes more of the short eddies."""
    reach = 20.0 * length
    estimates = []
    for seed in range(1000):
        m = TidalFlow(speed=1.5, turbulence_intensity=0.1, turbulence_length_m=length, turbulence_cutoff_m=cutoff,
                      seed=seed).modes
        kx, ax = m[0], m[4]                              # the flow runs north
        estimates.append(np.sum(0.5 * ax**2 * np.sin(kx * reach) / kx) / np.sum(0.5 * ax**2))
    want = band_by_quadrature(length, cutoff)[2]
    if cutoff <= 0.05 * length:
        assert want == pytest.approx(length, rel=0.05)
    else:
        assert want > 1.2 * length
    assert np.mean(estimates) == pytest.approx(want, rel=0.1)


def test_longitudinal_spectrum_is_von_karmans_over_the_band():
    """The modes' 1-D spectrum along the flow, pooled over 400 seeds (each mode's ``b_x^2 / 2`` at
    its ``|k_x|``), against von Karman's ``E11(k1) = int E(k) / k (1 - k1^2 / k^2) dk`` over the
    kept band, divided by the band's share of von Karman's variance (the intensity asked is the
    band's), in six bins from k1 L = 0.05 to the cutoff: within 8 % in each."""
    length, cutoff = 16.0, 12.0
    ke_l, fraction, _ = band_by_quadrature(length, cutoff)
    k_e, k_high = ke_l / length, 2.0 * math.pi / cutoff
    k = np.geomspace(0.1 * k_e, k_high, 20001)
    e = energy_spectrum_shape(k / k_e)
    full = 2.0 / 3.0 * k_e * von_karman_integral(0)                 # von Karman's u'^2: 2/3 of int E
    k1 = np.geomspace(1e-4 * k_e, k_high, 4001)
    e11 = np.array([np.trapezoid(np.where(k >= q, e / k * (1.0 - (q / k) ** 2), 0.0), k) for q in k1]) / full
    edges = np.geomspace(0.05 / length, k_high, 7)
    cumulative = np.concatenate([[0.0], np.cumsum(0.5 * (e11[1:] + e11[:-1]) * np.diff(k1))])
    want = np.diff(np.interp(edges, k1, cumulative)) / fraction
    seeds = 400
    pooled = np.zeros(len(edges) - 1)
    for seed in range(seeds):
        m = TidalFlow(speed=1.5, turbulence_intensity=0.1, turbulence_length_m=length, turbulence_cutoff_m=cutoff,
                      seed=seed).modes
        pooled += np.histogram(np.abs(m[0]), edges, weights=0.5 * m[4] ** 2)[0] / seeds
    assert want.sum() > 0.9                                          # the bins hold most of the band
    np.testing.assert_allclose(pooled, want, rtol=0.08)


def test_turbulence_is_reproducible_from_its_seed():
    a = TidalFlow(speed=1.5, turbulence_intensity=0.1, seed=11)
    b = TidalFlow(speed=1.5, turbulence_intensity=0.1, seed=11)
    c = TidalFlow(speed=1.5, turbulence_intensity=0.1, seed=12)
    p = np.array([12.0, -7.0, -40.0])
    late_first = b.velocity(2500.3, p)
    np.testing.assert_array_equal(a.velocity(2500.3, p), late_first)
    np.testing.assert_array_equal(a.velocity(10.0, p), b.velocity(10.0, p))
    np.testing.assert_array_equal(a.modes, b.modes)
    assert a.modes.shape == (7, N_MODES)
    assert not np.allclose(a.velocity(10.0, p), c.velocity(10.0, p))


RATE_FLOWS = {
    "site table": dict(site=SITE, turbulence_intensity=0.08, seed=2, water_depth_m=80.0),
    "tide, shear, turbulence": dict(speed=1.2, amplitude=0.8, period_s=700.0, phase_deg=20.0, direction_deg=70.0,
                                    shear_exponent=0.15, turbulence_intensity=0.1, turbulence_time_s=6.0, seed=5,
                                    water_depth_m=90.0),
    "ebb phase, laminar": dict(speed=0.4, amplitude=1.2, period_s=600.0, direction_deg=20.0,
                               ebb_direction_deg=215.0, shear_exponent=0.1, water_depth_m=90.0),
    "ebb phase, turbulent": dict(speed=0.4, amplitude=1.2, period_s=600.0, direction_deg=20.0,
                                 ebb_direction_deg=215.0, shear_exponent=0.1, turbulence_intensity=0.1,
                                 turbulence_time_s=6.0, seed=3, water_depth_m=90.0),
}
# (t, p): for the ebb cases all in the ebb phase, where 0.4 + 1.2 sin(2 pi t / 600) < 0
RATE_POINTS = ((400.0, (15.0, -8.0, -22.1)), (450.4, (-30.0, 44.0, -55.5)), (520.9, (60.0, 5.0, -61.7)))


@pytest.mark.parametrize("case", list(RATE_FLOWS))
def test_analytic_rates_match_finite_differences(case):
    """The rate along a path, ``dv/dt + (p_dot . grad) v``, against central differences in time
    (``p_dot = 0``) and along each axis (unit ``p_dot``, minus the time part)."""
    flow = TidalFlow(**RATE_FLOWS[case])
    arrays = flow.arrays()
    scratch = np.empty(SCRATCH_SIZE)
    eps = 1e-5

    def v(t, p):
        return np.array(flow_eval_t(t, p[0], p[1], p[2], 0.0, 0.0, 0.0, *arrays, scratch)[:3])

    for t, p in RATE_POINTS:
        p = np.array(p)
        if case.startswith("ebb"):
            assert 0.4 + 1.2 * math.sin(2.0 * math.pi * t / 600.0) < -0.3
        d_t = (v(t + eps, p) - v(t - eps, p)) / (2 * eps)
        scale = np.abs(d_t).max() + 1e-3
        np.testing.assert_allclose(flow.rate(t, p, np.zeros(3)), d_t, rtol=1e-6, atol=1e-6 * scale)
        for axis in range(3):
            e = np.zeros(3)
            e[axis] = 1.0
            d_x = (v(t, p + eps * e) - v(t, p - eps * e)) / (2 * eps)
            np.testing.assert_allclose(flow.rate(t, p, e) - flow.rate(t, p, np.zeros(3)), d_x, rtol=1e-6,
                                       atol=1e-6 * (np.abs(d_x).max() + 1e-3))
        path = np.array([8.0, -5.0, 1.5])
        d_path = (v(t + eps, p + eps * path) - v(t - eps, p - eps * path)) / (2 * eps)
        np.testing.assert_allclose(flow.rate(t, p, path), d_path, rtol=1e-6, atol=1e-6 * np.abs(d_path).max())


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


def test_a_site_record_read_from_its_start_time():
    """Episode time t reads the record at site_start_s + t (bilinear, checked with np.interp on the
    table itself), and before and beyond the record the flow holds its first and last values."""
    flow = TidalFlow(site=SITE, site_start_s=130.0, water_depth_m=80.0)
    rad = np.radians(SITE.direction_deg)
    north, east = SITE.speed_m_s * np.cos(rad), SITE.speed_m_s * np.sin(rad)

    def bilinear(comp, t_rec, h):
        by_height = [np.interp(t_rec, SITE.time_s, comp[:, j]) for j in range(SITE.height_m.size)]
        return np.interp(h, SITE.height_m, by_height)

    for t, h in ((0.0, 44.0), (50.0, 10.0), (119.0, 70.0), (200.0, 5.0)):
        want = [bilinear(north, 130.0 + t, h), bilinear(east, 130.0 + t, h), 0.0]
        np.testing.assert_allclose(flow.mean_velocity(t, at_height(h)), want, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match=r"flow.site_start_s: 300.0 is outside the allowed range \[0.0, 250.0\]"):
        TidalFlow(site=SITE, site_start_s=300.0, water_depth_m=80.0)
    with pytest.raises(ValueError, match="flow.site_start_s: a record time needs a site table"):
        TidalFlow(site_start_s=10.0)


def test_a_padded_site_table_is_the_same_flow():
    """Tables of several sites stack padded to a common size (the env's vector of kites): the
    padded table gives the same velocity, rates and displacement, inside the record and beyond it."""
    flow = TidalFlow(site=SITE, site_start_s=40.0, turbulence_intensity=0.1, seed=3, water_depth_m=80.0)
    row, modes, *site = flow.arrays()
    padded = SITE.kernel_arrays(SITE.time_s.size + 3, SITE.height_m.size + 2)
    scratch = np.empty(SCRATCH_SIZE)
    for t in (0.0, 55.5, 180.0, 400.0):              # the record ends at 250 s, t = 210 s
        for h in (2.0, 44.0, 79.0):
            args = (t, 3.0, -1.0, -h, 0.4, -0.2, 0.3, row, modes)
            np.testing.assert_allclose(flow_eval_t(*args, *padded, scratch), flow_eval_t(*args, *site, scratch),
                                       rtol=1e-13, atol=1e-13)


def test_flow_validation_names_the_field():
    with pytest.raises(ValueError, match=r"flow.turbulence_intensity: 0.9 is outside the allowed range \[0.0, 0.5\]"):
        TidalFlow(turbulence_intensity=0.9)
    with pytest.raises(ValueError, match="flow.speed: must be finite"):
        TidalFlow(speed=float("nan"))
    with pytest.raises(ValueError, match=r"flow.turbulence_length_m: 0.01 is outside the allowed range"):
        TidalFlow(turbulence_intensity=0.1, turbulence_length_m=0.01)
    # the shortest integral length for a 12 m cutoff: 0.7468 x 12 m / (2 pi) = 1.426 m
    with pytest.raises(ValueError, match=r"flow.turbulence_length_m: 1.0 is outside the allowed range "
                                         r"\[1.426, 10000.0\] for flow.turbulence_cutoff_m = 12.0"):
        TidalFlow(turbulence_intensity=0.1, turbulence_length_m=1.0)
    # slack water's default length, the time scale times no speed, is held at that shortest
    assert TidalFlow(speed=0.0, turbulence_intensity=0.1).turbulence_length_m == pytest.approx(1.4263, abs=1e-4)
    with pytest.raises(ValueError, match=r"flow.turbulence_cutoff_m: 0.0 is outside the allowed range \[0.1, 1000.0\]"):
        TidalFlow(turbulence_intensity=0.1, turbulence_cutoff_m=0.0)
    with pytest.raises(ValueError, match=r"flow.turbulence_height_m: 120.0 is outside the allowed range "
                                         r"\[0.5, 100.0\]"):
        TidalFlow(turbulence_intensity=0.1, turbulence_height_m=120.0)
    with pytest.raises(ValueError, match="flow: .*unexpected keyword argument 'sped'"):
        TidalFlow.from_config({"sped": 1.0})
    with pytest.raises(ValueError, match="site.time_s: must be a strictly increasing"):
        SiteTable(np.array([0.0, 0.0]), np.array([0.0, 1.0]), np.ones((2, 2)), np.zeros((2, 2)))


REFERENCE_FLOWS = {
    "steady, sheared, turbulent": dict(speed=1.7, direction_deg=250.0, shear_exponent=1 / 7,
                                       turbulence_intensity=0.09, turbulence_time_s=7.0, seed=21),
    "tide through slack, own ebb direction, turbulent": dict(speed=0.3, amplitude=1.4, period_s=900.0,
                                                             phase_deg=50.0, direction_deg=80.0,
                                                             ebb_direction_deg=275.0, shear_exponent=0.1,
                                                             turbulence_intensity=0.1, turbulence_length_m=9.0,
                                                             seed=22),
}


@pytest.mark.parametrize("case", list(REFERENCE_FLOWS))
def test_flow_matches_the_reference_formulas(case):
    """The compiled flow against the test's reference written from :doc:`/physics/flow` (tide, shear, the
    modes' sum advected by a displacement integrated by quadrature)."""
    from tests.reference_model import ReferenceFlow

    flow = TidalFlow(water_depth_m=100.0, **REFERENCE_FLOWS[case])
    ref = ReferenceFlow(flow, panels=20000)
    rng = np.random.default_rng(5)
    for _ in range(12):
        t = rng.uniform(0.0, 1200.0)
        p = np.array([rng.uniform(-150, 150), rng.uniform(-150, 150), -rng.uniform(2.0, 99.0)])
        want = ref.velocity(t, p)
        sigma = flow.turbulence_intensity * np.linalg.norm(ref.mean(t, p))
        np.testing.assert_allclose(flow.velocity(t, p), want, rtol=0, atol=1e-10 + 2e-8 * sigma)

"""Model mismatch: design overrides and the hard suite's scale factors reach the physics."""

import math

import numpy as np
import pytest

from kite_env import KitePlant, TidalFlow, load_design
from kite_env.design.kite_design import scaled_overrides
from kite_env.envs.tidal_kite_env import TidalKiteEnv
from kite_env.evaluation.benchmark import load_suite, scenario_env_kwargs
from kite_env.frames import rotation_matrix


def sample_conditions(rng, n=40):
    return (np.radians(rng.uniform(-4, 16, n)), np.radians(rng.uniform(-10, 10, n)), rng.uniform(6, 20, n),
            rng.uniform(-0.2, 0.2, n), np.radians(rng.uniform(-20, 20, n)))


@pytest.mark.parametrize("name", ["deep_green", "ncsu_fullscale"])
def test_rudder_area_scales_each_coefficients_rudder_increment(name, rng):
    """A rudder of 0.75 of the area: C(x, d) = C0(x, 0) + 0.75 (C0(x, d) - C0(x, 0)) for every
    coefficient, and at zero rudder the kite is unchanged; scaling back restores the surface."""
    base = load_design(name)
    small = base.replace(rudder={"area_m2": 0.75 * base.rudder.area_m2})
    a, b, v, r, d = sample_conditions(rng)
    zero = base.hydro.coefficients(a, b, v, r, 0.0 * d)
    full = base.hydro.coefficients(a, b, v, r, d)
    np.testing.assert_allclose(small.hydro.coefficients(a, b, v, r, d), zero + 0.75 * (full - zero), atol=1e-12)
    np.testing.assert_allclose(small.hydro.coefficients(a, b, v, r, 0.0 * d), zero, atol=1e-12)
    assert np.max(np.abs(full - zero)[:, 5]) > 1e-3          # the yaw increment is not trivially zero
    back = small.replace(rudder={"area_m2": base.rudder.area_m2})
    np.testing.assert_allclose(back.hydro.coefficients(a, b, v, r, d), full, atol=1e-12)


def test_rudder_area_reaches_the_plants_yaw_moment():
    """The plant's hydrodynamic yaw moment from a deflection (over that at zero rudder) is 0.75 times
    as large with 0.75 of the rudder area, at the same state."""
    flow = TidalFlow(speed=1.6, water_depth_m=100.0)
    base = load_design("deep_green")
    plants = [KitePlant(base, flow), KitePlant(base.replace(rudder={"area_m2": 0.75 * base.rudder.area_m2}), flow)]
    x = plants[0].initial_state(50.0)
    x[0] = 12.0
    increments = []
    for plant in plants:
        m = [plant.loads(0.0, x, rudder)["hydro"]["moment_nm"] for rudder in (0.0, math.radians(12.0))]
        increments.append(m[1] - m[0])
    assert abs(increments[0][2]) > 1e3
    np.testing.assert_allclose(increments[1], 0.75 * increments[0], rtol=1e-9, atol=1e-6)


def test_a_rudder_without_area_cannot_be_scaled():
    base = load_design("deep_green")
    no_area = base.replace(rudder={"area_m2": 0.0})
    with pytest.raises(ValueError, match="rudder.area_m2: deep_green's rudder has no area"):
        no_area.replace(rudder={"area_m2": 0.5})


@pytest.mark.parametrize("factor", [0.9, 1.1])
def test_tether_length_is_the_same_cable_longer_or_shorter(factor):
    """EA is kept and so is the damping ratio; the plant's tension at a stretch eps at rest is EA eps."""
    base = load_design("deep_green")
    ea = base.tether.stiffness_n_per_m * base.tether.length_m
    d = base.replace(tether={"length_m": factor * base.tether.length_m})
    assert d.tether.stiffness_n_per_m * d.tether.length_m == pytest.approx(ea, rel=1e-12)
    assert d.tether.damping_n_s_per_m / math.sqrt(d.tether.stiffness_n_per_m) == pytest.approx(
        base.tether.damping_n_s_per_m / math.sqrt(base.tether.stiffness_n_per_m), rel=1e-12)
    assert d.sphere_radius_m == pytest.approx(base.sphere_radius_m + (factor - 1) * base.tether.length_m)
    eps = 1e-3
    x = np.zeros(13)
    x[9] = 1.0
    x[3:6] = np.array([0.6, 0.0, -0.8]) * d.tether.length_m * (1 + eps) - rotation_matrix(x[9:13]) @ \
        d.tether.attachment_m
    tension = KitePlant(d, TidalFlow(speed=0.0, water_depth_m=300.0)).loads(0.0, x, 0.0)["tension_n"]
    assert tension == pytest.approx(ea * eps, rel=1e-9)
    stiff = base.replace(tether={"length_m": factor * base.tether.length_m, "stiffness_n_per_m": 1.0e6})
    assert stiff.tether.stiffness_n_per_m == 1.0e6                       # given with it: taken as given


def test_mass_and_inertia_factors_reach_the_plant():
    base = load_design("ncsu_fullscale")
    d = base.replace(**scaled_overrides(base, {"mass_kg": 1.15, "inertia_kg_m2": 1.15}))
    assert d.mass_kg == pytest.approx(1.15 * base.mass_kg)
    np.testing.assert_allclose(d.inertia_kg_m2, 1.15 * base.inertia_kg_m2)
    x = np.zeros(13)
    x[9] = 1.0
    x[5] = -50.0
    gravity = KitePlant(d, TidalFlow(speed=0.0, water_depth_m=200.0)).loads(0.0, x, 0.0)["gravity"]["force_n"]
    np.testing.assert_allclose(gravity, [0.0, 0.0, 1.15 * base.mass_kg * base.gravity_m_s2], rtol=1e-12)


def test_scale_factors_name_fields_and_ranges():
    base = load_design("deep_green")
    out = scaled_overrides(base, {"rudder.area_m2": 0.75, "tether.length_m": 1.1, "mass_kg": 0.85})
    assert out == {"rudder": {"area_m2": 0.75 * base.rudder.area_m2},
                   "tether": {"length_m": 1.1 * base.tether.length_m}, "mass_kg": 0.85 * base.mass_kg}
    for bad, match in (({"mass": 1.1}, "'mass' is not a field of the design"),
                       ({"rudder.area": 1.1}, "'rudder.area' is not a field"),
                       ({"mass_kg": 0.0}, r"design_scale.mass_kg: .*\(0"),
                       ({"symmetric": 2.0}, "'symmetric' is not a number"),
                       ({"name": 2.0}, "'name' is not a number")):
        with pytest.raises(ValueError, match=match):
            scaled_overrides(base, bad)


def test_hard_suite_mismatch_scenarios_fly_the_scaled_kite():
    """Every scenario with design_scale gives the env a design whose scaled fields are the factor
    times the nominal's, and the env flies it differently from the nominal kite."""
    scaled = [sc for sc in load_suite("hard") if sc.get("design_scale")]
    kinds = {k for sc in scaled for k in sc["design_scale"]}
    assert {"mass_kg", "inertia_kg_m2", "rudder.area_m2", "tether.length_m"} <= kinds
    factors = {f for sc in scaled for f in sc["design_scale"].values()}
    assert {0.85, 1.15, 0.75, 0.9, 1.1} <= factors
    for sc in scaled:
        nominal = load_design(sc["design"])
        env = TidalKiteEnv(**scenario_env_kwargs(sc))
        for key, f in sc["design_scale"].items():
            spec, _, field = key.rpartition(".")
            got = getattr(getattr(env.design, spec) if spec else env.design, field)
            want = getattr(getattr(nominal, spec) if spec else nominal, field)
            np.testing.assert_allclose(got, f * np.asarray(want), rtol=1e-12, err_msg=sc["name"])
    sc = next(s for s in scaled if "rudder.area_m2" in s["design_scale"])
    plain = {k: v for k, v in sc.items() if k != "design_scale"}
    paths = []
    for scenario in (sc, plain):
        env = TidalKiteEnv(**{**scenario_env_kwargs(scenario), "episode_length_s": 5.0})
        env.reset(seed=0, options={"flow": scenario["flow"], "start_depth_m": scenario["depth"]})
        for _ in range(30):
            obs, *_ = env.step(np.array([0.8], dtype=np.float32))
        paths.append(obs[8:12])                               # sideslip and body rates after 3 s of rudder
    assert np.max(np.abs(paths[0] - paths[1])) > 1e-3

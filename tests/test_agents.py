"""Controllers behind SB3's interface, and the benchmark harness's metrics."""

import inspect
import itertools
import math

import numpy as np
import pytest

from agents import ConstantRudder, FigureEightController, RandomAgent, make_agent
from kite_env import TidalKiteVectorEnv, load_design
from kite_env.benchmark import (
    aggregate,
    count_cycles,
    episode_metrics,
    load_suite,
    path_error_deg,
    run_episode,
    run_suite,
)
from kite_env.hydro import CoefficientTable, fit_response_surface
from kite_env.path import FigureEight, lemniscate_t
from kite_env.trim import glide_figures, loyd_power_w


def booth_course(path, cycles, n_per_cycle=1000):
    s = np.linspace(0.0, 2 * np.pi * cycles, int(n_per_cycle * cycles))
    pts = np.array([lemniscate_t(x, *path.params) for x in s])
    return pts, np.arctan2(pts[:, 2] * np.cos(pts[:, 1]), pts[:, 3])


@pytest.mark.parametrize("cycles, expected", [(0.5, 0), (1.0, 1), (2.5, 2), (3.0, 3), (3.5, 3), (6.25, 6)])
def test_cycles_of_a_figure_eight(cycles, expected):
    _, course = booth_course(FigureEight(0.0, 25.0, 60.0, 24.0), cycles)
    assert count_cycles(course) == expected
    assert count_cycles(-course[::-1]) == expected           # flown the other way round


def test_a_circle_and_wiggles_are_not_cycles():
    t = np.linspace(0.0, 300.0, 3000)
    assert count_cycles(0.6 * t) == 0                          # a steady circle
    assert count_cycles(np.radians(40.0) * np.sin(0.5 * t)) == 0   # weaving, +-40 deg


def test_path_error_of_points_on_and_off_the_path():
    path = FigureEight(0.0, 25.0, 60.0, 24.0)
    pts = path.points(97)
    assert np.max(path_error_deg(pts[:, 0], pts[:, 1], path)) < 0.05
    # the crossing at the centre, moved straight up by 3 deg: the nearest path point is ~3 deg away
    # along the normal of the legs; above the top of the lobes, the distance to the lobe top
    top = pts[np.argmax(pts[:, 1])]
    e = path_error_deg(np.array([top[0]]), np.array([top[1] + math.radians(3.0)]), path)
    assert e[0] == pytest.approx(3.0, abs=0.05)


def test_loyd_power_of_an_analytic_polar():
    """CL = 2 pi alpha, CD = CD0 + K CL^2: CL^3/CD^2 is largest at CL* = sqrt(3 CD0 / K), where it
    is CL*^3 / (4 CD0)^2; Loyd's power 2/27 rho S V^3 times that."""
    base = load_design("deep_green", tether={"lumped_drag": False})
    cd0, k = 0.02, 0.04
    a = np.radians(np.linspace(-6, 18, 9))
    rows = np.array(list(itertools.product(a, np.radians([-8, 0, 8]), [5.0, 15.0], [-0.3, 0, 0.3],
                                           np.radians([-10, 0, 10]))))
    rows[:, 3] *= 2 * rows[:, 2] / base.reference_span_m
    cl = 2 * np.pi * rows[:, 0]
    out = np.column_stack([cd0 + k * cl**2, cl, np.zeros((len(rows), 4))])
    surface = fit_response_surface(CoefficientTable(rows, out), base.reference_span_m, symmetric=True)
    design = base.replace(hydro=surface)
    g = glide_figures(design, n=20001)
    cl_star = math.sqrt(3 * cd0 / k)
    assert g["loyd_cl"] == pytest.approx(cl_star, rel=1e-3)
    assert g["loyd_factor"] == pytest.approx(cl_star**3 / (4 * cd0) ** 2, rel=1e-6)
    assert g["best_ld"] == pytest.approx(1 / (2 * math.sqrt(cd0 * k)), rel=1e-6)
    rho, s = design.water_density_kg_m3, design.reference_area_m2
    assert loyd_power_w(design, 2.0, g) == pytest.approx(2 / 27 * rho * s * 8.0 * g["loyd_factor"], rel=1e-12)


def test_episode_metrics_of_a_hand_made_record():
    design = load_design("deep_green")
    path = FigureEight(0.0, 25.0, 60.0, 24.0)
    pts, course = booth_course(path, 3.5, n_per_cycle=400)
    n = len(course)
    rec = {
        "t_s": 0.1 * np.arange(n),
        "azimuth": pts[:, 0],
        "elevation": pts[:, 1],
        "course": course,
        "power_w": np.full(n, 2.0e5),
        "tension_n": np.linspace(1e5, 1.1e6, n),
        "rudder_rad": 0.2 * np.sin(np.arange(n)),
        "depth_m": np.linspace(30.0, 70.0, n),
        "flow_speed_m_s": np.full(n, 1.5),
        "reward": np.full(n, 0.4),
        "envelope": (np.arange(n) % 10 == 0).astype(float),
    }
    m = episode_metrics(rec, design, path, 0.1, 100.0, False, True, "")
    assert m["mean_power_w"] == pytest.approx(2.0e5)
    assert m["energy_kwh"] == pytest.approx(2.0e5 * 0.1 * (n - 1) / 3.6e6)
    assert m["loyd_power_w"] == pytest.approx(float(loyd_power_w(design, 1.5)))
    assert m["loyd_efficiency"] == pytest.approx(2.0e5 / m["loyd_power_w"])
    assert m["cycles"] == 3
    assert m["path_error_rms_deg"] < 0.05
    assert m["peak_tension_n"] == pytest.approx(1.1e6)
    assert m["rudder_travel_rad"] == pytest.approx(np.sum(np.abs(np.diff(rec["rudder_rad"]))))
    assert m["envelope_exceeded_fraction"] == pytest.approx(np.mean(rec["envelope"][1:]))
    assert (m["min_depth_m"], m["max_depth_m"]) == (30.0, 70.0)
    agg = aggregate([m, {**m, "terminated": True, "termination_reason": "seabed", "cycles": 1}])
    assert agg["termination_rate"] == 0.5 and agg["termination_reasons"] == {"seabed": 1} and agg["min_cycles"] == 1


def test_predict_follows_sb3_signature_and_batch_shapes():
    from stable_baselines3.common.base_class import BaseAlgorithm

    want = list(inspect.signature(BaseAlgorithm.predict).parameters)[1:]
    for agent in (FigureEightController("deep_green"), ConstantRudder(0.3), RandomAgent(1)):
        assert list(inspect.signature(agent.predict).parameters) == want
    vec = TidalKiteVectorEnv(num_envs=4)
    obs, _ = vec.reset(seed=0)
    ctl = FigureEightController("deep_green")
    action, state = ctl.predict(obs[0])
    assert action.shape == (1,) and action.dtype == np.float32 and state.shape == (1, ctl.memory_size)
    batch, state = ctl.predict(obs, episode_start=np.ones(4, dtype=bool))
    assert batch.shape == (4, 1) and state.shape == (4, ctl.memory_size)
    for i in range(4):
        single, _ = ctl.predict(obs[i], episode_start=np.array([True]))
        assert single[0] == batch[i, 0]
    # memory carries over through state and is cleared by episode_start
    for _ in range(30):
        batch, state = ctl.predict(obs, state)
        obs, *_ = vec.step(batch)
    fresh, _ = ctl.predict(obs, state, episode_start=np.ones(4, dtype=bool))
    again, _ = ctl.predict(obs, None)
    np.testing.assert_array_equal(fresh, again)


def test_make_agent_and_bad_names():
    assert isinstance(make_agent("baseline", design="ncsu_fullscale"), FigureEightController)
    assert make_agent("constant", command=0.2).predict(np.zeros(18))[0][0] == pytest.approx(0.2)
    with pytest.raises(ValueError, match="agent: 'pilot' is not one of"):
        make_agent("pilot")
    with pytest.raises(ValueError, match="baseline.guidance: 'magic'"):
        FigureEightController("deep_green", {"guidance": "magic"})
    with pytest.raises(ValueError, match="baseline: unknown key 'gain'"):
        FigureEightController("deep_green", {"gain": 2})


def test_baseline_completes_the_quick_suite():
    results = run_suite(lambda design: make_agent("baseline", design=design), "quick")
    for r in results:
        assert not r["terminated"], r
        assert r["cycles"] >= 3, r
        assert r["peak_tension_n"] < r["breaking_load_n"]
        assert r["loyd_efficiency"] > 0.15
    assert len(results) == len(load_suite("quick"))


def test_constant_rudder_loses_to_the_baseline():
    sc = load_suite("quick")[0]
    base = run_episode(make_agent("baseline", design=sc["design"]), sc)
    const = run_episode(ConstantRudder(0.5), sc)
    assert const["cycles"] == 0
    assert base["mean_power_w"] > const["mean_power_w"] or const["terminated"]

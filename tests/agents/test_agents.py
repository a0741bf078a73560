"""Controllers behind SB3's interface, and the benchmark harness's metrics."""

import inspect
import itertools
import math

import numpy as np
import pytest

from agents import ConstantRudder, FigureEightController, RandomAgent, make_agent
from kite_env import TidalKiteVectorEnv, load_design
from kite_env.design.trim import glide_figures, loyd_power_w
from kite_env.envs.figure_eight import FigureEight, lemniscate_t
from kite_env.evaluation.benchmark import (
    aggregate,
    count_cycles,
    episode_metrics,
    load_suite,
    path_error_deg,
    run_episode,
    run_suite,
)
from kite_env.hydro import CoefficientTable, fit_response_surface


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
    m = episode_metrics(rec, design, path, 0.1, 100.0, False, True, "", scheduled_s=0.1 * (n - 1))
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


# --- the baseline's course PID as a unit -------------------------------------------------------------

def pid_memory():
    from agents.controllers.baseline import M_ERR

    m = np.zeros(FigureEightController.memory_size)
    m[M_ERR] = math.nan                       # no previous error: no derivative on the first step
    return m


def test_baseline_pid_is_proportional_integral_and_derivative():
    """omega_k = kp e_k + ki I_(k-1) + kd (e_k - e_(k-1)) / dt, I_k = I_(k-1) + e_k dt (unsaturated)."""
    kp, ki, kd, dt = 1.5, 0.4, 0.2, 0.1
    ctl = FigureEightController("deep_green", {"kp": kp, "ki": ki, "kd": kd})
    ctl._omega_max = 100.0
    m = pid_memory()
    errors = [0.1, 0.25, 0.2, -0.05, -0.3]
    integral, previous = 0.0, None
    for e in errors:
        want = kp * e + ki * integral + (kd * (e - previous) / dt if previous is not None else 0.0)
        assert ctl._pid(m, e, dt) == pytest.approx(want, rel=1e-12)
        integral += e * dt
        previous = e
    # the derivative term is in the error's direction of change: a rising error adds turn rate
    m = pid_memory()
    ctl._pid(m, 0.0, dt)
    rising = ctl._pid(m, 0.1, dt)
    assert rising == pytest.approx(kp * 0.1 + kd * 0.1 / dt) and rising > kp * 0.1


def test_baseline_pid_stops_integrating_while_saturated_towards_the_error():
    from agents.controllers.baseline import M_INT

    ctl = FigureEightController("deep_green", {"kp": 1.5, "ki": 0.4, "kd": 0.0})
    ctl._omega_max = 0.05                     # kp e alone saturates
    m = pid_memory()
    for _ in range(20):
        ctl._pid(m, 0.5, 0.1)
    assert m[M_INT] == 0.0                    # saturated the same way as the error: no wind-up
    m[M_INT] = -2.0                           # wound the other way: omega and error disagree
    ctl._pid(m, 0.01, 0.1)
    assert m[M_INT] == pytest.approx(-2.0 + 0.001)   # integrates, which unwinds it
    ctl._omega_max = 100.0
    m = pid_memory()
    for _ in range(20):
        ctl._pid(m, 0.5, 0.1)
    assert m[M_INT] == pytest.approx(20 * 0.05)      # unsaturated: integrates


# --- the harness's metrics on a hand-made record ----------------------------------------------------

def test_metrics_average_over_the_time_flown_with_the_cube_mean_flow_and_an_rms_path_error():
    """Varying power and flow, known distances off the path; sample 0 (the reset) is far off in
    every series and must not count in the averages."""
    design = load_design("deep_green")
    path = FigureEight(0.0, 25.0, 60.0, 24.0)
    pts = path.points(3600)
    top = pts[np.argmax(pts[:, 1])]           # top of a lobe: the meridian is the path's normal there
    offsets = np.radians(np.array([0.5, 1.0, 2.0, 3.0] * 25))
    n = len(offsets)
    power = np.linspace(1.0e5, 3.0e5, n)
    flow = np.where(np.arange(n) % 2 == 0, 1.0, 2.0)
    rec = {
        "t_s": 0.1 * np.arange(n + 1),
        "azimuth": np.r_[top[0], np.full(n, top[0])],
        "elevation": np.r_[top[1] + math.radians(20.0), top[1] + offsets],
        "course": np.zeros(n + 1),
        "power_w": np.r_[5.0e6, power],
        "tension_n": np.r_[1.0e5, np.full(n, 2.0e5)],
        "rudder_rad": np.zeros(n + 1),
        "depth_m": np.full(n + 1, 50.0),
        "flow_speed_m_s": np.r_[9.0, flow],
        "reward": np.zeros(n + 1),
        "envelope": np.r_[1.0, (np.arange(n) % 4 == 0).astype(float)],
    }
    m = episode_metrics(rec, design, path, 0.1, 100.0, False, True, "", scheduled_s=0.1 * n)
    assert m["mean_power_w"] == pytest.approx(2.0e5)
    assert m["energy_kwh"] == pytest.approx(np.sum(power) * 0.1 / 3.6e6)
    v_cube = ((1.0 + 8.0) / 2.0) ** (1.0 / 3.0)                 # not the mean, 1.5
    assert m["flow_speed_m_s"] == pytest.approx(v_cube)
    glide = glide_figures(design)
    want_loyd = 2.0 / 27.0 * design.water_density_kg_m3 * design.reference_area_m2 * v_cube**3 * glide["loyd_factor"]
    assert m["loyd_power_w"] == pytest.approx(want_loyd, rel=1e-9)
    assert m["loyd_efficiency"] == pytest.approx(2.0e5 / want_loyd, rel=1e-9)
    rms = math.sqrt(np.mean(np.degrees(offsets) ** 2))          # 1.90 deg; the mean would be 1.625
    assert m["path_error_rms_deg"] == pytest.approx(rms, abs=0.03)
    assert m["envelope_exceeded_fraction"] == pytest.approx(0.25)
    assert m["peak_tension_n"] == 2.0e5 and m["flown_duration_s"] == pytest.approx(0.1 * n)


# --- the commands report the harness's metrics --------------------------------------------------------

def test_simulate_reports_the_harness_metrics_and_nothing_of_its_own(tmp_path):
    import json

    from agents.cli import simulate
    assert simulate.main(["--duration", "20", "--out", str(tmp_path / "env")]) == 0
    written = json.loads((tmp_path / "env" / "metrics.json").read_text())
    scenario = {"name": "deep_green_baseline", "design": "deep_green", "depth": 50.0, "duration_s": 20.0, "seed": 3,
                "flow": {"speed": 1.6, "direction_deg": 200.0, "turbulence_intensity": 0.08, "water_depth_m": 100.0}}
    harness = run_episode(make_agent("baseline", design="deep_green"), scenario)
    assert set(written) == set(harness) | {"events"}
    for key, value in harness.items():
        assert written[key] == value, key
    assert simulate.main(["--rudder-deg", "10", "--duration", "20", "--out", str(tmp_path / "plant")]) == 0
    plant = json.loads((tmp_path / "plant" / "metrics.json").read_text())
    assert set(plant) == set(harness) | {"events"}
    traj = np.load(tmp_path / "plant" / "trajectory.npz")
    power = traj["aux"][1:, 7]                               # A_POWER after each step: the time flown
    assert plant["mean_power_w"] == pytest.approx(float(power.mean()), rel=1e-12)


def test_benchmark_writes_into_out_and_compare_beside_it(tmp_path):
    from agents.cli import benchmark
    suite = tmp_path / "tiny.toml"
    suite.write_text('[defaults]\nduration_s = 10.0\n\n[[scenarios]]\nname = "dg"\ndesign = "deep_green"\n'
                     'flow = { speed = 1.6 }\ndepth = 50.0\n')
    assert benchmark.main(["--agent", "constant", "--suite", str(suite), "--out", str(tmp_path / "one")]) == 0
    assert (tmp_path / "one" / "results.json").exists() and not any(p.is_dir() for p in (tmp_path / "one").iterdir())
    assert benchmark.main(["--compare", "baseline", "constant", "--suite", str(suite), "--out",
                           str(tmp_path / "two")]) == 0
    assert {p.name for p in (tmp_path / "two").iterdir()} == {"baseline_tiny", "constant_tiny", "comparison.md"}


def test_compared_agents_of_the_same_folder_name_keep_their_own_results(tmp_path):
    """Two runs' best models (``s0/best``, ``s1/best``) once wrote into one results folder and one
    column, the second over the first."""
    from agents.cli import benchmark
    for run in ("s0", "s1"):
        (tmp_path / run / "best").mkdir(parents=True)
        (tmp_path / run / "best" / "model.zip").write_bytes(b"")
    s0, s1 = str(tmp_path / "s0" / "best"), str(tmp_path / "s1" / "best" / "model.zip")
    assert benchmark.distinct_labels(["baseline", s0, s1]) == ["baseline", "s0-best", "s1-best"]
    assert benchmark.distinct_labels([s0]) == ["best"]
    with pytest.raises(SystemExit, match="each agent once, got baseline"):
        benchmark.distinct_labels(["baseline", "baseline"])


def test_rated_speed_is_where_the_turbine_makes_its_rated_power():
    from agents.controllers.baseline import rated_speed_m_s

    for name in ("deep_green", "ncsu_fullscale"):
        d = load_design(name)
        t = d.turbine
        v = rated_speed_m_s(d)
        disc_m2 = t.count * math.pi * t.diameter_m**2 / 4
        electric = t.generator_efficiency * t.power_coefficient * 0.5 * 1025.0 * disc_m2 * v**3
        assert electric == pytest.approx(t.rated_power_w, rel=1e-9)
    assert rated_speed_m_s(load_design("flying_square")) == 0.0


def _fly_baseline(speed, config=None, seconds=300.0, may_end=False):
    """The baseline's flight in a uniform flow: its memory and the env's info at every step (up to
    the step that ends the episode if ``may_end``)."""
    from kite_env.envs.tidal_kite_env import TidalKiteEnv

    env = TidalKiteEnv(design="deep_green", episode_length_s=seconds)
    obs, info = env.reset(seed=5, options={"flow": {"speed": speed, "direction_deg": 120.0, "turbulence_intensity": 0.0,
                                                    "shear_exponent": 0.0, "water_depth_m": 105.0},
                                           "start_depth_m": 50.0})
    ctl = FigureEightController("deep_green", config)
    st, memory, infos = None, [], []
    for k in range(int(round(seconds / 0.1))):
        action, st = ctl.predict(obs, st, episode_start=np.array([k == 0]))
        obs, _, terminated, truncated, info = env.step(action)
        assert may_end or not terminated, info["termination_reason"]
        memory.append(st[0].copy())
        infos.append(info)
        if terminated:
            break
    return ctl, env.batch.paths[0], np.array(memory), infos


def test_baseline_depowers_above_rated_and_flies_the_reference_eight_below():
    """Below rated the depowering angle stays 0 and the kite flies the env's own reference eight;
    at 2.2 m/s the loop moves the eight off the window's centre, which holds the settled mean
    apparent speed at its target (1.3 x the turbine's rated speed), the mean tension at its or the
    held peak tension at its (0.6 of the breaking load), whichever binds, below the speed of the
    same kite with the depowering off; at 2.5 m/s the kite with the depowering off breaks its
    tether, the depowered one flies with its peak tension inside a safety factor of 1.5 on the
    breaking load."""
    from agents.controllers.baseline import M_DEPOWER, M_T_MEAN, M_T_PEAK, M_V_MEAN

    ctl, path, mem, _ = _fly_baseline(1.2)
    assert np.all(mem[:, M_DEPOWER] == 0.0)
    assert ctl.depowered_path(mem[-1]) == pytest.approx(path.params, abs=1e-12)
    ctl, _, mem, infos = _fly_baseline(2.2)
    off, _, _, off_infos = _fly_baseline(2.2, {"depower_speed_factor": 0.0})
    settled = slice(1000, None)
    assert mem[settled, M_DEPOWER].min() > math.radians(5.0)
    speed = np.mean([i["speed_m_s"] for i in infos[1000:]])
    speed_off = np.mean([i["speed_m_s"] for i in off_infos[1000:]])
    assert speed < 0.9 * speed_off
    c = ctl.config
    binding = np.maximum.reduce([mem[settled, M_V_MEAN] / ctl.depower_speed_m_s,
                                 np.sqrt(mem[settled, M_T_MEAN] / c["depower_tension_fraction"]),
                                 np.sqrt(mem[settled, M_T_PEAK] / c["depower_peak_tension_fraction"])])
    assert binding.mean() == pytest.approx(1.0, abs=0.1)
    breaking_load_n = ctl.design.tether.breaking_load_n
    _, _, _, infos = _fly_baseline(2.5)
    _, _, _, off_infos = _fly_baseline(2.5, {"depower_speed_factor": 0.0}, may_end=True)
    assert off_infos[-1]["termination_reason"] == "tether_break"
    assert max(i["tension_n"] for i in infos) < breaking_load_n / 1.5
    assert off.depower_speed_m_s == 0.0


def _depower_memory(ctl):
    """A controller's memory with the eight's centre and the room to rise that the loop reads."""
    from agents.controllers.baseline import M_PHI0, M_RISE

    m = np.zeros(ctl.memory_size)
    m[M_PHI0] = math.radians(20.0)
    m[M_RISE] = math.radians(5.0)
    return m


def test_held_peak_tension_depowers_the_eight_and_decays_over_its_hold_time():
    """The outer loop's peak term: with the mean speed and tension under their targets, a held
    peak over its target raises the depowering angle at ``ln(T_peak / T_target) / 2`` per peak time
    constant, one under it lets the angle down; the held peak rises at once with the tension and
    decays by ``1 - dt / hold`` per step."""
    from agents.controllers.baseline import M_DEPOWER, M_INT_DEPOWER, M_T_MEAN, M_T_PEAK, M_V_MEAN

    ctl = FigureEightController("deep_green")
    c = ctl.config
    dt = c["control_period_s"]
    v_f = 0.5                                        # far below rated: the feedforward angle is 0
    m = _depower_memory(ctl)
    m[M_V_MEAN] = 0.5 * ctl.depower_speed_m_s
    m[M_T_MEAN] = 0.5 * c["depower_tension_fraction"]
    m[M_INT_DEPOWER] = math.radians(10.0)
    peak = 1.2 * c["depower_peak_tension_fraction"]
    ctl._depower(m, m[M_V_MEAN], v_f, peak, dt)
    assert m[M_T_PEAK] == peak
    expected = math.radians(10.0) + 0.5 * math.log(1.2) / c["depower_peak_time_s"] * dt
    assert m[M_DEPOWER] == pytest.approx(expected, rel=1e-12)
    ctl._depower(m, m[M_V_MEAN], v_f, 0.0, dt)
    assert m[M_T_PEAK] == pytest.approx(peak * (1.0 - dt / c["depower_peak_hold_s"]), rel=1e-12)
    m[M_T_PEAK] = 0.5 * c["depower_peak_tension_fraction"]
    before = m[M_INT_DEPOWER]
    ctl._depower(m, m[M_V_MEAN], v_f, 0.0, dt)
    assert m[M_INT_DEPOWER] < before


def test_baseline_launches_fully_depowered_above_the_turbines_rated_flow_only():
    """The launch's first swoop pulls harder than the settled turns: above the rated flow
    (``depower_launch_flow_m_s``; deep_green's 1.8 m/s) the first step sets the depowering
    angle to its largest (less the loop's one step after it, which a 1e-3 rad bound holds: its rate
    starts near 0, the mean speed starting at its target), below it to 0."""
    from agents.controllers.baseline import M_DEPOWER

    for speed, fully in ((2.5, True), (1.85, True), (1.6, False), (1.2, False)):
        ctl, _, mem, _ = _fly_baseline(speed, seconds=0.1)
        largest = ctl._theta_max(mem[0])
        assert (mem[0, M_DEPOWER] == pytest.approx(largest, abs=1e-3)) if fully else mem[0, M_DEPOWER] == 0.0

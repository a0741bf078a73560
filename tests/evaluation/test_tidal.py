"""Whole tidal cycles (kite_env.evaluation.tidal), the spring-neap tide (kite_env.flow.tidal_flow) and the seabed park
(agents.controllers.parking)."""

import math

import numpy as np
import pytest

from agents import make_agent
from agents.controllers.parking import SeabedParking
from kite_env import KitePlant, TidalFlow, load_design, simulate
from kite_env.envs.batch import depth_limits
from kite_env.envs.tidal_kite_env import TidalKiteEnv
from kite_env.evaluation.energy import power_curve
from kite_env.evaluation.tidal import MODE_FLY, MODE_PARK, run_tidal_cycle, tide_speed
from kite_env.flow.tidal_flow import mean_flow_t
from tests.sites import write_site

M2, S2 = 44714.0, 43200.0


def baseline(design):
    return make_agent("baseline", design=design)


def test_spring_neap_tide_is_the_sum_of_two_constituents():
    """Speed ``2 sin(w2 t + 0.3) + 0.6 sin(ws t + 1.1)`` along flood (30 deg) or ebb (210 deg), its
    rate the derivative, and its tidal peaks beating with the spring-neap period 1/(1/S2 - 1/M2)."""
    flow = TidalFlow(speed=0.0, amplitude=2.0, phase_deg=math.degrees(0.3), s2_amplitude=0.6,
                     s2_phase_deg=math.degrees(1.1), direction_deg=30.0, ebb_direction_deg=210.0, water_depth_m=80.0)
    t = np.linspace(0.0, 20 * 86400.0, 4001)
    s = 2.0 * np.sin(2 * np.pi * t / M2 + 0.3) + 0.6 * np.sin(2 * np.pi * t / S2 + 1.1)
    np.testing.assert_allclose(tide_speed(flow, t), s, atol=1e-12)
    v = np.array([flow.velocity(ti, np.array([0.0, 0.0, -40.0])) for ti in t[:200]])
    heading = np.where(s[:200] >= 0, 30.0, 210.0)
    np.testing.assert_allclose(v[:, 0], np.abs(s[:200]) * np.cos(np.radians(heading)), atol=1e-12)
    for ti in (1234.5, 50_000.0, 300_000.0):
        m = mean_flow_t(ti, -40.0, flow._row, *flow._site)
        ds = (abs(tide_speed(flow, [ti + 1e-3])[0]) - abs(tide_speed(flow, [ti - 1e-3])[0])) / 2e-3
        assert m[7] == pytest.approx(ds, rel=1e-6)
    fine = np.arange(0.0, 30 * 86400.0, 300.0)
    peaks = np.array([np.abs(tide_speed(flow, fine[i:i + 149])).max() for i in range(0, len(fine) - 149, 149)])
    spring_neap = 1.0 / (1.0 / S2 - 1.0 / M2)
    assert spring_neap / 86400.0 == pytest.approx(14.77, abs=0.01)
    assert peaks.max() == pytest.approx(2.6, abs=0.02) and peaks.min() == pytest.approx(1.4, abs=0.02)


def test_parking_ballasts_the_kite_to_its_net_weight():
    design = load_design("deep_green")
    park = SeabedParking(design)
    parked = park.parked_design()
    assert parked.weight_n - parked.buoyancy_n == pytest.approx(0.05 * design.weight_n, rel=1e-12)
    assert parked.mass_kg == design.mass_kg and np.array_equal(parked.mass_matrix, design.mass_matrix)
    heavy = design.replace(volume_m3=0.5 * design.volume_m3)
    assert SeabedParking(heavy).parked_design().volume_m3 == heavy.volume_m3       # heavy already: no ballast
    with pytest.raises(ValueError, match=r"parking.net_weight_fraction: 1.5 is outside the allowed range \(0.0, 1.0\]"):
        SeabedParking(design, {"net_weight_fraction": 1.5})


def test_parking_levels_the_kite_out_instead_of_climbing():
    """Taken over on an up-going leg of the figure eight, the parking controller levels the kite
    out and flies it to the window's edge, where it slows; with the rudder merely centred it
    climbs twice as high, and the levelled kite stays below the env's band (its surface limit and
    the margin inside it)."""
    env = TidalKiteEnv(design="deep_green", episode_length_s=120.0)
    obs, _ = env.reset(seed=1, options={"flow": {"speed": 0.6, "direction_deg": 30.0, "water_depth_m": 100.0},
                                        "depth": 50.0})
    agent, state, best = baseline("deep_green"), None, None
    for k in range(1200):
        action, state = agent.predict(obs, state, episode_start=np.array([k == 0]))
        obs, *_ = env.step(action)
        up = math.cos(math.atan2(obs[4], obs[5]))
        if k > 300 and abs(obs[0]) > math.radians(10.0) and up > 0.95:
            best = (env.batch.kites[0, :13].copy(), env.batch.kites[0, 13])
            break
    assert best is not None
    x0, rudder0 = best
    park = SeabedParking("deep_green")
    plant = KitePlant(park.parked_design(), TidalFlow(speed=0.6, direction_deg=30.0, water_depth_m=100.0))
    levelled = simulate(plant, x0, park, 150.0, rudder0_rad=rudder0, stop_on=())
    centred = simulate(plant, x0, lambda t, x, loads: 0.0, 150.0, rudder0_rad=rudder0, stop_on=())
    rise = lambda traj: float(np.max(-traj.x[:, 5]) + x0[5])              # noqa: E731
    surface, _, margin = depth_limits(plant.design, TidalKiteEnv().batch.config["limits"])
    assert rise(levelled) < 0.5 * rise(centred)
    assert np.max(-levelled.x[:, 5]) < 100.0 - surface - margin          # below the band's ceiling
    assert np.max(np.abs(levelled.sphere["azimuth"][-300:])) > math.radians(70.0)     # at the edge ...
    assert levelled.loads["speed"][-300:].mean() < 2.0 * 0.6                          # ... slow


@pytest.fixture(scope="module")
def half_cycle():
    """From the flood's peak through slack water to the ebb's peak (half an M2 cycle of 2.2 m/s)."""
    curve = power_curve(baseline, "deep_green", [0.4, 0.5, 0.8, 1.1, 1.4, 1.7, 2.0, 2.3], seeds=(0,),
                        directions_deg=(30.0,), duration_s=150.0, settle_s=50.0, executor="serial")
    park = SeabedParking("deep_green")
    cycle = run_tidal_cycle(baseline, park, "deep_green", {"cycles": 0.5}, curve)
    return cycle, cycle.summary(), park


def test_half_a_tide_flies_the_flood_parks_through_slack_and_flies_the_ebb(half_cycle):
    cycle, s, park = half_cycle
    kinds = [(e["kind"], round(e["t"] / 3600.0, 1)) for e in s["events"] if e["kind"] != "touchdown"]
    assert [k for k, _ in kinds] == ["launch", "park", "launch"]
    launch, parked, relaunch = (e for e in s["events"] if e["kind"] != "touchdown")
    assert launch["tide_m_s"] == pytest.approx(2.2) and relaunch["tide_m_s"] < 0.0      # flood, then ebb
    assert abs(parked["tide_m_s"]) < s["park_speed_m_s"] and -relaunch["tide_m_s"] >= s["launch_speed_m_s"]
    assert s["flights_ended_by_accident"] == 0 and s["parks_ended_by_accident"] == 0
    assert s["flood_energy_kwh"] > 500.0 and s["ebb_energy_kwh"] > 500.0
    assert s["time_flying_s"] + s["time_parked_s"] == pytest.approx(s["duration_s"], abs=0.2)
    slack = np.abs(cycle.tide_m_s) < 0.2
    assert np.all(cycle.mode[slack] == MODE_PARK) and np.all(cycle.contact_n[slack] > 0.0)   # resting on the seabed
    assert np.all(cycle.height_m[slack] < 3.0) and s["deepest_into_seabed_m"] < 0.15
    assert np.all(cycle.mode[np.abs(cycle.tide_m_s) > 0.7] == MODE_FLY)
    flying = cycle.mode == MODE_FLY                       # the flights' flows and the supervisor's tide: one clock
    assert np.max(np.abs(cycle.flow_at_kite_m_s[flying] - np.abs(cycle.tide_m_s[flying]))) < 1e-6


def test_a_tides_energy_is_what_its_power_curve_predicts(half_cycle):
    """Flown energy against the power curve weighted by the time spent at each speed: within 10 %."""
    _, s, _ = half_cycle
    assert s["energy_kwh"] == pytest.approx(s["predicted_energy_kwh"], rel=0.10)


def test_bad_tides_are_named():
    with pytest.raises(ValueError, match=r"tide.period_s: 0.0 is outside the allowed range \[1.0"):
        run_tidal_cycle(baseline, SeabedParking(), config={"tide": {"period_s": 0.0}, "park_speed_m_s": 0.5})
    with pytest.raises(ValueError, match=r"cycles: 0.0 is outside the allowed range \(0.0"):
        run_tidal_cycle(baseline, SeabedParking(), config={"cycles": 0.0, "park_speed_m_s": 0.5})
    with pytest.raises(ValueError, match="park_speed_m_s: give it, or a power curve"):
        run_tidal_cycle(baseline, SeabedParking())
    with pytest.raises(ValueError, match=r"tidal cycle.tide: unknown key 'amplitud'"):
        run_tidal_cycle(baseline, SeabedParking(), config={"tide": {"amplitud": 2.0}, "park_speed_m_s": 0.5})


def write_tidal_site(tmp_path, period_s=1800.0, amplitude=1.8):
    """A made-up record, uniform in height: ``amplitude cos(2 pi t / period)`` flooding towards 30 deg
    (positive) and ebbing towards 210 deg, every 30 s for two periods."""
    times = np.arange(0.0, 2 * period_s + 1.0, 30.0)
    signed = amplitude * np.cos(2 * np.pi * times / period_s)
    path = write_site(tmp_path, times, (0.0, 100.0), lambda i, j: abs(float(signed[i])),
                      direction=lambda i, j: 30.0 if signed[i] >= 0 else 210.0, name="tide")
    return str(path), times, signed


def test_a_sites_record_is_flown_through_its_slack_water(tmp_path):
    """A site's record drives the supervisor and every flight and park on one clock: flood, park
    through slack, ebb, with the flights' flows the record's (uniform in height) at each time."""
    site, times, signed = write_tidal_site(tmp_path)
    config = {"site": site, "site_start_s": 0.0, "cycles": 0.5, "tide": {"period_s": 1800.0},
              "park_speed_m_s": 0.5}
    cycle = run_tidal_cycle(baseline, SeabedParking("deep_green"), "deep_green", config)
    s = cycle.summary()
    assert [e["kind"] for e in s["events"] if e["kind"] != "touchdown"] == ["launch", "park", "launch"]
    assert s["site"]["name"] == "tide" and s["water_depth_m"] == 100.0
    np.testing.assert_allclose(cycle.tide_m_s, np.interp(cycle.t_s, times, signed), rtol=0, atol=1e-9)
    flying = cycle.mode == MODE_FLY
    assert np.max(np.abs(cycle.flow_at_kite_m_s[flying] - np.abs(cycle.tide_m_s[flying]))) < 1e-6
    assert s["flights_ended_by_accident"] == 0 and s["flood_energy_kwh"] > 0.0 and s["ebb_energy_kwh"] > 0.0
    with pytest.raises(ValueError, match=r"cycles: 3 periods of 1800 s from 0 s run past the end of site 'tide'"):
        run_tidal_cycle(baseline, SeabedParking(), "deep_green", dict(config, cycles=3.0))
    with pytest.raises(ValueError, match=r"site_start_s: 5000.0 is outside the allowed range \[0.0, 3600.0\]"):
        run_tidal_cycle(baseline, SeabedParking(), "deep_green", dict(config, site_start_s=5000.0))

"""The realistic sensors (``observation.sensors = "realistic"``, ``TidalKiteSensors-v1``): no mean-flow
oracle, angles against an estimated flow direction, noise reproducible from the env's seed, the
physics untouched, and the baseline still flies on what they give."""

import copy

import gymnasium as gym
import numpy as np
import pytest

from agents import make_agent
from kite_env import TidalKiteEnv, TidalKiteVectorEnv
from kite_env.envs.layout import (
    KS_DIRECTION_ESTIMATE,
    KS_PLANT_STATE,
    O_ALPHA,
    O_ELEVATION,
    O_FLOW_SPEED,
    O_TENSION_RATIO,
)
from kite_env.envs.sensors import standard_normal

REALISTIC = {"observation": {"sensors": "realistic"}}
STEADY = {"flow": {"turbulence_intensity": 0.0, "shear_exponent": 0.0}}
ACTION = np.array([0.2], dtype=np.float32)


def fly(env, steps, seed=0, options=None, agent=None):
    """Observations and infos of one episode of at most ``steps`` steps: a fixed rudder, or ``agent``."""
    obs, info = env.reset(seed=seed, options=options)
    out = [(obs, info)]
    state = None
    for k in range(steps):
        action = ACTION if agent is None else agent.predict(obs, state, episode_start=np.array([k == 0]))
        if agent is not None:
            action, state = action
        obs, _, terminated, truncated, info = env.step(action)
        out.append((obs, info))
        if terminated or truncated:
            break
    return np.array([o for o, _ in out]), [i for _, i in out]


def baseline(env):
    return make_agent("baseline", env.unwrapped.design.name, env_config=env.unwrapped.config)


def test_the_noise_is_standard_normal_and_a_pure_function_of_its_key():
    draws = np.array([[standard_normal(seed, step, ch) for ch in range(12)]
                      for seed in (1, 2, 3) for step in range(3000)])
    n = draws.size
    assert abs(draws.mean()) < 5.0 / np.sqrt(n)
    assert abs(draws.std() - 1.0) < 5.0 / np.sqrt(2 * n)
    assert abs(np.mean(np.abs(draws) < 1.0) - 0.6827) < 0.01           # the shape, not just two moments
    assert abs(np.corrcoef(draws[:, 0], draws[:, 1])[0, 1]) < 5.0 / np.sqrt(draws.shape[0])   # channels
    assert abs(np.corrcoef(draws[:-1, 0], draws[1:, 0])[0, 1]) < 5.0 / np.sqrt(draws.shape[0])  # steps
    assert standard_normal(7, 11, 3) == standard_normal(7, 11, 3) != standard_normal(8, 11, 3)


def test_the_sensors_leave_the_physics_and_the_reward_alone():
    """The same seed and actions: every info entry and reward of the ideal and the realistic env
    agree bit for bit (the sensors only measure); the noise shows in the observation, with the
    configured spread (elevation: the angle noise; tension: its relative noise)."""
    ideal_obs, ideal_info = fly(TidalKiteEnv(), 400)
    real_obs, real_info = fly(TidalKiteEnv(**REALISTIC), 400)
    assert len(ideal_info) == len(real_info) > 100         # the fixed rudder ends both flights at one step
    for a, b in zip(ideal_info, real_info, strict=True):
        assert a == b
    elevation_noise = (real_obs[:, O_ELEVATION] - ideal_obs[:, O_ELEVATION]).astype(np.float64)
    assert np.std(elevation_noise) == pytest.approx(np.radians(0.5), rel=0.2)
    tension = ideal_obs[1:, O_TENSION_RATIO].astype(np.float64)
    assert np.std(real_obs[1:, O_TENSION_RATIO] / tension - 1.0) == pytest.approx(0.01, rel=0.2)
    assert np.std(real_obs[:, O_ALPHA] - ideal_obs[:, O_ALPHA]) == pytest.approx(np.radians(0.5), rel=0.2)


def test_the_flow_speed_is_estimated_not_given():
    """Observation 16 is the low-passed measured flow at the kite, not the model's mean flow: it
    starts from one noisy measurement, then settles on the flow speed (a steady, uniform flow:
    the measurement is the flow plus noise); without noise and with the flow steady it is the flow."""
    env = TidalKiteEnv(**REALISTIC, **STEADY)
    obs, info = fly(env, 1500, options={"flow": {"speed_m_s": 1.6}}, agent=baseline(env))
    assert len(info) == 1501 and all(i["flow_speed_m_s"] == 1.6 for i in info)
    assert obs[0, O_FLOW_SPEED] != np.float32(1.6)
    assert abs(obs[-1, O_FLOW_SPEED] / 1.6 - 1.0) < 0.02       # noise 0.1 m/s over ~600 samples: ~0.3 %
    quiet = {"observation": {"sensors": "realistic", "flow_noise_m_s": 0.0}}
    obs, _ = fly(TidalKiteEnv(**quiet, **STEADY), 20, options={"flow": {"speed_m_s": 1.6}})
    np.testing.assert_allclose(obs[:, O_FLOW_SPEED], 1.6, rtol=1e-6)


def test_the_direction_is_estimated_from_the_measured_flow():
    """Azimuth is measured against the estimated flow direction, which settles on the true one to
    a fraction of a degree in a steady flow (the measured flow is the flow plus noise), whichever
    way the flow runs; the observed azimuth is the true one (from the kite's position and the true
    direction) offset by the estimate's error, plus the angle noise."""
    env = TidalKiteEnv(**REALISTIC, **STEADY)
    for direction in (20.0, 200.0):
        obs, info = fly(env, 1500, options={"flow": {"direction_deg": direction}}, agent=baseline(env))
        assert len(info) == 1501
        e = env.batch.kites[0, KS_DIRECTION_ESTIMATE:KS_DIRECTION_ESTIMATE + 2]
        error_deg = np.degrees(np.angle(np.exp(1j * (np.arctan2(e[1], e[0]) - np.radians(direction)))))
        assert abs(error_deg) < 0.5                  # one sample's 3.3 deg over ~1,200 samples: 0.1 deg
        north, east = env.batch.kites[0, KS_PLANT_STATE][3:5]
        true_azimuth = np.arctan2(-np.sin(np.radians(direction)) * north + np.cos(np.radians(direction)) * east,
                                  np.cos(np.radians(direction)) * north + np.sin(np.radians(direction)) * east)
        assert np.degrees(obs[-1, 0] - true_azimuth) == pytest.approx(-error_deg, abs=2.5)   # 5 sigma of noise


def test_the_noise_comes_from_the_envs_seed():
    env = TidalKiteEnv(**REALISTIC)
    a, _ = fly(env, 30, seed=5)
    b, _ = fly(env, 30, seed=5)
    c, _ = fly(env, 30, seed=6)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    env.reset(seed=5)
    twin = copy.deepcopy(env)
    np.testing.assert_array_equal(env.step(ACTION)[0], twin.step(ACTION)[0])


def test_the_vector_env_measures_as_single_envs_do():
    vec = TidalKiteVectorEnv(num_envs=3, **REALISTIC)
    obs, _ = vec.reset(seed=10)
    singles = [TidalKiteEnv(**REALISTIC) for _ in range(3)]
    single_obs = [e.reset(seed=10 + i)[0] for i, e in enumerate(singles)]
    np.testing.assert_array_equal(obs, single_obs)
    for _ in range(30):
        obs, *_ = vec.step(np.tile(ACTION, (3, 1)))
        single_obs = [e.step(ACTION)[0] for e in singles]
        np.testing.assert_array_equal(obs, single_obs)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_baseline_flies_on_the_realistic_sensors(seed):
    env = gym.make("TidalKiteSensors-v1")
    agent = make_agent("baseline", "deep_green", env_config=env.unwrapped.config)
    obs, _ = env.reset(seed=seed)
    state, start = None, True
    while True:
        action, state = agent.predict(obs, state, episode_start=np.array([start]))
        start = False
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    assert truncated and not terminated, info["termination_reason"]


def test_bad_sensor_settings_name_the_field_and_the_range():
    with pytest.raises(ValueError, match="observation.sensors: 'perfect' is not one of"):
        TidalKiteEnv(observation={"sensors": "perfect"})
    with pytest.raises(ValueError, match=r"observation.flow_time_s: .* outside the allowed range \(0.0, 100000.0\]"):
        TidalKiteEnv(observation={"flow_time_s": 0.0})


def test_a_misaligned_heading_reference_biases_the_direction_estimate():
    """With the heading reference turned by b, the estimate settles b clockwise of the true flow
    direction (the same flight, unbiased, settles on the truth), the observed azimuth is off by
    -b, and the physics is untouched: the same infos bit for bit under the same actions."""
    quiet = {"sensors": "realistic", "flow_noise_m_s": 0.0, "angle_noise_deg": 0.0}
    options = {"flow": {"direction_deg": 40.0, "speed_m_s": 1.6}}
    true_obs, true_info = fly(TidalKiteEnv(observation=quiet, **STEADY), 200, options=options)
    env = TidalKiteEnv(observation={**quiet, "direction_bias_deg": 12.0}, **STEADY)
    obs, info = fly(env, 200, options=options)
    assert info == true_info
    e = env.batch.kites[0, KS_DIRECTION_ESTIMATE:KS_DIRECTION_ESTIMATE + 2]
    assert np.degrees(np.arctan2(e[1], e[0])) == pytest.approx(52.0, abs=1e-6)
    offset = np.degrees(obs[:, 0].astype(np.float64) - true_obs[:, 0])
    np.testing.assert_allclose(offset, -12.0, atol=1e-3)
    with pytest.raises(ValueError, match=r"observation.direction_bias_deg: .* \[-90.0, 90.0\]"):
        TidalKiteEnv(observation={"direction_bias_deg": 120.0})

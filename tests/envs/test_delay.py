"""The observation's delay (``observation.delay_steps``, a reset option too): the observation of
step ``t`` is the measurement of step ``t - k``, the physics and the reward untouched, none by
default, reproducible with the realistic sensors' noise, the same in the vector env, and the
benchmark hands a delayed scenario's observation to every agent."""

import numpy as np
import pytest

from kite_env import TidalKiteEnv, TidalKiteVectorEnv
from kite_env.envs.delay import DELAY_STEPS_MAX
from kite_env.evaluation.benchmark import run_episode, scenario_env_kwargs, scenario_options

STEPS = 40


def commands(n=STEPS):
    """An open-loop rudder sequence: the same actions whatever the env observes."""
    return [np.array([0.6 * np.sin(0.23 * k)], dtype=np.float32) for k in range(n)]


def fly(env, seed=5, options=None):
    """Observations, rewards and infos of the open-loop flight."""
    obs, info = env.reset(seed=seed, options=options)
    out_obs, out_rew, out_info = [obs], [0.0], [info]
    for a in commands():
        obs, r, *_, info = env.step(a)
        out_obs.append(obs)
        out_rew.append(r)
        out_info.append(info)
    return np.array(out_obs), np.array(out_rew), out_info


@pytest.mark.parametrize("k", [1, 4])
def test_the_delay_hands_out_the_measurement_k_steps_before(k):
    plain, rew, info = fly(TidalKiteEnv())
    late, rew_late, info_late = fly(TidalKiteEnv(observation={"delay_steps": k}))
    assert np.array_equal(late[k:], plain[:-k])
    assert (late[:k] == plain[0]).all()                  # nothing newer than the reset yet
    assert not np.array_equal(late[k:], plain[k:])       # it is a delay, not the same observation
    assert np.array_equal(rew_late, rew) and info_late == info       # the physics and the reward alone


def test_no_delay_is_the_plain_env_bit_for_bit():
    plain, rew, info = fly(TidalKiteEnv())
    env = TidalKiteEnv(observation={"delay_steps": 0})
    zero, rew_zero, info_zero = fly(env)
    assert np.array_equal(zero, plain) and np.array_equal(rew_zero, rew) and info_zero == info
    assert env.batch.delay.ring is None                  # nothing allocated, nothing copied
    assert TidalKiteEnv.default_config()["observation"]["delay_steps"] == 0


def test_the_delayed_noisy_observation_comes_from_the_envs_seed():
    noisy = {"sensors": "realistic", "angle_noise_deg": 2.0}
    first, _, _ = fly(TidalKiteEnv(observation={**noisy, "delay_steps": 3}), seed=8)
    again, _, _ = fly(TidalKiteEnv(observation={**noisy, "delay_steps": 3}), seed=8)
    other, _, _ = fly(TidalKiteEnv(observation={**noisy, "delay_steps": 3}), seed=9)
    undelayed, _, _ = fly(TidalKiteEnv(observation=noisy), seed=8)
    assert np.array_equal(first, again) and not np.array_equal(first[3:], other[3:])
    assert np.array_equal(first[3:], undelayed[:-3])     # the noisy measurement, handed out late


def test_a_reset_option_delays_that_episode_only():
    env = TidalKiteEnv()
    plain, _, _ = fly(env)
    late, _, _ = fly(env, options={"observation_delay_steps": 2})
    back, _, _ = fly(env)
    assert np.array_equal(late[2:], plain[:-2]) and np.array_equal(back, plain)
    configured = TidalKiteEnv(observation={"delay_steps": 2})
    assert np.array_equal(fly(configured, options={"observation_delay_steps": 0})[0], plain)


def test_the_vector_env_delays_as_single_envs_do():
    n, k = 3, 3
    vec = TidalKiteVectorEnv(n, observation={"delay_steps": k}, episode_length_s=2.0)
    singles = [TidalKiteEnv(observation={"delay_steps": k}, episode_length_s=2.0) for _ in range(n)]
    obs = vec.reset(seed=11)[0]
    single_obs = [env.reset(seed=11 + i)[0] for i, env in enumerate(singles)]
    assert np.array_equal(obs, np.array(single_obs))
    for step, a in enumerate(commands(30)):       # past the 20-step episode: the autoreset restarts the ring
        obs, *_ = vec.step(np.full((n, 1), a[0]))
        for i, env in enumerate(singles):
            if step == 20:                       # NEXT_STEP: the step after the last one resets
                single_obs[i] = env.reset()[0]
            else:
                single_obs[i] = env.step(a)[0]
        assert np.array_equal(obs, np.array(single_obs)), step


@pytest.mark.parametrize("bad", [-1, DELAY_STEPS_MAX + 1, 1.5, True, "3"])
def test_a_bad_delay_names_the_field_and_the_range(bad):
    with pytest.raises(ValueError, match=rf"observation\.delay_steps.*\[0, {DELAY_STEPS_MAX}\]"):
        TidalKiteEnv(observation={"delay_steps": bad})
    with pytest.raises(ValueError, match=rf"reset options observation_delay_steps.*\[0, {DELAY_STEPS_MAX}\]"):
        TidalKiteEnv().reset(seed=0, options={"observation_delay_steps": bad})


class Recorder:
    """An agent that asks for the path features, holds the rudder still and keeps what it saw."""

    observation = {"path": True}

    def __init__(self):
        self.seen = []

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        self.seen.append(np.array(obs))
        return np.zeros(1, dtype=np.float32), state


def test_the_benchmark_hands_a_delayed_scenarios_observation_to_the_agent():
    scenario = {"design": "deep_green", "flow": {"speed": 1.5, "turbulence_intensity": 0.0}, "depth": 50.0,
                "duration_s": 1.5, "seed": 2, "env": {"observation": {"delay_steps": 4}}}
    agent = Recorder()
    run_episode(agent, scenario)
    env = TidalKiteEnv(**{**scenario_env_kwargs(scenario), "observation": {"path": True, "delay_steps": 4}})
    obs, _ = env.reset(seed=2, options=scenario_options(scenario))
    expected = [obs]
    for _ in range(len(agent.seen) - 1):
        expected.append(env.step(np.zeros(1, dtype=np.float32))[0])
    assert np.array(agent.seen).shape[1] == 21           # the agent's path features ...
    assert np.array_equal(np.array(agent.seen), np.array(expected))     # ... and the scenario's delay

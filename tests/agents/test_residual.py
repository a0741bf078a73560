"""Residual policies over the baseline: a zero correction is the baseline, in training and in use."""

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.vec_env import VecMonitor  # noqa: E402

from agents import make_agent  # noqa: E402
from agents.rl.residual import GroupTeachers, ResidualPolicy, ResidualVecEnv  # noqa: E402
from agents.rl.vec_env import KiteVecEnv  # noqa: E402
from kite_env.evaluation.benchmark import run_episode  # noqa: E402

DESIGNS = {"deep_green": 2, "ncsu_fullscale": 1}
SHORT = {"episode_length_s": 6.0}


class Constant:
    """A stand-in correction: the same output for every observation (it checks their width)."""

    def __init__(self, value: float, obs_dim: int):
        self.value, self.obs_dim = value, obs_dim

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation)
        assert obs.shape[-1] == self.obs_dim
        return np.full(obs.shape[:-1] + (1,), self.value, dtype=np.float32), state


def test_zero_correction_in_the_vecenv_flies_the_baseline_through_episode_ends():
    plain = KiteVecEnv.make(DESIGNS, **SHORT)
    wrapped = ResidualVecEnv(VecMonitor(KiteVecEnv.make(DESIGNS, **SHORT)), scale=0.3)
    plain.seed(3)
    wrapped.seed(3)
    obs = plain.reset()
    aug = wrapped.reset()
    assert aug.shape == (3, 19) and wrapped.observation_space.shape == (19,)
    teachers = GroupTeachers(plain)
    starts = np.ones(3, dtype=bool)
    ends = 0
    for _ in range(130):                                       # two episode ends per kite
        base = teachers.act(obs, starts)
        np.testing.assert_array_equal(aug[:, :18], obs)
        np.testing.assert_array_equal(aug[:, 18:], base)
        obs, r_plain, starts, infos_plain = plain.step(base)
        aug, r_wrapped, d_wrapped, infos = wrapped.step(np.zeros((3, 1), dtype=np.float32))
        np.testing.assert_array_equal(r_plain, r_wrapped)
        np.testing.assert_array_equal(starts, d_wrapped)
        for i in np.flatnonzero(starts):
            ends += 1
            terminal = infos[i]["terminal_observation"]
            assert terminal.shape == (19,)
            np.testing.assert_array_equal(terminal[:18], infos_plain[i]["terminal_observation"])
            assert -1.0 <= terminal[18] <= 1.0
    assert ends >= 6


def test_correction_is_scaled_and_clipped():
    venv = ResidualVecEnv(KiteVecEnv.make({"deep_green": 1}), scale=0.3)
    venv.seed(0)
    aug = venv.reset()
    base = float(aug[0, 18])
    venv.step_async(np.array([[0.5]], dtype=np.float32))
    np.testing.assert_allclose(float(venv.venv._actions[0, 0]), np.clip(base + 0.15, -1, 1), rtol=1e-6)
    venv.step_wait()
    with pytest.raises(ValueError, match="residual.scale"):
        ResidualVecEnv(KiteVecEnv.make({"deep_green": 1}), scale=0.0)


@pytest.mark.parametrize("design", ["deep_green", "ncsu_fullscale"])
def test_zero_residual_policy_equals_the_baseline_in_the_harness(design):
    scenario = {"design": design, "flow": {"speed": 1.6, "direction_deg": 30.0, "turbulence_intensity": 0.05},
                "depth": 50.0, "duration_s": 20.0, "seed": 4}
    base = run_episode(lambda d: make_agent("baseline", design=d), scenario)
    policy = ResidualPolicy(Constant(0.0, 19), 0.3, "deep_green")   # for_design picks the scenario's baseline
    res = run_episode(policy, scenario)
    for key in ("mean_power_w", "peak_tension_n", "rudder_travel_rad", "return"):
        assert res[key] == base[key], key
    pushed = run_episode(ResidualPolicy(Constant(1.0, 19), 0.3, design), scenario)
    assert pushed["rudder_travel_rad"] != base["rudder_travel_rad"]

"""Residual policy learning on top of the baseline (Silver et al. 2018, Johannink et al. 2019).

The rudder command is the figure-eight controller's plus a learnt correction,
``a = clip(a_baseline + scale * a_policy, -1, 1)``, and the policy sees the env's observation with
the baseline's command appended. A policy whose output is zero flies exactly the baseline, so
training starts from it and explores around it, within ``scale`` of full deflection. The baseline is
that of each kite's own design, as in the benchmark.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnvWrapper

from agents.base import Agent
from agents.controllers import make_controller


def augmented_space(space: spaces.Box) -> spaces.Box:
    """The env's observation space with the baseline command (in [-1, 1]) appended."""
    low = np.append(space.low, -1.0).astype(np.float32)
    high = np.append(space.high, 1.0).astype(np.float32)
    return spaces.Box(low, high, dtype=np.float32)


def residual_action(base: np.ndarray, correction: np.ndarray, scale: float) -> np.ndarray:
    return np.clip(np.asarray(base, np.float32) + scale * np.asarray(correction, np.float32), -1.0, 1.0)


class GroupTeachers:
    """One baseline controller per design group of a :class:`~agents.rl.vec_env.KiteVecEnv`, with its
    memory per kite; ``act`` labels a batch of raw observations. Each is made for the group's nominal
    design (before its ``design_overrides``), as the benchmark makes the baseline: a perturbed kite
    is a model mismatch to it."""

    def __init__(self, kite_vec_env, env_config: dict | None = None):
        self.spans, self.teachers = [], []
        for g, lo, hi in zip(kite_vec_env.groups, kite_vec_env.offsets[:-1], kite_vec_env.offsets[1:], strict=True):
            self.teachers.append(make_controller("baseline", design=g.batch.config["design"], env_config=env_config))
            self.spans.append(slice(int(lo), int(hi)))
        self.states = [None] * len(self.teachers)

    def act(self, obs: np.ndarray, starts: np.ndarray) -> np.ndarray:
        """Baseline commands ``(n, 1)`` for ``obs``, clearing the memory of kites where ``starts``."""
        out = np.empty((len(obs), 1), dtype=np.float32)
        for k, (t, sl) in enumerate(zip(self.teachers, self.spans, strict=True)):
            out[sl], self.states[k] = t.predict(obs[sl], self.states[k], episode_start=starts[sl])
        return out

    def peek(self, i: int, obs: np.ndarray) -> float:
        """Kite i's baseline command for one observation, its memory untouched (for an observation
        no step follows, such as a terminal one)."""
        k = next(k for k, sl in enumerate(self.spans) if sl.start <= i < sl.stop)
        state = self.states[k]
        row = None if state is None else state[i - self.spans[k].start][None]
        action, _ = self.teachers[k].predict(obs[None], row)
        return float(action[0, 0])


class ResidualVecEnv(VecEnvWrapper):
    """A VecEnv (a :class:`~agents.rl.vec_env.KiteVecEnv`, possibly under ``VecMonitor``) whose actions are corrections
    to the baseline and whose observations carry the baseline's command last."""

    def __init__(self, venv, scale: float, env_config: dict | None = None):
        if not 0.0 < scale <= 2.0:
            raise ValueError(f"residual.scale: {scale} is outside (0, 2] (fraction of full deflection)")
        super().__init__(venv, observation_space=augmented_space(venv.observation_space))
        self.scale = float(scale)
        self.teachers = GroupTeachers(venv.unwrapped, env_config)
        self._base = np.zeros((self.num_envs, 1), dtype=np.float32)

    def _augment(self, obs: np.ndarray, starts: np.ndarray) -> np.ndarray:
        self._base = self.teachers.act(obs, starts)
        return np.concatenate([obs, self._base], axis=1).astype(np.float32)

    def reset(self):
        return self._augment(self.venv.reset(), np.ones(self.num_envs, dtype=bool))

    def step_async(self, actions: np.ndarray) -> None:
        actions = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, 1)
        self.venv.step_async(residual_action(self._base, actions, self.scale))

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        for i in np.flatnonzero(dones):
            last = np.asarray(infos[i]["terminal_observation"], dtype=np.float64)
            infos[i]["terminal_observation"] = np.append(last, self.teachers.peek(int(i), last)).astype(np.float32)
        return self._augment(obs, dones), rewards, dones, infos


class ResidualPolicy(Agent):
    """A trained correction (an :class:`~agents.rl.sb3.SB3Policy` on augmented observations) over the
    baseline of one design; :meth:`for_design` gives the same correction over another design's
    baseline (the benchmark harness asks for it per scenario)."""

    def __init__(self, correction, scale: float, design="deep_green", env_config: dict | None = None):
        self.correction = correction
        self.scale = float(scale)
        self.env_config = env_config
        self.baseline = make_controller("baseline", design=design, env_config=env_config)
        self.memory_size = self.baseline.memory_size
        self.meta = getattr(correction, "meta", {})
        self.observation = getattr(correction, "observation", None)
        self.control_period_s = getattr(correction, "control_period_s", None)

    def for_design(self, design) -> ResidualPolicy:
        return ResidualPolicy(self.correction, self.scale, design, self.env_config)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(observation, dtype=np.float64)
        base, state = self.baseline.predict(obs, state, episode_start=episode_start)
        aug = np.concatenate([obs, np.asarray(base, np.float64)], axis=-1)
        correction, _ = self.correction.predict(aug, deterministic=deterministic)
        return residual_action(base, correction, self.scale), state

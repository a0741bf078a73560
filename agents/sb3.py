"""A saved Stable-Baselines3 policy behind the agents' interface (needs torch and SB3 only)."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np

from agents.base import Agent

ALGORITHMS = ("ppo", "sac", "td3")
NORMALIZE_FILE = "vecnormalize.pkl"
META_FILE = "policy.json"


class SB3Policy(Agent):
    """An SB3 model with the observation normalisation it was trained with (VecNormalize's running
    mean and variance, applied here without a VecEnv)."""

    def __init__(self, model, obs_mean=None, obs_var=None, clip_obs: float = 10.0, epsilon: float = 1e-8,
                 meta: dict | None = None):
        self.model = model
        self.obs_mean = None if obs_mean is None else np.asarray(obs_mean, dtype=np.float64)
        self.obs_var = None if obs_var is None else np.asarray(obs_var, dtype=np.float64)
        self.clip_obs = float(clip_obs)
        self.epsilon = float(epsilon)
        self.meta = meta or {}

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        if self.obs_mean is None:
            return obs.astype(np.float32)
        z = (obs - self.obs_mean) / np.sqrt(self.obs_var + self.epsilon)
        return np.clip(z, -self.clip_obs, self.clip_obs).astype(np.float32)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(observation, dtype=np.float64)
        action, state = self.model.predict(self.normalize(obs), state=state, episode_start=episode_start,
                                           deterministic=deterministic)
        return np.clip(np.asarray(action, dtype=np.float32), -1.0, 1.0), state


def load_policy(path, device: str = "cpu") -> Agent:
    """Load ``model.zip`` with ``vecnormalize.pkl`` and ``policy.json`` (algorithm, env config) beside it;
    a residual policy comes back as an :class:`agents.residual.ResidualPolicy` over the baseline."""
    import stable_baselines3 as sb3

    path = Path(path)
    if path.is_dir():
        path = path / "model.zip"
    if not path.exists():
        raise ValueError(f"policy: {path} does not exist")
    meta_path = path.parent / META_FILE
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
    algo = meta.get("algo")
    classes = {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}
    if algo is None:                      # no sidecar: try each algorithm
        for name in ALGORITHMS:
            try:
                model = classes[name].load(path, device=device)
                algo = name
                break
            except (KeyError, ValueError, AttributeError, TypeError):
                continue
        else:
            raise ValueError(f"policy: {path} is not a PPO, SAC or TD3 model")
    else:
        if algo not in classes:
            raise ValueError(f"policy.json algo: {algo!r} is not one of {list(ALGORITHMS)}")
        model = classes[algo].load(path, device=device)
    meta = {**meta, "algo": algo}
    norm_path = path.parent / NORMALIZE_FILE
    if norm_path.exists():
        with open(norm_path, "rb") as f:
            vn = pickle.load(f)
        policy = SB3Policy(model, vn.obs_rms.mean, vn.obs_rms.var, vn.clip_obs, vn.epsilon, meta)
    else:
        policy = SB3Policy(model, meta=meta)
    if meta.get("residual"):                 # a correction to the baseline (agents.residual)
        from agents.residual import ResidualPolicy

        design = next(iter(meta.get("designs") or {"deep_green": 1}))
        return ResidualPolicy(policy, float(meta["residual"]["scale"]), design, meta.get("env_kwargs") or None)
    return policy

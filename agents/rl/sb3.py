"""A saved Stable-Baselines3 or sb3-contrib policy behind the agents' interface (the ``[rl]`` extra)."""

from __future__ import annotations

import pickle

import numpy as np
import sb3_contrib
import stable_baselines3 as sb3

from agents.base import Agent
from agents.rl.ars import VectorARS
from agents.rl.residual import ResidualPolicy
from agents.rl.runs import (
    ALGORITHMS,
    NORMALIZE_FILE,
    model_path,
    run_metadata,
    statistics_path,
)

# what a policy needs to act leaves out the training schedules: a model saves them pickled, by the
# module path of the function that made them, which a later layout of the code need not have
INFERENCE_OBJECTS = {"learning_rate": 0.0, "lr_schedule": lambda _: 0.0, "clip_range": lambda _: 0.0,
                     "clip_range_vf": None}


def algorithm_class(name: str):
    """The SB3 class of an algorithm of :data:`~agents.rl.runs.ALGORITHMS`."""
    if name not in ALGORITHMS:
        raise ValueError(f"algo: {name!r} is not one of {list(ALGORITHMS)}")
    if name in ("ppo", "sac", "td3"):
        return getattr(sb3, name.upper())
    if name == "ars":
        return VectorARS
    return {"tqc": sb3_contrib.TQC, "recurrentppo": sb3_contrib.RecurrentPPO}[name]


def trained_with_normalisation(model, meta: dict) -> bool:
    """From the run's ``policy.json``, or for an RL Zoo run (a folder with ``ENV_ID/config.yml``) from
    the statistics RL Zoo saves only when it normalised."""
    normalize = (meta.get("hyperparams") or {}).get("normalize")
    if normalize:
        return not isinstance(normalize, dict) or normalize.get("norm_obs", True)
    folder = model_path(model).parent
    return any((d / "config.yml").exists() and (d / NORMALIZE_FILE).exists() for d in folder.iterdir() if d.is_dir())


def load_statistics(model, required: bool):
    """The VecNormalize saved with a model, or None; a ``ValueError`` if ``required`` and missing."""
    path = statistics_path(model)
    if not path.exists():
        if required:
            raise ValueError(f"policy: {model_path(model)} was trained with observation normalisation, but its "
                             f"statistics of the same moment, {path}, are missing")
        return None
    with open(path, "rb") as f:
        return pickle.load(f)


class SB3Policy(Agent):
    """An SB3 model with the observation normalisation it was trained with (VecNormalize's running
    mean and variance, applied here without a VecEnv). A recurrent model (RecurrentPPO) keeps its
    LSTM states in ``state`` and clears them where ``episode_start`` is true, as SB3's ``predict``
    does."""

    def __init__(self, model, obs_mean=None, obs_var=None, clip_obs: float = 10.0, epsilon: float = 1e-8,
                 meta: dict | None = None):
        self.model = model
        self.obs_mean = None if obs_mean is None else np.asarray(obs_mean, dtype=np.float64)
        self.obs_var = None if obs_var is None else np.asarray(obs_var, dtype=np.float64)
        self.clip_obs = float(clip_obs)
        self.epsilon = float(epsilon)
        self.meta = meta or {}
        env_kwargs = self.meta.get("env_kwargs") or {}
        # what the policy was trained to see and how often it decided: the benchmark harness gives the
        # env the observation options and holds each action for the control period
        self.observation = env_kwargs.get("observation")
        self.control_period_s = env_kwargs.get("control_period_s")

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
    """Load a model (``model.zip``, a folder holding one, or a checkpoint) with the VecNormalize
    statistics saved at the same moment (:func:`statistics_path`) and its run's ``policy.json``
    (algorithm, env config); a ``ValueError`` if the run normalised observations and the statistics
    are missing. A residual policy comes back as an :class:`agents.rl.residual.ResidualPolicy` over the
    baseline."""
    path = model_path(path)
    if not path.exists():
        raise ValueError(f"policy: {path} does not exist")
    meta = run_metadata(path)
    algo = meta.get("algo")
    if algo is None:                      # no sidecar: try each algorithm
        for name in ALGORITHMS:
            try:
                model = algorithm_class(name).load(path, device=device, custom_objects=INFERENCE_OBJECTS)
                algo = name
                break
            except (KeyError, ValueError, AttributeError, TypeError, RuntimeError):
                continue
        else:
            raise ValueError(f"policy: {path} is not a model of any of {list(ALGORITHMS)}")
    else:
        if algo not in ALGORITHMS:
            raise ValueError(f"policy.json algo: {algo!r} is not one of {list(ALGORITHMS)}")
        model = algorithm_class(algo).load(path, device=device, custom_objects=INFERENCE_OBJECTS)
    meta = {**meta, "algo": algo}
    vn = load_statistics(path, required=trained_with_normalisation(path, meta))
    policy = SB3Policy(model, meta=meta) if vn is None else \
        SB3Policy(model, vn.obs_rms.mean, vn.obs_rms.var, vn.clip_obs, vn.epsilon, meta)
    if meta.get("residual"):                 # a correction to the baseline (agents.rl.residual)
        design = next(iter(meta.get("designs") or {"deep_green": 1}))
        return ResidualPolicy(policy, float(meta["residual"]["scale"]), design, meta.get("env_kwargs") or None)
    return policy

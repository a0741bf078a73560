"""Imitation of a controller by an SB3 actor-critic policy (a warm start for PPO): DAgger.

The teacher (the baseline figure-eight controller of each design) first flies the training kites
itself; its observations set the observation normaliser's statistics and the policy's action mean
is fitted to its actions by least squares. Then, for a few rounds, the student flies and the
teacher, which follows the same observations with its own memory, labels every step; the policy
is refitted on all the labels gathered (Ross et al. 2011), which removes the drift of a cloned
policy into states the teacher never showed it.
"""

from __future__ import annotations

import numpy as np
import torch
from tqdm import tqdm

from agents.rl.residual import GroupTeachers


def collect(venv, steps: int, student=None, progress: bool = True,
            env_config: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Raw observations and teacher actions from ``steps`` vector steps of a ``VecNormalize`` over a
    :class:`~agents.rl.vec_env.KiteVecEnv`. The teacher sees the original observations and acts, or, with a
    ``student`` (an SB3 policy on normalised observations), only labels while the student acts.
    ``env_config``: the env keywords the kites were made with (the teachers' depth limits)."""
    teachers = GroupTeachers(venv.unwrapped, env_config)
    starts = np.ones(venv.num_envs, dtype=bool)
    venv.reset()
    obs = venv.get_original_obs()
    xs, ys = [], []
    label = "teacher rollouts" if student is None else "student rollouts"
    for _ in tqdm(range(steps), desc=label, unit="step", disable=not progress):
        labels = teachers.act(obs, starts)
        xs.append(obs.copy())
        ys.append(labels.copy())
        if student is None:
            actions = labels
        else:
            actions, _ = student.predict(venv.normalize_obs(obs), deterministic=True)
        _, _, dones, _ = venv.step(actions)
        obs = venv.get_original_obs()
        starts = dones
    return np.concatenate(xs), np.concatenate(ys)


def dagger(venv, policy, teacher_steps: int, rounds: int, round_steps: int, epochs: int, batch_size: int,
           lr: float, seed: int, progress: bool = True, env_config: dict | None = None) -> dict:
    """Teacher rollouts, cloning, then ``rounds`` of student rollouts labelled by the teacher."""
    x, y = collect(venv, teacher_steps, progress=progress, env_config=env_config)
    fit_obs_normalizer(venv, x)
    losses = [clone(policy, venv.normalize_obs(x), y, epochs, batch_size, lr, seed, progress)]
    for r in range(rounds):
        xr, yr = collect(venv, round_steps, student=policy, progress=progress, env_config=env_config)
        x, y = np.concatenate([x, xr]), np.concatenate([y, yr])
        losses.append(clone(policy, venv.normalize_obs(x), y, epochs, batch_size, lr, seed + r + 1, progress))
    return {"samples": int(len(x)), "rounds": rounds, "mse": losses}


def fit_obs_normalizer(vec_normalize, obs: np.ndarray) -> None:
    """Set a VecNormalize's observation statistics to those of the teacher's data."""
    rms = vec_normalize.obs_rms
    rms.mean = obs.mean(axis=0).astype(np.float64)
    rms.var = obs.var(axis=0).astype(np.float64) + 1e-8
    rms.count = float(len(obs))


def clone(policy, obs_norm: np.ndarray, actions: np.ndarray, epochs: int = 10, batch_size: int = 2048,
          lr: float = 1e-3, seed: int = 0, progress: bool = True) -> float:
    """Fit the policy's action mean to the teacher's actions (MSE); returns the final loss."""
    gen = torch.Generator().manual_seed(seed)
    x = torch.as_tensor(obs_norm, dtype=torch.float32)
    y = torch.as_tensor(np.clip(actions, -1.0, 1.0), dtype=torch.float32)
    params = list(policy.mlp_extractor.policy_net.parameters()) + list(policy.action_net.parameters())
    opt = torch.optim.Adam(params, lr=lr)
    loss = torch.tensor(0.0)
    for _ in tqdm(range(epochs), desc="behaviour cloning", unit="epoch", disable=not progress):
        perm = torch.randperm(len(x), generator=gen)
        for i in range(0, len(x), batch_size):
            idx = perm[i:i + batch_size]
            mean = policy.get_distribution(x[idx]).distribution.mean
            loss = torch.mean((mean - y[idx]) ** 2)
            opt.zero_grad()
            loss.backward()
            opt.step()
    return float(loss.detach())

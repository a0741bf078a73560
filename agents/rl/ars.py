"""Augmented Random Search over the native vector env: every candidate of an iteration at once.

sb3-contrib's :class:`~sb3_contrib.ARS` (Mania et al. 2018, V2-t: observation normalisation, the
top ``n_top`` directions, the step scaled by the returns' standard deviation) evaluates its
``2 n_delta`` candidate policies one after the other through ``evaluate_policy``. Here they fly
together: the training VecEnv holds ``2 n_delta`` kites per evaluation episode (kite ``j`` flies
candidate ``j % (2 n_delta)`` in episode ``j // (2 n_delta)``), the candidates' networks run as one
batched forward pass (``torch.func.vmap`` over their weights), and one compiled vector step moves
every kite. All candidates of an iteration fly the same scenarios (common random numbers: kite
``j`` is reset with the iteration's seed of its episode, drawn from the run's seed), so the
difference of a +delta and a -delta return measures the policies, not the flows. The update is
sb3-contrib's, unchanged.

Training stops when a callback's ``on_step`` returns False (a wall-clock budget), after the
iteration in flight: an update needs the whole returns of every candidate.
"""

from __future__ import annotations

import numpy as np
import torch as th
from sb3_contrib import ARS
from stable_baselines3.common.callbacks import BaseCallback


class VectorARS(ARS):
    """ARS whose candidates fly side by side on one VecEnv of ``2 n_delta x n_eval_episodes`` kites
    (see the module docstring); ``n_eval_episodes`` follows from the env's size."""

    def _setup_model(self) -> None:
        super()._setup_model()
        n = self.env.num_envs if self.env is not None else self.pop_size
        if n % self.pop_size:
            raise ValueError(f"ars: the training env's {n} kites are not a multiple of the {self.pop_size} candidates "
                             "(2 n_delta): give each design's kites per candidate")
        self.n_eval_episodes = n // self.pop_size
        self._shapes = [(name, p.shape, p.numel()) for name, p in self.policy.action_net.named_parameters()]
        if sum(k for _, _, k in self._shapes) != self.n_params:
            raise ValueError("ars: every policy parameter must be in its action_net (no features extractor weights)")
        self._continue_training = True

    def _candidate_params(self, weights: th.Tensor) -> dict[str, th.Tensor]:
        """Per-candidate parameters ``(pop, *shape)`` from the flat candidate weights ``(pop, n_params)``."""
        out, i = {}, 0
        for name, shape, k in self._shapes:
            out[name] = weights[:, i:i + k].reshape(weights.shape[0], *shape)
            i += k
        return out

    def candidate_actions(self, weights: th.Tensor, obs: np.ndarray) -> np.ndarray:
        """Actions ``(n_kites, act_dim)`` of kite ``j`` under candidate ``j % pop`` for normalised
        observations ``(n_kites, obs_dim)``: one vmapped forward pass, clipped as ARSPolicy's
        ``predict`` clips an unsquashed output (a squashed one is inside already)."""
        pop = self.pop_size
        net = self.policy.action_net
        x = th.as_tensor(obs, dtype=th.float32).reshape(-1, pop, obs.shape[1]).transpose(0, 1)    # (pop, E, d)

        def one(params, xs):
            return th.func.functional_call(net, params, (xs,))

        y = th.func.vmap(one)(self._candidate_params(weights), x)                                # (pop, E, a)
        low, high = self.action_space.low, self.action_space.high
        return np.clip(y.transpose(0, 1).reshape(obs.shape[0], -1).cpu().numpy(), low, high)

    def episode_seeds(self) -> list[int]:
        """The scenario seed of each evaluation episode of this iteration (from the run's seed and
        the iteration number)."""
        ss = np.random.SeedSequence([int(self.seed or 0), int(self._n_updates)])
        return [int(s) for s in ss.generate_state(self.n_eval_episodes, dtype=np.uint32)]

    def evaluate_candidates(self, candidate_weights: th.Tensor, callback: BaseCallback, async_eval) -> th.Tensor:
        if async_eval is not None:
            raise ValueError("VectorARS: the candidates fly together on the vector env; async_eval does not apply")
        pop = self.pop_size
        n = self.env.num_envs
        seeds = self.episode_seeds()
        self.env.unwrapped.seed_kites([seeds[j // pop] for j in range(n)])
        self.ep_info_buffer = []
        callback.on_rollout_start()
        obs = self.env.reset()
        alive = np.ones(n, dtype=bool)
        returns = np.zeros(n)
        lengths = np.zeros(n, dtype=np.int64)
        while alive.any():
            actions = self.candidate_actions(candidate_weights, obs)
            obs, rewards, dones, _ = self.env.step(actions)
            returns += np.where(alive, rewards, 0.0)
            lengths += alive
            self.num_timesteps += int(alive.sum())
            alive &= ~dones
            if not callback.on_step():
                self._continue_training = False       # finish the iteration: the update needs whole returns
        self._mimic_monitor_wrapper(returns, lengths)
        callback.on_rollout_end()
        per_candidate = (returns + self.alive_bonus_offset * lengths).reshape(-1, pop).sum(axis=0)
        return th.as_tensor(per_candidate, dtype=th.float32, device=self.device)

    def set_parameters(self, load_path_or_dict, exact_match: bool = True, device="auto") -> None:
        """Load the policy and let the search continue from it (the base class leaves the search's
        weights at their initial values, so a resumed run would restart from zero)."""
        super().set_parameters(load_path_or_dict, exact_match=exact_match, device=device)
        self.weights = th.nn.utils.parameters_to_vector(self.policy.parameters()).detach()

    def learn(self, total_timesteps: int, callback=None, log_interval: int = 1, tb_log_name: str = "ARS",
              reset_num_timesteps: bool = True, async_eval=None, progress_bar: bool = False):
        """ARS's loop, which also ends when a callback asked to stop (see the module docstring)."""
        total_steps, callback = self._setup_learn(total_timesteps, callback, reset_num_timesteps, tb_log_name,
                                                  progress_bar)
        callback.on_training_start(locals(), globals())
        self._continue_training = True
        while self.num_timesteps < total_steps and self._continue_training:
            self._update_current_progress_remaining(self.num_timesteps, total_timesteps)
            self._do_one_update(callback, async_eval)
            if log_interval is not None and self._n_updates % log_interval == 0:
                self.dump_logs()
        callback.on_training_end()
        return self

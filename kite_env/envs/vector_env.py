"""``TidalKiteVectorEnv``: N kites stepped in one call of the compiled core (no loop over kites)."""

from __future__ import annotations

import gymnasium as gym
import numba
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from kite_env.envs.batch import KiteBatch, episode_length_kwargs
from kite_env.envs.layout import END_NONE
from kite_env.envs.render import Renderer
from kite_env.envs.tidal_kite_env import check_action, observation_space


class TidalKiteVectorEnv(VectorEnv):
    """A native vector env of ``TidalKite-v1`` (or any registered id): the same observations, rewards, infos and episode
    ends as N single envs seeded ``seed, seed + 1, ...`` (each kite draws its scenarios from its
    own generator), stepped in one call of the compiled kernel. All kites share one design; flows are
    per kite.

    Arguments: ``num_envs``; ``autoreset_mode``: ``NEXT_STEP`` (the default), ``SAME_STEP`` (with
    ``info["final_obs"]`` and ``info["final_info"]`` for the kites that ended) or ``DISABLED`` (the
    caller resets the kites that ended with ``reset(options={"reset_mask": mask})``; stepping one
    before raises ``gymnasium.error.ResetNeeded``); ``max_episode_steps`` (as ``gymnasium.make_vec``
    passes it: ``episode_length_s`` in control periods); ``num_threads`` (default 1): the numba
    threads a step may use, at most numba's ``NUMBA_NUM_THREADS`` (one thread runs the serial
    kernel; more run the parallel one from ``PARALLEL_FROM`` kites on, whose threads wait on one
    another when another process holds a core, so more threads pay only on cores that are free;
    the results are the same bits either way); every keyword of
    :class:`~kite_env.envs.tidal_kite_env.TidalKiteEnv`. ``reset(options={"reset_mask": mask, ...})`` resets the
    kites of the mask only; ``options["design"]`` needs every kite reset and is flown until the next
    ``reset()`` without one that resets every kite (autoresets and partial resets keep it: the kites
    share one design), which goes back to the constructor's.
    ``render()`` gives one frame per kite. Copies and pickles continue exactly as the original.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10, "autoreset_mode": AutoresetMode.NEXT_STEP}
    PARALLEL_FROM = 8          # fewer kites than this: the serial kernel (thread start-up costs more)

    def __init__(self, num_envs: int = 1, autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
                 render_mode: str | None = None, max_episode_steps: int | None = None, num_threads: int = 1,
                 **kwargs):
        self._renderer = None        # first: gymnasium's __del__ closes even an env refused below
        mode = _autoreset_mode(autoreset_mode)
        self.num_threads = check_num_threads(num_threads)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: {render_mode!r} is not one of {self.metadata['render_modes']}")
        self.batch = KiteBatch(num_envs, **episode_length_kwargs(kwargs, max_episode_steps))
        self.num_envs = self.batch.n
        self.autoreset_mode = mode
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "autoreset_mode": mode, "render_fps": int(round(1.0 / self.batch.dt))}
        self.single_observation_space = observation_space(self.batch.obs_size)
        self.single_action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._needs_reset = np.zeros(self.num_envs, dtype=np.bool_)
        self._pending = False               # any of _needs_reset (kept as a bool: a step where none ended is the rule)
        self._fast_shapes = ((self.num_envs, 1), (self.num_envs,))
        self._ready = False

    def __getstate__(self):
        return {**self.__dict__, "_renderer": None}

    @property
    def max_episode_steps(self) -> int:
        return self.batch.max_steps

    def reset(self, *, seed: int | list | None = None, options: dict | None = None):
        super().reset(seed=seed if isinstance(seed, int) else None)
        n = self.num_envs
        if seed is None:
            seeds = [None] * n
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed: expected {n} seeds, got {len(seeds)}")
        options = dict(options or {})
        mask = np.asarray(options.pop("reset_mask", np.ones(n, dtype=np.bool_)), dtype=np.bool_)
        if mask.shape != (n,):
            raise ValueError(f"reset_mask: expected shape ({n},), got {mask.shape}")
        if "design" in options:
            if not mask.all():
                raise ValueError("reset options design: a new design rebuilds every kite; reset them all "
                                 "(no reset_mask, or one that is all True)")
            self.batch.fly_design(options["design"])
        elif mask.all():
            self.batch.fly_design(None)          # the kites share one design: only a full reset goes back
        for i in np.flatnonzero(mask):
            if seeds[i] is not None or self._rngs[i] is None:
                self._rngs[i], _ = seeding.np_random(seeds[i])
            self.batch.reset_kite(int(i), self._rngs[i], options)
        self._needs_reset[mask] = False
        self._pending = bool(self._needs_reset.any())
        self._ready = all(f is not None for f in self.batch.flows)
        return self.batch.obs.copy(), self.batch.infos()

    def step(self, actions):
        if not self._ready:
            raise gym.error.ResetNeeded("call reset() before step()")
        b = self.batch
        mode = self.autoreset_mode
        if mode is AutoresetMode.DISABLED and self._pending:
            check_action(actions, self.num_envs)           # a bad action is named first
            raise gym.error.ResetNeeded(f"autoreset_mode DISABLED: kites {np.flatnonzero(self._needs_reset).tolist()} "
                                        "ended; reset them with reset(options={'reset_mask': mask}) first")
        if type(actions) is np.ndarray and actions.dtype in _FAST_DTYPES and actions.shape in self._fast_shapes:
            a = actions.astype(np.float64).reshape(self.num_envs)    # the kernel clips and checks finiteness
        else:
            a = check_action(actions, self.num_envs)
        try:
            if self.num_threads == 1 or self.num_envs < self.PARALLEL_FROM:
                ended = b.step(a, parallel=False)
            else:
                caller_threads = numba.get_num_threads()
                numba.set_num_threads(self.num_threads)
                try:
                    ended = b.step(a, parallel=True)
                finally:
                    numba.set_num_threads(caller_threads)
        except ValueError:
            check_action(actions, self.num_envs)           # the action's own message (no kite moved)
            raise
        rewards = b.rewards.copy()
        terminated = b.ends != END_NONE
        truncated = b.truncs.copy()
        if mode is AutoresetMode.NEXT_STEP and self._pending:
            # the kites that ended at the last step start their next episode at this one
            reset_idx = np.flatnonzero(self._needs_reset)
            for i in reset_idx:
                b.reset_kite(int(i), self._rngs[i])
            rewards[reset_idx] = 0.0
            terminated[reset_idx] = False
            truncated[reset_idx] = False
            infos = b.infos()
            self._set_needs_reset(terminated | truncated)
        elif mode is AutoresetMode.SAME_STEP and ended:
            infos = b.infos()
            ended_idx = np.flatnonzero(terminated | truncated)
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in ended_idx:
                final_obs[i] = b.obs[i].copy()
            final_info = infos                 # fresh arrays: the resets below write only the batch
            mask = np.zeros(self.num_envs, dtype=np.bool_)
            mask[ended_idx] = True
            for i in ended_idx:
                b.reset_kite(int(i), self._rngs[i])
            infos = b.infos()
            infos.update({"final_obs": final_obs, "_final_obs": mask, "final_info": final_info,
                          "_final_info": mask})
        else:
            infos = b.infos(any_ended=ended > 0)
            if ended and mode is not AutoresetMode.SAME_STEP:
                self._set_needs_reset(terminated | truncated)
        return b.obs.copy(), rewards, terminated, truncated, infos

    def _set_needs_reset(self, mask: np.ndarray) -> None:
        """The kites whose episodes ended (reset at the next step, or by the caller), and whether any did."""
        self._needs_reset = mask
        self._pending = bool(mask.any())

    def render(self):
        """A tuple of one ``rgb_array`` frame per kite (gymnasium's convention for vector envs)."""
        if self.render_mode is None:
            gym.logger.warn("render() without a render_mode: pass render_mode='rgb_array' to the vector env")
            return None
        if self._renderer is None:

            self._renderer = Renderer(self.batch, "rgb_array")
        return tuple(self._renderer.render(i) for i in range(self.num_envs))

    def close_extras(self, **kwargs):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


_FAST_DTYPES = (np.dtype(np.float32), np.dtype(np.float64))     # actions taken without check_action's copies


def check_num_threads(value) -> int:
    """``value`` as a thread count in [1, NUMBA_NUM_THREADS], or a ``ValueError`` saying so."""
    most = numba.config.NUMBA_NUM_THREADS
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 1 <= value <= most:
        raise ValueError(f"num_threads: an integer in [1, {most}] (numba's NUMBA_NUM_THREADS), got {value!r}")
    return int(value)


def _autoreset_mode(value) -> AutoresetMode:
    """An AutoresetMode from itself, its value ("NextStep") or its name in any case ("next_step")."""
    for mode in AutoresetMode:
        if value is mode or value == mode.value or str(value).upper() == mode.name:
            return mode
    raise ValueError(f"autoreset_mode: {value!r} is not one of {[m.name.lower() for m in AutoresetMode]}")

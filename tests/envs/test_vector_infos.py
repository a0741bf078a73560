"""The vector env's infos, key by key, against single envs over episodes that end: the step skips
the end reasons' lookups when no episode ended, and this checks that every step where one did
still reports it (terminations, truncations, the reset's infos after them)."""

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from kite_env import TidalKiteEnv, TidalKiteVectorEnv

ENDS = {"time_limit": {"episode_length_s": 2.0},                            # truncated at step 20
        "stall": {"stall": {"speed_ratio": 100.0, "time_s": 1.0}}}          # every kite stalls: step 10


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.DISABLED])
@pytest.mark.parametrize("end", sorted(ENDS))
def test_every_info_key_is_the_single_envs_through_truncations_and_terminations(mode, end):
    """Three kites whose episodes end (truncated after 2 s, or terminated by a stall that every kite
    is in): at each step every key of the vector infos equals the single env's value, and every
    mask is all True."""
    n, steps = 3, 45
    kwargs = ENDS[end]
    vec = TidalKiteVectorEnv(num_envs=n, autoreset_mode=mode, **kwargs)
    singles = [TidalKiteEnv(**kwargs) for _ in range(n)]
    vec.reset(seed=7)
    for i, e in enumerate(singles):
        e.reset(seed=7 + i)
    rudder = np.array([[1.0], [-1.0], [0.3]], dtype=np.float32)
    pending = np.zeros(n, dtype=bool)
    reasons = set()
    for _ in range(steps):
        if mode == AutoresetMode.DISABLED and pending.any():
            _, infos = vec.reset(options={"reset_mask": pending})
            for i in np.flatnonzero(pending):
                singles[i].reset()
        _, _, terminated, truncated, infos = vec.step(rudder)
        for i, e in enumerate(singles):
            if mode == AutoresetMode.NEXT_STEP and pending[i]:
                _, info = e.reset()
            else:
                _, _, _, _, info = e.step(rudder[i])
            for key, value in info.items():
                assert infos[key][i] == value, key
                assert infos[f"_{key}"].all(), key
            reasons.update((info["termination_reason"], info["truncation_reason"]))
        pending = terminated | truncated
    assert end in reasons

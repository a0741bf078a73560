"""The observation's delay (``observation.delay_steps``, :doc:`/environment`): what a policy sees
is the measurement of ``k`` control periods before, as a controller whose sensors, filters and
telemetry take that long would see it.

The env's kernels measure as they always do; each kite's measurements go into a ring of
:data:`DELAY_STEPS_MAX` + 1 slots, from which the one of ``k`` steps before is handed out. At the
reset every slot holds the reset's measurement, so for the first ``k`` steps the kite sees its
reset observation (a sensor that has nothing newer). The delay draws nothing and leaves the
physics, the reward, the ends and ``info`` alone; with no kite delayed the ring is not even
allocated and the observation is the kernels' own, bit for bit.
"""

from __future__ import annotations

import numpy as np

from kite_env._config import check_number

#: the longest delay, control periods (10 s at the default 0.1-s period)
DELAY_STEPS_MAX = 100


def check_delay_steps(field: str, value) -> int:
    """``value`` as a whole number of control periods in [0, DELAY_STEPS_MAX], or a ``ValueError``
    naming ``field`` and the range."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer | float) or value != int(value):
        raise ValueError(f"{field}: expected a whole number of control periods in [0, {DELAY_STEPS_MAX}], "
                         f"got {value!r}")
    return int(check_number(field, value, 0, DELAY_STEPS_MAX))


class ObservationDelay:
    """The rings of ``n`` kites' measurements of ``obs_size`` entries, and each kite's delay."""

    def __init__(self, n: int, obs_size: int):
        self.delay_steps = np.zeros(n, dtype=np.int64)
        self.obs_size = obs_size
        self.ring: np.ndarray | None = None          # (n, DELAY_STEPS_MAX + 1, obs_size), once a kite is delayed
        self.active = False

    def start(self, i: int, delay_steps: int, obs: np.ndarray) -> None:
        """Kite ``i`` starts an episode delayed by ``delay_steps``, with its reset observation ``obs``
        (left as it is: no earlier measurement to hand out)."""
        self.delay_steps[i] = delay_steps
        if delay_steps > 0 and self.ring is None:
            self.ring = np.zeros((self.delay_steps.size, DELAY_STEPS_MAX + 1, self.obs_size), dtype=obs.dtype)
        if self.ring is not None:
            self.ring[i] = obs
        self.active = bool(self.delay_steps.any())

    def delay(self, obs: np.ndarray, steps: np.ndarray) -> None:
        """Replace each delayed kite's row of ``obs`` (the measurements after its step number
        ``steps``, a float array as the kite state holds it) by its measurement ``k`` steps before."""
        kites = np.flatnonzero(self.delay_steps)
        now = steps[kites].astype(np.int64)
        slots = DELAY_STEPS_MAX + 1
        self.ring[kites, now % slots] = obs[kites]
        obs[kites] = self.ring[kites, (now - self.delay_steps[kites]) % slots]

"""Training schedules of the run's algorithms, as picklable classes (a saved model pickles them by
this module path; loading a policy to fly it does without them, ``agents.rl.sb3.INFERENCE_OBJECTS``)."""

from __future__ import annotations

CRITIC_WARMUP_CLIP = 0.005      #: PPO's clip range while the critic warms up: the policy barely moves


class CriticWarmupClipRange:
    """PPO clip range: :data:`CRITIC_WARMUP_CLIP` for the first ``fraction`` of the run (the critic
    learns first, the warm-started policy barely moves), then ``clip``. Called like SB3's schedules,
    with the progress remaining (1 at the start, 0 at the end)."""

    def __init__(self, clip: float, fraction: float):
        self.clip, self.fraction = clip, fraction

    def __call__(self, progress_remaining: float) -> float:
        return CRITIC_WARMUP_CLIP if progress_remaining > 1.0 - self.fraction else self.clip

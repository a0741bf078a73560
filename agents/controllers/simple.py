"""Constant-rudder and random agents (references for the benchmark)."""

from __future__ import annotations

import numpy as np

from agents.base import Agent


class ConstantRudder(Agent):
    """Holds the rudder command at ``command`` (fraction of the maximum deflection)."""

    def __init__(self, command: float = 0.5):
        if not -1.0 <= float(command) <= 1.0:
            raise ValueError(f"command: {command} is outside the allowed range [-1, 1]")
        self.command = float(command)

    def act(self, obs, memory, deterministic):
        return self.command


class RandomAgent(Agent):
    """Uniform random rudder commands from its own seeded generator, each held for ``hold_steps``."""

    memory_size = 2        # current command, steps left

    def __init__(self, seed: int | None = 0, hold_steps: int = 10):
        self.rng = np.random.default_rng(seed)
        self.hold_steps = int(hold_steps)

    def act(self, obs, memory, deterministic):
        if memory[1] <= 0:
            memory[0] = self.rng.uniform(-1.0, 1.0)
            memory[1] = self.hold_steps
        memory[1] -= 1
        return float(memory[0])

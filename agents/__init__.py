"""Controllers for TidalKite-v0 behind one interface, Stable-Baselines3's ``predict``."""

from pathlib import Path

from agents.base import Agent
from agents.baseline import FigureEightController, baseline_config
from agents.simple import ConstantRudder, RandomAgent

BUILT_IN_AGENTS = ("baseline", "constant", "random")


def make_agent(name, design="deep_green", env_config: dict | None = None, **kwargs) -> Agent:
    """``baseline``, ``constant`` or ``random`` for a design (the flying square's baseline is its
    constant rudder, as its config says), or a saved policy by its path (:func:`load_policy`; the
    design does not apply)."""
    if name == "baseline":
        return FigureEightController(design, kwargs.get("config"), env_config)
    if name == "constant":
        return ConstantRudder(kwargs.get("command", 0.5))
    if name == "random":
        return RandomAgent(kwargs.get("seed", 0), kwargs.get("hold_steps", 10))
    if Path(name).exists():
        return load_policy(name)
    raise ValueError(f"agent: {name!r} is not one of {list(BUILT_IN_AGENTS)} nor an existing saved policy "
                     "(a model.zip, the folder holding one, or a checkpoint)")


def load_policy(path, device: str = "cpu"):
    """A saved SB3 model (with its VecNormalize statistics beside it) behind the same interface."""
    from agents.sb3 import load_policy as _load

    return _load(path, device=device)


__all__ = ["Agent", "FigureEightController", "ConstantRudder", "RandomAgent", "make_agent", "load_policy",
           "baseline_config", "BUILT_IN_AGENTS"]

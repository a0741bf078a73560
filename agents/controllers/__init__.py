"""Classical controllers: the figure-eight baseline, constant and random rudders, seabed parking."""

from agents.controllers.baseline import FigureEightController, baseline_config
from agents.controllers.parking import SeabedParking
from agents.controllers.simple import ConstantRudder, RandomAgent

BUILT_IN_CONTROLLERS = ("baseline", "constant", "random")


def make_controller(name: str, design="deep_green", env_config: dict | None = None, **kwargs):
    """``baseline``, ``constant`` or ``random`` for a design (the flying square's baseline is its
    constant rudder, as its config says)."""
    if name == "baseline":
        return FigureEightController(design, kwargs.get("config"), env_config)
    if name == "constant":
        return ConstantRudder(kwargs.get("command", 0.5))
    if name == "random":
        return RandomAgent(kwargs.get("seed", 0), kwargs.get("hold_steps", 10))
    raise ValueError(f"controller: {name!r} is not one of {list(BUILT_IN_CONTROLLERS)}")


__all__ = ["FigureEightController", "ConstantRudder", "RandomAgent", "SeabedParking", "baseline_config",
           "make_controller", "BUILT_IN_CONTROLLERS"]

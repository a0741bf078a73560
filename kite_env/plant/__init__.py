"""The plant: the compiled right-hand side and RK4 batched over kites (:mod:`kite_env.plant.kernel`),
its force blocks (:mod:`.forces`), the layouts of its flat vectors (:mod:`kite_env.plant.layout`), the design's
parameter vector (:mod:`.parameters`), the substep rule's measurement (:mod:`.substeps`), its
component models (rotor, tether, seabed contact), the plant object and closed-loop simulation."""

from kite_env.plant.kite_plant import FORCE_SOURCES, KitePlant, initial_state
from kite_env.plant.simulation import Trajectory, simulate

__all__ = ["KitePlant", "FORCE_SOURCES", "initial_state", "Trajectory", "simulate"]

"""kite_env: a 6-DOF simulator and Gymnasium environment of a tethered tidal-energy kite.

The physics (designs, hydrodynamics, flow, plant) knows nothing of Gymnasium; the environment
knows nothing of Stable-Baselines3. ``import kite_env`` registers ``TidalKite-v0``.
"""

from kite_env.design import KiteDesign, load_design
from kite_env.flow import SiteTable, TidalFlow
from kite_env.plant import FORCE_SOURCES, KitePlant
from kite_env.simulation import Trajectory, simulate

__all__ = ["KiteDesign", "load_design", "TidalFlow", "SiteTable", "KitePlant", "FORCE_SOURCES", "simulate",
           "Trajectory"]
__version__ = "0.1.0"

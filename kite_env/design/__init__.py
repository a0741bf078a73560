"""A kite design: validated physical parameters from ``configs/designs/`` (:func:`load_design`),
its geometry, mass properties, added mass, seabed contact points, force balance and trim."""

from kite_env.design.kite_design import (
    DampingSpec,
    DesignBasis,
    KiteDesign,
    RudderSpec,
    TetherSpec,
    TurbineSpec,
    load_design,
    load_design_basis,
    scaled_overrides,
)

__all__ = ["KiteDesign", "TetherSpec", "RudderSpec", "TurbineSpec", "DampingSpec", "DesignBasis", "load_design",
           "load_design_basis", "scaled_overrides"]

"""RK4's order in turbulent flow at the env's shortest integral length (:doc:`/physics/flow`,
:doc:`/verification`): the turbulence is a smooth function of time and place, evaluated at every
stage, so the integration keeps its fourth order through it."""

import math

import numpy as np
import pytest

from kite_env import FORCE_SOURCES, KitePlant, TidalFlow, load_design

STEPS = (0.025, 0.0125, 0.00625)      # s: RK4 substeps, each half the one before
FINEST = STEPS[-1]


def _flight(design, flow, h, x0, k0, steps):
    """States after each 0.1 s of free flight from ``x0`` at step ``k0`` in substeps of ``h``; the
    rudder follows a sine held over each 0.1 s (the same values on every grid). No seabed
    contact: RK4 loses its order at its Coulomb kink."""
    plant = KitePlant(design, flow, max_substep_s=h, forces=[f for f in FORCE_SOURCES if f != "contact"])
    x, out = x0.copy(), []
    for k in range(k0, k0 + steps):
        x = plant.step(0.1 * k, x, math.radians(10.0) * math.sin(0.03 * k), 0.1)
        out.append(x.copy())
    return np.array(out)


@pytest.fixture(scope="module")
def flights():
    """10 s of turbulent flight (L = 5 m, the env's shortest: its turbulence_time_s 5 s at 1 m/s;
    cut at the span; 10 % intensity) on three grids, and the finest's laminar twin, all from a
    state 10 s after the launch (the tether's snap taut at the launch is a kink, where RK4 loses
    its order)."""
    design = load_design("deep_green")
    flows = {ti: TidalFlow(speed=1.5, direction_deg=30.0, turbulence_intensity=ti, turbulence_length_m=5.0,
                           turbulence_cutoff_m=design.reference_span_m, turbulence_height_m=50.0,
                           water_depth_m=100.0, seed=7) for ti in (0.1, 0.0)}
    x0 = _flight(design, flows[0.1], FINEST, KitePlant(design, flows[0.1]).initial_state(50.0), 0, 100)[-1]
    runs = {h: _flight(design, flows[0.1], h, x0, 100, 100) for h in STEPS}
    return runs, _flight(design, flows[0.0], FINEST, x0, 100, 100)


@pytest.mark.parametrize("block", ["velocity", "position", "rates"])
def test_turbulent_flight_converges_at_fourth_order(flights, block):
    """Halving the substep shrinks the difference between successive grids 2^4 = 16-fold for a
    fourth-order method (the difference between h and h/2 is 15/16 of the coarser one's error):
    the observed order log2(d(h, h/2) / d(h/2, h/4)) is within 0.5 of 4 for every state block.
    A field evaluated once per substep instead of at every stage is a first-order error in the
    flow (an order near 1)."""
    runs, _ = flights
    cols = {"velocity": slice(0, 3), "position": slice(3, 6), "rates": slice(6, 9)}[block]
    d = [np.max(np.abs(runs[a][:, cols] - runs[b][:, cols])) for a, b in zip(STEPS[:-1], STEPS[1:], strict=True)]
    order = math.log2(d[0] / d[1])
    assert abs(order - 4.0) < 0.5, f"{block}: observed order {order:.2f} (differences {d[0]:.3g}, {d[1]:.3g})"


def test_the_turbulence_moves_the_kite(flights):
    """The check above is about the turbulence: it moves the kite by about a metre over the 10 s (each
    grid's difference is under a millimetre)."""
    runs, laminar = flights
    assert np.max(np.abs(runs[FINEST][:, 3:6] - laminar[:, 3:6])) > 0.5
    assert np.max(np.abs(runs[STEPS[0]][:, 3:6] - runs[FINEST][:, 3:6])) < 1e-3

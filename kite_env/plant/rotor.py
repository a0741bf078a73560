"""The turbine rotor's C_P-C_T curve, along which it sheds load above rated power (:doc:`/physics/forces`).

Actuator-disc (momentum) theory with a rotor efficiency: at axial induction ``a``

    C_T(a) = 4 a (1 - a),        C_P(a) = eta_rotor 4 a (1 - a)^2 = eta_rotor C_T(a) (1 - a),

on the disc area and the apparent flow at the hub. The design's ``(C_T, C_P)`` is its point below
rated: ``a0 = (1 - sqrt(1 - C_T)) / 2`` and ``eta_rotor = C_P / (C_T (1 - a0))`` (profile and tip
losses; 1 for an ideal rotor). Above rated the generator takes no more, so pitch or over-speed
control lowers the induction until the shaft power is ``P_rated / eta_gen``: thrust and power fall
together along the curve. ``4 a (1 - a)^2`` rises monotonically on ``0 <= a <= 1/3`` (to Betz's
``16/27`` at ``a = 1/3``), so a design point must lie there (``C_T <= 8/9``) and the induction that
gives a wanted ``g = C_P / eta_rotor`` is the cubic's root on that branch, in closed form
(the trigonometric solution of ``4 a (1 - a)^2 = g``):

    a = 4/3 sin^2(theta / 6),    theta = acos(1 - 27 g / 8),    0 <= g <= 16/27.
"""

from __future__ import annotations

import math

from numba import njit

from kite_env._numba import JIT

MAX_THRUST_COEFFICIENT = 8.0 / 9.0      # a = 1/3, the top of the curve's monotone branch


def design_point(thrust_coefficient: float, power_coefficient: float) -> tuple[float, float]:
    """``(a0, eta_rotor)`` of a design's ``(C_T, C_P)``, or a ``ValueError`` naming the field."""
    ct, cp = float(thrust_coefficient), float(power_coefficient)
    if not 0.0 < ct <= MAX_THRUST_COEFFICIENT:
        raise ValueError(f"turbine.thrust_coefficient: {ct} is outside the allowed range "
                         f"(0, {MAX_THRUST_COEFFICIENT:.4f}] (the actuator-disc curve along which the rotor "
                         "sheds load is monotone up to a = 1/3)")
    a0 = 0.5 * (1.0 - math.sqrt(1.0 - ct))
    cp_ideal = ct * (1.0 - a0)
    if not 0.0 <= cp <= cp_ideal * (1.0 + 1e-9):
        raise ValueError(f"turbine.power_coefficient: {cp} is outside the allowed range [0, {cp_ideal:.5f}] "
                         f"(momentum theory: C_P <= C_T (1 - a) = {cp_ideal:.5f} at C_T = {ct})")
    return a0, cp / cp_ideal


@njit(**JIT)
def induction_for_power_t(g):
    """The induction ``a`` in [0, 1/3] with ``4 a (1 - a)^2 = g``; ``g`` is held to [0, 16/27]."""
    c = min(max(1.0 - 3.375 * g, -1.0), 1.0)
    s = math.sin(math.acos(c) / 6.0)
    return 4.0 / 3.0 * s * s

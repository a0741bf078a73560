"""Drag of a straight tether in a current, lumped at the kite (:doc:`/physics/forces`).

A straight tether of length ``L`` runs from the swivel (at rest, ``s = 0``) to the attachment point
(``s = L``, absolute velocity ``v_att``) through a current ``v_c`` taken uniform along it (the
flow at the kite; its shear over the tether is neglected). The water passes the tether at
``s`` with ``v(s) = (s/L) v_att - v_c``, and only its part normal to the tether makes drag:
per unit length ``f(s) = -1/2 rho Cd d |v_n(s)| v_n(s)``. Lumped at the kite as the force with the
same moment about the swivel, ``F = int_0^L (s/L) f(s) ds``, i.e. with ``x = s/L`` and the normal
parts ``a`` of ``v_att`` and ``b`` of ``v_c``::

    F = -1/2 rho Cd d L I,        I = int_0^1 x |x a - b| (x a - b) dx = a J2 - b J1,
    J_n = int_0^1 x^n sqrt(Q(x)) dx,    Q = A x^2 - 2 B x + C,    A = a.a, B = a.b, C = b.b.

Closed form: with ``x = x0 + t``, ``x0 = B/A``, ``Q = A (t^2 + k^2)``, ``k^2 = (A C - B^2)/A^2``,
``S = sqrt(t^2 + k^2)`` and, over ``t`` from ``-x0`` to ``1 - x0``::

    K0 = [(t S + k^2 asinh(t/k)) / 2],   K1 = [S^3 / 3],   K2 = [t S^3/4 - k^2 t S/8 - k^4 asinh(t/k)/8],
    J1 = sqrt(A) (K1 + x0 K0),           J2 = sqrt(A) (K2 + 2 x0 K1 + x0^2 K0)

(``k^2 asinh(t/k) -> 0`` as ``k -> 0``: ``a`` parallel to ``b``, where ``|x a - b|`` is piecewise
linear). The shift cancels about ``(|b|/|a|)^2`` of the digits when the kite barely moves across
the tether, so for ``|a|^2 < SERIES_BELOW |b|^2`` the expansion of ``sqrt(Q)`` in ``u = B/C``,
``v = A/C`` (``sqrt(Q) = |b| (1 - u x + q2 x^2 + q3 x^3 + ...)``, ``q2 = (v - u^2)/2``,
``q3 = u (v - u^2)/2``) is used instead, exact to fourth order in ``|a|/|b|``::

    I = |b| [a (1/3 - u/4 + q2/5) - b (1/2 - u/3 + q2/4 + q3/5)].

Both agree with quadrature to about 1e-11 at the switch. Checks: with no current ``I = |a| a / 4``,
the 1/4 rule (``F = -1/8 rho Cd d L |a| a``); with the kite at rest ``I = -|b| b / 2``: half the
tether's drag in the current goes to the kite, half to the swivel.
"""

from __future__ import annotations

import math

from numba import njit

from kite_env._numba import JIT_INLINE

SERIES_BELOW = 1e-5          # |a|^2 / |b|^2 below which the series replaces the closed form
_K2_ZERO = 1e-20             # k^2 below this: a parallel to b (the asinh terms vanish)


@njit(**JIT_INLINE)
def _primitives(t, k2, k):
    """The antiderivatives of ``S``, ``t S``, ``t^2 S`` at ``t``."""
    s = math.sqrt(t * t + k2)
    ash = math.asinh(t / k) if k2 > _K2_ZERO else 0.0
    return (0.5 * (t * s + k2 * ash), s * s * s / 3.0,
            0.25 * t * s * s * s - 0.125 * k2 * t * s - 0.125 * k2 * k2 * ash)


@njit(**JIT_INLINE)
def drag_integral_t(a, b):
    """``I = int_0^1 x |x a - b| (x a - b) dx`` (m^2/s^2) for the 3-vectors ``a`` and ``b`` (the
    attachment's and the current's velocities normal to the tether), as a 3-tuple."""
    aa = a[0] * a[0] + a[1] * a[1] + a[2] * a[2]
    ab = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    bb = b[0] * b[0] + b[1] * b[1] + b[2] * b[2]
    if aa < SERIES_BELOW * bb:
        beta = math.sqrt(bb)
        u = ab / bb
        q2 = 0.5 * (aa / bb - u * u)
        ca = beta * (1.0 / 3.0 - 0.25 * u + 0.2 * q2)
        cb = -beta * (0.5 - u / 3.0 + 0.25 * q2 + 0.2 * u * q2)
    elif aa > 0.0:
        x0 = ab / aa
        k2 = max(bb / aa - x0 * x0, 0.0)
        k = math.sqrt(k2)
        k0_1, k1_1, k2_1 = _primitives(1.0 - x0, k2, k)
        k0_0, k1_0, k2_0 = _primitives(-x0, k2, k)
        c0, c1, c2 = k0_1 - k0_0, k1_1 - k1_0, k2_1 - k2_0
        root = math.sqrt(aa)
        ca = root * (c2 + 2.0 * x0 * c1 + x0 * x0 * c0)
        cb = -root * (c1 + x0 * c0)
    else:
        return 0.0, 0.0, 0.0
    return ca * a[0] + cb * b[0], ca * a[1] + cb * b[1], ca * a[2] + cb * b[2]

"""The response surface's basis in each fit variable (:doc:`/physics/hydrodynamics`), shared by the
fit (:mod:`kite_env.hydro.fit`) and the stored surface (:mod:`kite_env.hydro.surface`).

The fit variables are the table's conditions with the yaw rate made dimensionless, ``r b / (2 V)``
(:func:`fit_inputs`), each scaled to [-1, 1] over its envelope. Beta, speed, yaw rate and rudder
take Legendre polynomials (:func:`legendre_values`). Alpha takes them too, or, where one polynomial
cannot follow a stall (a lift peak and its fall), a cubic B-spline on uniform knots
(:func:`bspline_values`): piecewise cubic in alpha and twice continuously differentiable, so the
right-hand side stays smooth for RK4.

The alpha basis is encoded in the tensor's extent alone (what the compiled core is handed): an
alpha extent ``n0 <= 4`` is a Legendre polynomial of order ``n0 - 1``; ``n0 > 4`` is a cubic
B-spline with ``n0 - 3`` uniform segments over the alpha envelope (:func:`is_spline`). At any alpha
only four B-splines are non-zero, so a spline costs what a cubic does (:func:`evaluation_terms`).
"""

from __future__ import annotations

import numpy as np

FIT_VARIABLES = ("alpha_rad", "beta_rad", "speed_m_s", "yaw_rate_hat", "rudder_rad")
MAX_ORDER = 5                 # Legendre order of beta, speed, yaw rate and rudder
ALPHA_LEGENDRE = 3            # alpha: Legendre up to this order; an order o above it is a cubic
MAX_ALPHA_SEGMENTS = 20       # B-spline of o - 2 segments (at most this many)
BASIS_SLOTS = 20              #: scratch floats for the five inputs' basis values (kite_env.plant.kernel.work_size's)


def legendre_values(s: np.ndarray, order: int = MAX_ORDER) -> np.ndarray:
    """``P_0..P_order`` at ``s`` in [-1, 1], shape ``s.shape + (order + 1,)``."""
    s = np.asarray(s, dtype=float)
    out = [np.ones_like(s), s]
    for n in range(1, order):
        out.append(((2 * n + 1) * s * out[n] - n * out[n - 1]) / (n + 1))
    return np.stack(out[: order + 1], -1)


def is_spline(n_alpha: int) -> bool:
    """Whether an alpha extent of the tensor is a cubic B-spline (else a Legendre polynomial)."""
    return n_alpha > ALPHA_LEGENDRE + 1


def basis_slots(extents) -> int:
    """Scratch floats the compiled evaluation keeps the basis values in: each input's extent, four
    for a spline alpha (its non-zero B-splines); at most :data:`BASIS_SLOTS`."""
    n = [int(e) for e in extents]
    return min(n[0], ALPHA_LEGENDRE + 1) + sum(n[1:])


def bspline_values(s: np.ndarray, n_segments: int) -> np.ndarray:
    """Uniform cubic B-splines on ``n_segments`` equal segments of [-1, 1], shape ``s.shape +
    (n_segments + 3,)``; ``s`` is clipped to [-1, 1]. Spline ``i`` is non-zero on segments
    ``i - 3 .. i``; on segment ``j`` at local coordinate ``t`` in [0, 1] splines ``j .. j+3`` take
    ``(1-t)^3/6, (3t^3 - 6t^2 + 4)/6, (-3t^3 + 3t^2 + 3t + 1)/6, t^3/6``."""
    s = np.clip(np.asarray(s, dtype=float), -1.0, 1.0)
    u = 0.5 * (s + 1.0) * n_segments
    j = np.minimum(np.floor(u).astype(np.int64), n_segments - 1)
    t = u - j
    out = np.zeros(s.shape + (n_segments + 3,))
    pieces = ((1.0 - t) ** 3 / 6.0, (3.0 * t**3 - 6.0 * t**2 + 4.0) / 6.0,
              (-3.0 * t**3 + 3.0 * t**2 + 3.0 * t + 1.0) / 6.0, t**3 / 6.0)
    for k, piece in enumerate(pieces):
        np.put_along_axis(out, (j + k)[..., None], piece[..., None], axis=-1)
    return out


def evaluation_terms(extents) -> int:
    """Multiply-adds per coefficient of :func:`~kite_env.hydro.surface.surface_eval_t` for a tensor
    of these extents: four alpha B-splines are non-zero at any alpha, however many there are."""
    n = [int(e) for e in extents]
    return min(n[0], ALPHA_LEGENDRE + 1) * int(np.prod(n[1:]))


def fit_inputs(inputs: np.ndarray, span_m: float) -> np.ndarray:
    """Table conditions to fit variables: the yaw rate made dimensionless, ``r b / (2 V)``."""
    x = np.array(inputs, dtype=float)
    x[:, 3] = inputs[:, 3] * span_m / (2.0 * inputs[:, 2])
    return x


def distinct_levels(x: np.ndarray) -> list[int]:
    """Number of distinct values of each column (to 1e-9 of its range)."""
    out = []
    for col in x.T:
        span = float(np.ptp(col)) or 1.0
        out.append(len(np.unique(np.round(col / (span * 1e-9)))))
    return out


def max_alpha_order(alpha_levels: int, max_order: int = ALPHA_LEGENDRE) -> int:
    """Highest alpha order a table's alpha levels identify: a Legendre order up to ``levels - 1``
    (at most ``max_order``), then cubic splines with at least two table levels per segment."""
    legendre = min(max_order, alpha_levels - 1)
    segments = min(MAX_ALPHA_SEGMENTS, (alpha_levels - 1) // 2)
    return max(legendre, segments + 2) if segments >= 2 and legendre == ALPHA_LEGENDRE else legendre

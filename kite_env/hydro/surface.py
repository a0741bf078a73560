"""The stored response surface and its compiled evaluation (:doc:`/physics/hydrodynamics`).

:class:`ResponseSurface` is a fit (:func:`kite_env.hydro.fit.fit_response_surface`) as one dense
coefficient tensor over the per-input orders (zeros where parity or selection dropped a term), in
the basis of :mod:`kite_env.hydro.basis`. It is evaluated by :func:`surface_eval_t`: the basis
values multiplied out once into weights shared by all six coefficients, then contiguous dot
products. Inputs outside the envelope are clamped and the clamp is reported; beyond the table's
alpha the kite goes over to a flat plate with slopes matched at the edge (:func:`beyond_table_alpha_t`),
beyond its sideslip the wing's lift falls with the flow normal to the span
(:func:`beyond_table_beta_t`, :doc:`/physics/stall`). The
rudder's angle of attack from the local flow (:func:`rudder_angle_of_attack_t`) is the fifth
input of a table in the rudder's angle of attack.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from kite_env._config import check_number
from kite_env._numba import JIT, JIT_BORROW, JIT_INLINE
from kite_env._numba.simd import LANES, weighted_rows
from kite_env.hydro.basis import (
    ALPHA_LEGENDRE,
    BASIS_SLOTS,
    FIT_VARIABLES,
    MAX_ALPHA_SEGMENTS,
    MAX_ORDER,
    basis_slots,
    distinct_levels,
    evaluation_terms,
    fit_inputs,
    is_spline,
    legendre_values,
    max_alpha_order,
)
from kite_env.hydro.table import COEFFICIENTS, CoefficientTable


@dataclass(frozen=True)
class ResponseSurface:
    """A fitted surface: ``coef (6, n_terms)`` over the dense tensor basis of ``shape``; ``rows
    (n_terms, LANES)`` holds the same coefficients a term to a row with two zero lanes, the layout
    the compiled evaluation reads (:func:`surface_eval_t`)."""

    envelope: np.ndarray          # (5, 2) low/high of each fit variable
    shape: tuple[int, ...]        # dense tensor shape, orders + 1
    coef: np.ndarray              # (6, prod(shape)), C order over the tensor indices
    orders: dict                  # coefficient name -> orders of its own fit
    report: dict                  # coefficient name -> {"r2", "rms", "press_rms", "n_terms"}
    span_m: float
    rudder_input: str = "deflection"
    table_sha256: str = ""
    table: CoefficientTable | None = None
    fit_options: dict = field(default_factory=dict)   # the fit's tol, max_terms, max_order (to refit alike)

    def __post_init__(self):
        env = np.array(self.envelope, dtype=float)
        if env.shape != (5, 2) or not np.all(np.isfinite(env)) or np.any(env[:, 1] <= env[:, 0]):
            raise ValueError(f"hydro.envelope: expected 5 finite [low, high] pairs with high > low, got {env.tolist()}")
        coef = np.ascontiguousarray(self.coef, dtype=float)
        if coef.shape != (6, int(np.prod(self.shape))):
            raise ValueError(f"hydro.coefficients: expected shape (6, {int(np.prod(self.shape))}), got {coef.shape}")
        if not np.all(np.isfinite(coef)):
            raise ValueError("hydro.coefficients: every coefficient must be finite")
        if len(self.shape) != 5 or any(s < 1 or s > MAX_ORDER + 1 for s in self.shape[1:]) \
                or not 1 <= self.shape[0] <= MAX_ALPHA_SEGMENTS + 3 or basis_slots(self.shape) > BASIS_SLOTS:
            raise ValueError(f"hydro.shape: five extents (orders + 1), alpha's in [1, {MAX_ALPHA_SEGMENTS + 3}] "
                             f"(above {ALPHA_LEGENDRE + 1} a cubic spline), the others in [1, {MAX_ORDER + 1}], "
                             f"with at most {BASIS_SLOTS} basis values (a spline alpha counts 4); got {self.shape}")
        rows = np.zeros((coef.shape[1], LANES))
        rows[:, :6] = coef.T
        for a in (env, coef, rows):
            a.setflags(write=False)
        object.__setattr__(self, "envelope", env)
        object.__setattr__(self, "coef", coef)
        object.__setattr__(self, "rows", rows)

    def coefficients(self, alpha, beta, speed, yaw_rate, rudder, return_clamped: bool = False):
        """``[CD, CL, CSF, Croll, Cpitch, Cyaw]`` along the last axis; inputs broadcast.

        ``rudder`` is the table's fifth parameter (:attr:`rudder_input`). A non-finite input is a
        ``ValueError`` naming it.
        """
        a, b, v, r, d = np.broadcast_arrays(*(np.asarray(x, dtype=float)
                                              for x in (alpha, beta, speed, yaw_rate, rudder)))
        out = np.empty(a.shape + (6,))
        clamped = np.empty(a.shape, dtype=np.bool_)
        non_finite = np.empty(a.size, dtype=np.int64)
        surface_eval_many(self.rows, np.array(self.shape, dtype=np.int64), self.envelope, self.span_m,
                           a.ravel(), b.ravel(), v.ravel(), r.ravel(), d.ravel(),
                           out.reshape(-1, 6), clamped.reshape(-1), non_finite)
        bad = np.flatnonzero(non_finite >= 0)
        if bad.size:
            raise ValueError(f"{SURFACE_INPUTS[non_finite[bad[0]]]}: must be finite (a response surface input), "
                             f"got a non-finite value at {bad.size} of {a.size} points, first at flat index {bad[0]}")
        return (out, clamped) if return_clamped else out

    def with_rudder_scale(self, factor: float) -> ResponseSurface:
        """The surface of a kite whose rudder is ``factor`` times as large (an area ratio): every
        coefficient's rudder increment ``C(x, rudder) - C(x, 0)`` times ``factor``, the rest (the
        kite at zero rudder input) unchanged. A rudder of another area at the same deflection
        makes its lift in proportion to its area, the fin's own weathercock unchanged (for a table
        in the rudder's angle of attack, whose input carries sideslip and yaw rate, the fin's
        whole lift scales). In the dense Legendre tensor, whose last axis is the rudder input,
        ``C(x, 0)`` is that axis contracted with ``P_j(s_0)`` at the scaled zero ``s_0``: the
        orders ``j >= 1`` scale by ``factor`` and the order 0 gains ``(1 - factor) C(x, 0)``.
        """
        factor = check_number("rudder area ratio", factor, 0.0, 100.0)
        lo, hi = self.envelope[4]
        s0 = min(max(2.0 * (0.0 - lo) / (hi - lo) - 1.0, -1.0), 1.0)
        p0 = legendre_values(np.array(s0))[: self.shape[4]]
        c = self.coef.reshape(6, -1, self.shape[4])
        scaled = factor * c
        scaled[:, :, 0] += (1.0 - factor) * (c @ p0)
        return dataclasses.replace(self, coef=scaled.reshape(6, -1))

    def lift_maximum(self, speed: float, n: int = 2001) -> tuple[float, float]:
        """``(alpha, CL)`` of the largest lift over the alpha envelope at zero sideslip, yaw rate and
        rudder (a grid of ``n`` angles refined by a parabola through the largest three)."""
        alpha = np.linspace(*self.envelope[0], n)
        cl = self.coefficients(alpha, 0.0, speed, 0.0, 0.0)[:, 1]
        k = int(np.argmax(cl))
        if 0 < k < n - 1:
            y0, y1, y2 = cl[k - 1:k + 2]
            shift = 0.5 * (y0 - y2) / (y0 - 2.0 * y1 + y2)
            a = float(alpha[k] + shift * (alpha[1] - alpha[0]))
            return a, float(self.coefficients(a, 0.0, speed, 0.0, 0.0)[1])
        return float(alpha[k]), float(cl[k])

    @property
    def alpha_segments(self) -> int:
        """Segments of the cubic spline in alpha; 0 where alpha is a polynomial."""
        return self.shape[0] - 3 if is_spline(self.shape[0]) else 0

    @property
    def evaluation_terms(self) -> int:
        """Multiply-adds per coefficient of one evaluation (:func:`evaluation_terms`)."""
        return evaluation_terms(self.shape)

    @property
    def report_table(self) -> str:
        alpha = (f"alpha a cubic spline of {self.alpha_segments} segments (order {self.shape[0] - 1})"
                 if self.alpha_segments else "alpha a polynomial")
        rows = [f"{alpha}; {self.evaluation_terms} terms evaluated of {self.coef.shape[1]} stored", "",
                "| coefficient | R^2 | RMS | LOO RMS | orders (alpha, beta, V, r b/2V, rudder) | terms |",
                "|---|---|---|---|---|---|"]
        for name in COEFFICIENTS:
            r = self.report[name]
            rows.append(f"| {name} | {r['r2']:.5f} | {r['rms']:.3g} | {r['press_rms']:.3g} | "
                        f"{tuple(self.orders[name])} | {r['n_terms']} |")
        return "\n".join(rows)

    def to_json(self) -> dict:
        return {
            "format": "kite_env response surface 1",
            "variables": list(FIT_VARIABLES),
            "coefficients_order": list(COEFFICIENTS),
            "envelope": self.envelope.tolist(),
            "shape": list(self.shape),
            "orders": {k: list(v) for k, v in self.orders.items()},
            "report": self.report,
            "span_m": self.span_m,
            "rudder_input": self.rudder_input,
            "table_sha256": self.table_sha256,
            "fit_options": self.fit_options,
            "coef": self.coef.tolist(),
            "written": _dt.date.today().isoformat(),
        }

    @classmethod
    def from_json(cls, data: dict, table: CoefficientTable | None = None) -> ResponseSurface:
        try:
            surface = cls(np.array(data["envelope"]), tuple(data["shape"]), np.array(data["coef"]),
                          {k: tuple(v) for k, v in data["orders"].items()}, data["report"],
                          float(data["span_m"]), data.get("rudder_input", "deflection"),
                          data.get("table_sha256", ""), table, dict(data.get("fit_options", {})))
        except KeyError as e:
            raise ValueError(f"hydro fit: missing field {e.args[0]!r}") from None
        if table is not None:
            levels = distinct_levels(fit_inputs(table.to_body_frame().inputs, surface.span_m))
            for name, orders in surface.orders.items():
                for var, o, n in zip(FIT_VARIABLES, orders, levels, strict=True):
                    if o > n - 1:
                        raise ValueError(f"hydro fit {name}: order {o} in {var} needs at least {o + 1} "
                                         f"distinct levels in the table, which has {n}")
                if orders[0] > max_alpha_order(levels[0]):
                    raise ValueError(f"hydro fit {name}: a spline of {orders[0] - 2} segments in alpha needs "
                                     f"at least {2 * (orders[0] - 2) + 1} distinct alpha levels, the table has "
                                     f"{levels[0]}")
        return surface


ENVELOPE_TOLERANCE = 1e-8         # of an input's range


@njit(**JIT)
def _scale(x, lo, hi):
    """``x`` scaled to [-1, 1] over ``[lo, hi]`` and clamped, and whether it was outside. Within
    ``ENVELOPE_TOLERANCE`` of the range past an edge counts as inside: the table stores its levels
    to nine significant digits, so a rudder at its full deflection, the table's own last level,
    would otherwise be outside."""
    s = 2.0 * (x - lo) / (hi - lo) - 1.0
    if s < -1.0:
        return -1.0, s < -1.0 - 2.0 * ENVELOPE_TOLERANCE
    if s > 1.0:
        return 1.0, s > 1.0 + 2.0 * ENVELOPE_TOLERANCE
    return s, False


SURFACE_INPUTS = ("alpha", "beta", "speed", "yaw_rate", "rudder")   # surface_eval_t's, in its order


@njit(**JIT_BORROW)
def surface_eval_t(rows, shape, envelope, span_m, alpha, beta, speed, yaw_rate, rudder, scratch):
    """The six coefficients, an envelope-clamp flag and the index (in ``SURFACE_INPUTS``) of the
    first non-finite input, -1 if none; a pure function of arrays. A compiled kernel cannot raise,
    so a non-finite input returns NaN coefficients and its index before it reaches the spline's
    segment index (``int(nan)`` is INT64_MIN), for the Python side to name.

    Inside the table this is ``_table_eval_t``. Beyond the table's alpha, lift, drag and pitch
    come from :func:`beyond_table_alpha_t` with the edge's values and its one-sided slopes; beyond
    its sideslip, the wing's lift falls with the flow normal to the span (:func:`beyond_table_beta_t`).
    """
    inputs = (alpha, beta, speed, yaw_rate, rudder)
    for k in range(5):
        if not math.isfinite(inputs[k]):
            return math.nan, math.nan, math.nan, math.nan, math.nan, math.nan, False, k
    y0, y1, y2, y3, y4, y5, clamped = _table_eval_t(rows, shape, envelope, span_m, alpha, beta, speed, yaw_rate,
                                                    rudder, scratch)
    lo, hi = envelope[0, 0], envelope[0, 1]
    if alpha > hi or alpha < lo:
        edge = hi if alpha > hi else lo
        step = EDGE_SLOPE_STEP_RAD if alpha > hi else -EDGE_SLOPE_STEP_RAD
        z0, z1, _, _, z4, _, _ = _table_eval_t(rows, shape, envelope, span_m, edge - step, beta, speed, yaw_rate,
                                               rudder, scratch)
        y0, y1, y4 = beyond_table_alpha_t(alpha, lo, hi, y0, y1, y4, (y0 - z0) / step, (y1 - z1) / step,
                                          (y4 - z4) / step)
    b_lo, b_hi = envelope[1, 0], envelope[1, 1]
    if beta > b_hi or beta < b_lo:
        y1 = beyond_table_beta_t(beta, b_hi if beta > b_hi else b_lo, y1)
        y0 = max(y0, FLAT_PLATE_CD_MIN)
    return y0, y1, y2, y3, y4, y5, clamped, -1


SIXTH = 1.0 / 6.0


@njit(**JIT_INLINE)
def _legendre_into(out, off, n, s):
    """``P_0 .. P_{n-1}`` at ``s`` into ``out[off:off + n]`` (``n <= MAX_ORDER + 1``), by Bonnet's
    recurrence ``P_i = (2i - 1)/i s P_{i-1} - (i - 1)/i P_{i-2}`` with its ratios as constants: no
    division, which would make each order wait some 13 cycles on the last."""
    p2 = 1.5 * s * s - 0.5
    p3 = (5.0 / 3.0) * s * p2 - (2.0 / 3.0) * s
    p4 = 1.75 * s * p3 - 0.75 * p2
    p5 = 1.8 * s * p4 - 0.8 * p3
    out[off] = 1.0
    if n > 1:
        out[off + 1] = s
    if n > 2:
        out[off + 2] = p2
    if n > 3:
        out[off + 3] = p3
    if n > 4:
        out[off + 4] = p4
    if n > 5:
        out[off + 5] = p5


@njit(**JIT_BORROW)
def _table_eval_t(rows, shape, envelope, span_m, alpha, beta, speed, yaw_rate, rudder, scratch):
    """The surface at its inputs clamped to the envelope, and whether any was clamped.

    ``rows`` is the surface's ``rows`` array, ``(prod(shape), LANES)``: a term's six coefficients
    side by side; ``scratch`` holds at least ``BASIS_SLOTS + prod(shape)`` floats. The basis values
    of the five scaled inputs (Legendre polynomials by their recurrence; for a spline alpha,
    ``shape[0] > 4``, its four non-zero B-splines, whose coefficients are contiguous from the
    segment's first spline on) go to the first ``BASIS_SLOTS`` floats, are multiplied out once into
    the weights of the first four inputs, and each weight meets the rows of its run over the fifth
    input, all six coefficients at once in the lanes of a vector (``kite_env._numba.simd.weighted_rows``).
    """
    v_safe = max(speed, 1e-6)
    clamped = False
    n0, n1, n2, n3, n4 = shape[0], shape[1], shape[2], shape[3], shape[4]
    t = 0
    off = 0
    o1 = o2 = o3 = o4 = 0
    for k in range(5):
        if k == 0:
            xk = alpha
        elif k == 1:
            xk = beta
            o1 = off
        elif k == 2:
            xk = speed
            o2 = off
        elif k == 3:
            xk = yaw_rate * span_m / (2.0 * v_safe)
            o3 = off
        else:
            xk = rudder
            o4 = off
        sk, ck = _scale(xk, envelope[k, 0], envelope[k, 1])
        clamped = clamped or ck
        if k == 0 and n0 > 4:
            n_seg = n0 - 3
            u = 0.5 * (sk + 1.0) * n_seg
            j = min(int(u), n_seg - 1)
            tu = u - j
            um = 1.0 - tu
            t2 = tu * tu
            t3 = t2 * tu
            scratch[0] = um * um * um * SIXTH
            scratch[1] = (3.0 * t3 - 6.0 * t2 + 4.0) * SIXTH
            scratch[2] = (-3.0 * t3 + 3.0 * t2 + 3.0 * tu + 1.0) * SIXTH
            scratch[3] = t3 * SIXTH
            t = j * n1 * n2 * n3 * n4
            off = 4
        else:
            nk = shape[k]
            _legendre_into(scratch, off, nk, sk)
            off += nk
    # the weights (alpha_i beta_j) (speed_m yaw_o), i j m o in C order: the run over m o first (into
    # the first weights' slots, which the last pass scales in place), then each alpha_i beta_j's
    w = BASIS_SLOTS
    n_late = n2 * n3
    for m in range(n2):
        for o in range(n3):
            scratch[w + m * n3 + o] = scratch[o2 + m] * scratch[o3 + o]
    n_early = min(n0, 4) * n1
    for i in range(min(n0, 4) - 1, -1, -1):
        for j in range(n1 - 1, -1, -1):
            w_early = scratch[i] * scratch[o1 + j]
            run = w + (i * n1 + j) * n_late
            for b in range(n_late):
                scratch[run + b] = w_early * scratch[w + b]
    y0, y1, y2, y3, y4, y5 = weighted_rows(rows, t, scratch, w, w + n_early * n_late, scratch, o4, n4)
    return y0, y1, y2, y3, y4, y5, clamped


# Drag coefficient of the kite broadside to the flow (alpha 90 deg), on the wing area: a finite flat
# plate's, Viterna and Corrigan's CD_max = 1.11 + 0.018 AR (NASA CP-2230, 1982), 1.14-1.31 for the
# aspect ratios 1.7-11 of the designs here (Hoerner, Fluid-Dynamic Drag 3-16: 1.17 for a square plate)
FLAT_PLATE_CD_MAX = 1.2
# ... and edge-on (0 and 180 deg): the turbulent skin friction of both faces, 2 x 0.074 Re^-1/5
# (Prandtl's flat plate, Hoerner 2-5) at a chord Reynolds number of 1e7. It is also the drag floor
# beyond the table: the drag opposes the motion at every angle.
FLAT_PLATE_CD_MIN = 0.006
BEYOND_TABLE_BLEND_RAD = math.radians(30.0)
# Below the table's lower alpha edge the flow stays attached (the tables end at -10 deg, where the
# sections' lift still rises with alpha) down to a negative stall at -20 deg; the mirror of the
# stall about the zero-lift angle would be -25 deg for deep_green, and cambered sections stall
# earlier at negative angles.
NEGATIVE_STALL_RAD = math.radians(-20.0)
EDGE_SLOPE_STEP_RAD = 1e-6        # the one-sided difference inside the edge that gives its slope


@njit(**JIT)
def flat_plate_t(alpha):
    """``(CD, CL, x_cp)`` of a flat plate at ``alpha``: the normal force ``CN = CD_max sin alpha``
    (``CL = CD_max / 2 sin 2 alpha``, ``CD = CD_min + (CD_max - CD_min) sin^2 alpha``) at the centre
    of pressure ``x_cp = 1/2 - cos(alpha) / 4`` chords behind the leading edge: the quarter chord
    in attached flow, mid-chord broadside, three quarters flown backwards."""
    s, c = math.sin(alpha), math.cos(alpha)
    return (FLAT_PLATE_CD_MIN + (FLAT_PLATE_CD_MAX - FLAT_PLATE_CD_MIN) * s * s, FLAT_PLATE_CD_MAX * s * c,
            0.5 - 0.25 * c)


@njit(**JIT)
def beyond_table_alpha_t(alpha, alpha_lo, alpha_hi, cd_edge, cl_edge, cpitch_edge, dcd_edge, dcl_edge,
                         dcpitch_edge):
    """``(CD, CL, Cpitch)`` at an angle of attack beyond the table's, from the values and the
    one-sided slopes (per rad) at its nearer edge.

    A kite at slack water, on the seabed or tumbling sees any angle up to +-180 deg. Each
    coefficient goes from the edge's tangent line ``C_edge + C'_edge (alpha - edge)`` to a flat
    plate's (:func:`flat_plate_t`) by the weight ``w = 1 - 3 s^2 + 2 s^3``, ``s`` the distance past
    the edge over 30 deg: ``w`` and its slope are 1 and 0 at the edge, so the coefficients and their
    slopes are continuous there (and at the blend's far end). Below a lower edge above
    ``NEGATIVE_STALL_RAD`` the tangent holds alone down to it (attached flow); there the flow stalls
    and the weight is ``(1 - s)^2`` over the next 30 deg, a break in the lift's slope as at a stall,
    then the post-stall flat plate (as Viterna and Corrigan's). The pitching moment
    is the normal force ``CN = CL cos alpha + CD sin alpha`` at an arm that moves with the angle as
    a flat plate's centre of pressure does, from where the edge has it (``-Cpitch_edge /
    CN_edge``; none when the edge's normal force is below 0.1): aft of the moment reference for a
    kite with a tail, which turns a kite broadside or flown backwards back into the flow. The
    drag is held at ``FLAT_PLATE_CD_MIN`` or more.
    """
    upper = alpha > alpha_hi
    edge = alpha_hi if upper else alpha_lo
    attached = 0.0 if upper else max(edge - NEGATIVE_STALL_RAD, 0.0)
    s = min(max((abs(alpha - edge) - attached) / BEYOND_TABLE_BLEND_RAD, 0.0), 1.0)
    # from the edge, a smoothstep (slopes matched); from a negative stall, the lift breaks as a stall
    # does, (1 - s)^2 (the attached line's lift at once falls away from it)
    w = (1.0 - s) * (1.0 - s) if attached > 0.0 else 1.0 - s * s * (3.0 - 2.0 * s)
    cd_plate, cl_plate, x_cp = flat_plate_t(alpha)
    _, _, x_cp_edge = flat_plate_t(edge)
    d = alpha - edge
    cd = max(w * (cd_edge + dcd_edge * d) + (1.0 - w) * cd_plate, FLAT_PLATE_CD_MIN)
    cl = w * (cl_edge + dcl_edge * d) + (1.0 - w) * cl_plate
    cn_edge = cl_edge * math.cos(edge) + cd_edge * math.sin(edge)
    arm_edge = -cpitch_edge / cn_edge if abs(cn_edge) > 0.1 else 0.0
    cn_plate = cl_plate * math.cos(alpha) + cd_plate * math.sin(alpha)
    cpitch_plate = -cn_plate * (arm_edge + x_cp - x_cp_edge)
    cpitch = w * (cpitch_edge + dcpitch_edge * d) + (1.0 - w) * cpitch_plate
    return cd, cl, cpitch


@njit(**JIT)
def beyond_table_beta_t(beta, beta_edge, cl_edge):
    """``CL`` at a sideslip beyond the table's, from its value at the nearer edge: the wing lifts
    with the flow normal to its span, ``CL = CL_edge cos^2 beta / cos^2 beta_edge`` (the cosine rule
    of swept and yawed wings), none edge-on to the flow at 90 deg. (The drag keeps the edge's value,
    held at ``FLAT_PLATE_CD_MIN`` or more; the other coefficients keep theirs.)"""
    c, c_edge = math.cos(beta), math.cos(beta_edge)
    return cl_edge * (c * c) / (c_edge * c_edge)


@njit(**JIT)
def surface_eval_many(rows, shape, envelope, span_m, a, b, v, r, d, out, clamped, non_finite):
    """:func:`surface_eval_t` at each of the flat input arrays ``a, b, v, r, d``: the coefficients
    into ``out (N, 6)``, the clamp flags into ``clamped (N,)`` and the non-finite input's index (-1:
    none) into ``non_finite (N,)``."""
    scratch = np.empty(BASIS_SLOTS + rows.shape[0])
    for i in range(a.shape[0]):
        y0, y1, y2, y3, y4, y5, c, bad = surface_eval_t(rows, shape, envelope, span_m, a[i], b[i], v[i], r[i],
                                                        d[i], scratch)
        non_finite[i] = bad
        out[i, 0] = y0
        out[i, 1] = y1
        out[i, 2] = y2
        out[i, 3] = y3
        out[i, 4] = y4
        out[i, 5] = y5
        clamped[i] = c


@njit(**JIT)
def rudder_angle_of_attack_t(delta, u_r, v_r, w_r, p, q, r, x_rud, y_rud, z_rud):
    """Rudder angle of attack from the local flow at the rudder, ``v_r + omega x r_rudder``.

    ``alpha_rudder = delta + atan2(v_loc, u_loc)`` (:doc:`/physics/forces`): a positive deflection and a flow
    from starboard (``v_loc > 0``) both push the fin to port, so they add; this gives the fin its
    weathercock (sideslip) and yaw-damping (yaw rate) moments. A vanishing or reversed ``u_loc``
    is floored at 1e-6 m/s so the angle stays within +-90 deg of the deflection.
    """
    u_loc = u_r + q * z_rud - r * y_rud
    v_loc = v_r + r * x_rud - p * z_rud
    return delta + math.atan2(v_loc, max(u_loc, 1e-6))

"""Hydrodynamic coefficient tables and their response surfaces (:doc:`/physics/hydrodynamics`).

The thesis's "coefficient navigator", made real:

* :class:`CoefficientTable`: the six coefficients ``[CD, CL, CSF, Croll, Cpitch, Cyaw]`` over the
  five condition parameters ``(alpha, beta, speed, yaw_rate, rudder)``, read from a CSV whose
  ``#`` header is TOML (provenance, frame, force axes, rudder input, moment reference).
  Tables given in another analysis frame (the thesis's: body axes rotated 180 deg about y, i.e.
  x aft, z up) or with body-axis forces are converted to the body frame on load.
* :func:`fit_response_surface`: a tensor-product basis on inputs scaled to [-1, 1], the order of
  each input chosen greedily by leave-one-out error (PRESS, from one QR per candidate), parity
  for symmetric kites (CD, CL, Cpitch even and CSF, Croll, Cyaw odd in beta, yaw rate and rudder
  jointly). The yaw rate enters as ``r b / (2 V)``. Beta, speed, yaw rate and rudder take Legendre
  polynomials of order 0..3. Alpha takes them too, or, where one polynomial cannot follow a stall
  (a lift peak and its fall), a cubic B-spline on uniform knots: piecewise cubic in alpha and
  twice continuously differentiable, so the right-hand side stays smooth for RK4.
* :class:`ResponseSurface`: the stored fit as one dense coefficient tensor over the per-input
  orders (zeros where parity or selection dropped a term), evaluated by :func:`surface_eval_t`:
  the basis values multiplied out once into weights shared by all six coefficients, then
  contiguous dot products. Inputs outside the envelope are clamped and the clamp is reported.

The alpha basis is encoded in the tensor's shape alone (what the compiled core is handed): an
alpha extent ``n0 <= 4`` is a Legendre polynomial of order ``n0 - 1``; ``n0 > 4`` is a cubic
B-spline with ``n0 - 3`` uniform segments over the alpha envelope. At any alpha only four
B-splines are non-zero, so a spline costs what a cubic does: ``4 x n1 n2 n3 n4`` multiply-adds
per coefficient, however many segments it has.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import hashlib
import io
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit

from kite_env._config import check_number
from kite_env._numba import JIT as _JIT
from kite_env._numba.simd import LANES, weighted_rows

COEFFICIENTS = ("CD", "CL", "CSF", "Croll", "Cpitch", "Cyaw")
CONDITIONS = ("alpha_rad", "beta_rad", "speed_m_s", "yaw_rate_rad_s", "rudder_rad")
FIT_VARIABLES = ("alpha_rad", "beta_rad", "speed_m_s", "yaw_rate_hat", "rudder_rad")
# Parity of each coefficient in (beta, yaw rate, rudder) jointly for a symmetric kite.
ODD_COEFFICIENTS = (False, False, True, True, False, True)
# Axis signs of supported analysis frames relative to the body frame (x fwd, y stbd, z down).
FRAMES = {"body_frd": (1.0, 1.0, 1.0), "geometry_rot_y180": (-1.0, 1.0, -1.0)}
FORCE_AXES = ("wind", "body")
RUDDER_INPUTS = ("deflection", "angle_of_attack")
# R^2 a stored fit must reach against its table: the project's standard, and the fit's yardstick
R2_REQUIRED = {"CD": 0.995, "CL": 0.995, "CSF": 0.99, "Croll": 0.99, "Cpitch": 0.995, "Cyaw": 0.99}
MAX_ORDER = 5                 # Legendre order of beta, speed, yaw rate and rudder
ALPHA_LEGENDRE = 3            # alpha: Legendre up to this order; an order o above it is a cubic
MAX_ALPHA_SEGMENTS = 20       # B-spline of o - 2 segments (at most this many)
BASIS_SLOTS = 20              # scratch floats for the five inputs' basis values (_core.work_size's 20)


# --- tables ------------------------------------------------------------------------------------

@dataclass(frozen=True)
class CoefficientTable:
    """Coefficients ``outputs (N, 6)`` at conditions ``inputs (N, 5)`` with their metadata."""

    inputs: np.ndarray
    outputs: np.ndarray
    frame: str = "body_frd"
    force_axes: str = "wind"
    rudder_input: str = "deflection"
    moment_reference_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    provenance: dict = field(default_factory=dict)

    def __post_init__(self):
        inp = np.asarray(self.inputs, dtype=float)
        out = np.asarray(self.outputs, dtype=float)
        if inp.ndim != 2 or inp.shape[1] != 5:
            raise ValueError(f"table.inputs: expected shape (N, 5) {CONDITIONS}, got {inp.shape}")
        if out.shape != (inp.shape[0], 6):
            raise ValueError(f"table.outputs: expected shape ({inp.shape[0]}, 6) {COEFFICIENTS}, got {out.shape}")
        for name, arr, cols in (("inputs", inp, CONDITIONS), ("outputs", out, COEFFICIENTS)):
            bad = ~np.isfinite(arr)
            if bad.any():
                row, col = np.argwhere(bad)[0]
                raise ValueError(f"table.{name}: {int(bad.sum())} non-finite entries, first at row "
                                 f"{row} column {cols[col]!r}; every entry must be finite")
        if np.any(inp[:, 2] <= 0.0):
            raise ValueError("table.inputs: speed_m_s must be in (0, inf) on every row")
        if self.frame not in FRAMES:
            raise ValueError(f"table.frame: {self.frame!r} is not one of {list(FRAMES)}")
        if self.force_axes not in FORCE_AXES:
            raise ValueError(f"table.force_axes: {self.force_axes!r} is not one of {list(FORCE_AXES)}")
        if self.rudder_input not in RUDDER_INPUTS:
            raise ValueError(f"table.rudder_input: {self.rudder_input!r} is not one of {list(RUDDER_INPUTS)}")
        inp.setflags(write=False)
        out.setflags(write=False)
        object.__setattr__(self, "inputs", inp)
        object.__setattr__(self, "outputs", out)
        object.__setattr__(self, "moment_reference_m", tuple(float(v) for v in self.moment_reference_m))

    # file format: '#' lines are a TOML header, then a CSV with named columns
    @classmethod
    def read_csv(cls, path: str | Path) -> CoefficientTable:
        text = Path(path).read_text()
        header_lines = [ln[1:].strip() for ln in text.splitlines() if ln.startswith("#")]
        try:
            header = tomllib.loads("\n".join(header_lines))
        except tomllib.TOMLDecodeError as e:
            raise ValueError(f"{path}: the '#' header is not valid TOML: {e}") from e
        body = "\n".join(ln for ln in text.splitlines() if ln and not ln.startswith("#"))
        names = body.splitlines()[0].split(",")
        missing = [c for c in CONDITIONS if c not in names]
        if header.get("force_axes", "wind") == "body":
            wanted = ("CX", "CY", "CZ", "Croll", "Cpitch", "Cyaw")
        else:
            wanted = COEFFICIENTS
        missing += [c for c in wanted if c not in names]
        if missing:
            raise ValueError(f"{path}: missing columns {missing}")
        data = np.loadtxt(io.StringIO(body), delimiter=",", skiprows=1, ndmin=2)
        col = {n: i for i, n in enumerate(names)}
        return cls(
            inputs=data[:, [col[c] for c in CONDITIONS]],
            outputs=data[:, [col[c] for c in wanted]],
            frame=header.get("frame", "body_frd"),
            force_axes=header.get("force_axes", "wind"),
            rudder_input=header.get("rudder_input", "deflection"),
            moment_reference_m=tuple(header.get("moment_reference_m", (0.0, 0.0, 0.0))),
            provenance=header.get("provenance", {}),
        )

    def write_csv(self, path: str | Path) -> None:
        prov = "\n".join(f"# {k} = {_toml_value(v)}" for k, v in self.provenance.items())
        out_names = ("CX", "CY", "CZ", "Croll", "Cpitch", "Cyaw") if self.force_axes == "body" else COEFFICIENTS
        lines = [
            "## kite_env hydrodynamic coefficient table; the '#' lines are a TOML header",
            "## units: angles rad, speed m/s, yaw rate rad/s; coefficients per qbar S (forces), "
            "qbar S b (roll, yaw), qbar S c (pitch)",
            f'# frame = "{self.frame}"',
            f'# force_axes = "{self.force_axes}"',
            f'# rudder_input = "{self.rudder_input}"',
            f"# moment_reference_m = {list(self.moment_reference_m)}",
            "# [provenance]",
            prov,
            ",".join(CONDITIONS + out_names),
        ]
        rows = np.column_stack([self.inputs, self.outputs])
        buf = io.StringIO()
        np.savetxt(buf, rows, delimiter=",", fmt="%.9g")
        Path(path).write_text("\n".join(ln for ln in lines if ln) + "\n" + buf.getvalue())

    def to_body_frame(self) -> CoefficientTable:
        """The same table in the body frame with wind-axis forces (what the fit takes)."""
        sx, sy, sz = FRAMES[self.frame]
        inp = self.inputs.copy()
        inp[:, 3] *= sz          # yaw rate about the table's z axis
        inp[:, 4] *= sz          # rudder deflection about its hinge, along z
        out = self.outputs.copy()
        out[:, 3] *= sx
        out[:, 4] *= sy
        out[:, 5] *= sz
        if self.force_axes == "body":
            f_body = out[:, 0:3] * np.array([sx, sy, sz])
            out[:, 0:3] = _body_to_wind(f_body, inp[:, 0], inp[:, 1])
        else:
            out[:, 2] *= sy
        ref = tuple(np.array(self.moment_reference_m) * np.array([sx, sy, sz]))
        return CoefficientTable(inp, out, "body_frd", "wind", self.rudder_input, ref, dict(self.provenance))

    def from_body_frame(self, frame: str, force_axes: str) -> CoefficientTable:
        """Express a body-frame, wind-axis table in another frame and force axes."""
        if self.frame != "body_frd" or self.force_axes != "wind":
            raise ValueError("from_body_frame: the table must be in frame body_frd with wind force axes")
        if frame not in FRAMES:
            raise ValueError(f"frame: {frame!r} is not one of {list(FRAMES)}")
        sx, sy, sz = FRAMES[frame]
        inp = self.inputs.copy()
        inp[:, 3] *= sz
        inp[:, 4] *= sz
        out = self.outputs.copy()
        out[:, 3] *= sx
        out[:, 4] *= sy
        out[:, 5] *= sz
        if force_axes == "body":
            out[:, 0:3] = _wind_to_body(out[:, 0:3], self.inputs[:, 0], self.inputs[:, 1]) * np.array([sx, sy, sz])
        else:
            out[:, 2] *= sy
        ref = tuple(np.array(self.moment_reference_m) * np.array([sx, sy, sz]))
        return CoefficientTable(inp, out, frame, force_axes, self.rudder_input, ref, dict(self.provenance))

    def sha256(self) -> str:
        h = hashlib.sha256()
        h.update(np.ascontiguousarray(self.inputs).tobytes())
        h.update(np.ascontiguousarray(self.outputs).tobytes())
        h.update(f"{self.frame}|{self.force_axes}|{self.rudder_input}|{self.moment_reference_m}".encode())
        return h.hexdigest()


def _toml_value(v) -> str:
    """A TOML literal of a str, number, bool, list or dict (inline table)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} to a TOML header")


def wind_to_body_matrix(alpha, beta) -> np.ndarray:
    """``C_wb``: wind-axis components to body-axis components, shape (..., 3, 3)."""
    alpha, beta = np.broadcast_arrays(np.asarray(alpha, dtype=float), np.asarray(beta, dtype=float))
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    z = np.zeros_like(ca)
    return np.stack([
        np.stack([ca * cb, -ca * sb, -sa], -1),
        np.stack([sb, cb, z], -1),
        np.stack([sa * cb, -sa * sb, ca], -1),
    ], -2)


def _wind_to_body(cd_cl_csf, alpha, beta):
    """``[CD, CL, CSF]`` to body-axis force coefficients ``[CX, CY, CZ]``."""
    w = np.stack([-cd_cl_csf[:, 0], cd_cl_csf[:, 2], -cd_cl_csf[:, 1]], -1)
    return np.einsum("nij,nj->ni", wind_to_body_matrix(alpha, beta), w)


def _body_to_wind(cxyz, alpha, beta):
    w = np.einsum("nji,nj->ni", wind_to_body_matrix(alpha, beta), cxyz)
    return np.stack([-w[:, 0], -w[:, 2], w[:, 1]], -1)


# --- Legendre response surface -----------------------------------------------------------------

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
    """Multiply-adds per coefficient of :func:`surface_eval_t` for a tensor of these extents: four
    alpha B-splines are non-zero at any alpha, however many there are."""
    n = [int(e) for e in extents]
    return min(n[0], ALPHA_LEGENDRE + 1) * int(np.prod(n[1:]))


def fit_inputs(inputs: np.ndarray, span_m: float) -> np.ndarray:
    """Table conditions to fit variables: the yaw rate made dimensionless, ``r b / (2 V)``."""
    x = np.array(inputs, dtype=float)
    x[:, 3] = inputs[:, 3] * span_m / (2.0 * inputs[:, 2])
    return x


def _multi_indices(orders, odd: bool | None) -> list[tuple[int, ...]]:
    """Tensor-product indices up to ``orders``; with parity, only the even/odd ones."""
    out = []
    for m in itertools.product(*(range(o + 1) for o in orders)):
        if odd is None or ((m[1] + m[3] + m[4]) % 2 == 1) == odd:
            out.append(m)
    return out


def _basis(values, indices) -> np.ndarray:
    """Design matrix ``(N, n_terms)`` from per-input basis values (a list of five ``(N, n_v)``)."""
    n = values[0].shape[0]
    if not indices:
        return np.zeros((n, 0))
    idx = np.array(indices)                                   # (n_terms, 5)
    out = values[0][:, idx[:, 0]].copy()
    for v in range(1, 5):
        out *= values[v][:, idx[:, v]]
    return out


def _loo(a: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares coefficients ``(p, k)`` of the columns of ``y (N, k)`` on ``a (N, p)`` and their
    leave-one-out sums of squares ``sum (e_i / (1 - h_ii))^2``.

    Through the Cholesky factor of the Gram matrix, ``W = a L^-T`` (orthonormal columns spanning
    ``a``): hat diagonal ``h = rowsum(W^2)``, fit ``W W^T y``. The bases here are well conditioned
    (Legendre polynomials and B-splines of scaled inputs), so this is as accurate as a QR and
    several times faster; a singular basis falls back to the QR with a least-squares solve.
    """
    try:
        l_inv = np.linalg.inv(np.linalg.cholesky(a.T @ a))
        w = a @ l_inv.T
        wy = w.T @ y
        coef = l_inv.T @ wy
        e = y - w @ wy
        h = np.einsum("ij,ij->i", w, w)
    except np.linalg.LinAlgError:
        q, r = np.linalg.qr(a)
        coef = np.linalg.lstsq(r, q.T @ y, rcond=None)[0]
        e = y - a @ coef
        h = np.einsum("ij,ij->i", q, q)
    return coef, np.sum((e / np.maximum(1.0 - h, 1e-12)[:, None]) ** 2, axis=0)


class _FitBasis:
    """The tensor basis at a table's scaled inputs ``s (N, 5)``, for any extents.

    Leave-one-out fits (:meth:`loo`) go through the Gram matrix. A table on a full grid (every
    combination of its levels once, as the analysis writes them) has a Gram matrix that is a
    product of per-input ones, ``G[m, n] = prod_v g_v[m_v, n_v]``, projections ``A^T y`` and
    fitted values that are mode products with each input's basis at its levels, and a hat
    diagonal ``h_i = a_i^T G^-1 a_i`` that contracts ``G^-1`` with each input's ``b b^T`` in turn:
    the cost is set by the number of terms, not of rows. Other tables take the row-wise path.
    """

    def __init__(self, s: np.ndarray):
        self.s = s
        self.levels = []
        self.index = np.empty(s.shape, dtype=np.int64)
        for v in range(5):
            # levels to 1e-9 of the scaled range: a CSV's round-off (r b / 2V from a stored r) is no level
            _, first, inv = np.unique(np.round(s[:, v] * 1e9), return_index=True, return_inverse=True)
            self.levels.append(s[first, v])
            self.index[:, v] = inv.ravel()
        shape = tuple(len(lv) for lv in self.levels)
        flat = np.ravel_multi_index(self.index.T, shape)
        self.grid = shape if (len(s) == int(np.prod(shape)) and len(np.unique(flat)) == len(s)) else None
        self.flat = flat
        self._cache: dict[tuple[int, int], np.ndarray] = {}

    def _at(self, v: int, n: int, x: np.ndarray) -> np.ndarray:
        if v == 0 and is_spline(n):
            return bspline_values(x, n - 3)
        return legendre_values(x)[:, :n]

    def level_values(self, v: int, n: int) -> np.ndarray:
        """Basis of input ``v`` at its levels, ``(L_v, n)``."""
        key = (v, n)
        if key not in self._cache:
            self._cache[key] = self._at(v, n, self.levels[v])
        return self._cache[key]

    def values(self, extents) -> list[np.ndarray]:
        """Per-row basis values, five ``(N, n_v)``."""
        return [self.level_values(v, n)[self.index[:, v]] for v, n in enumerate(extents)]

    def loo(self, extents, indices, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Coefficients ``(p, k)`` and leave-one-out sums of squares ``(k,)`` of ``y (N, k)``."""
        if not indices:
            return np.zeros((0, y.shape[1])), np.sum(y * y, axis=0)
        if self.grid is None:
            return _loo(_basis(self.values(extents), indices), y)
        return self._loo_grid(extents, np.array(indices), y)

    def _loo_grid(self, extents, idx: np.ndarray, y: np.ndarray):
        b = [self.level_values(v, n) for v, n in enumerate(extents)]
        k = y.shape[1]
        yt = np.zeros((int(np.prod(self.grid)), k))
        yt[self.flat] = y
        yt = yt.reshape(self.grid + (k,))
        gram = np.ones((len(idx), len(idx)))
        for v in range(5):
            g = b[v].T @ b[v]
            gram *= g[idx[:, v][:, None], idx[:, v][None, :]]
        proj = yt
        for v in range(5):                     # each level axis in turn for its basis axis: (k, m0..m4)
            proj = np.tensordot(proj, b[v], axes=([0], [0]))
        aty = proj[(slice(None),) + tuple(idx[:, v] for v in range(5))].T        # (p, k)
        try:
            l_inv = np.linalg.inv(np.linalg.cholesky(gram))
        except np.linalg.LinAlgError:
            return _loo(_basis(self.values(extents), [tuple(m) for m in idx]), y)
        g_inv = l_inv.T @ l_inv
        coef = g_inv @ aty
        dense = np.zeros(tuple(extents) + (k,))
        dense[tuple(idx[:, v] for v in range(5))] = coef
        fit = dense
        for v in range(5):                     # each basis axis in turn for its level axis: (k, L0..L4)
            fit = np.tensordot(fit, b[v], axes=([0], [1]))
        fit = np.moveaxis(fit, 0, -1).reshape(-1, k)[self.flat]                 # (N, k)
        m = np.zeros(tuple(extents) * 2)
        m[tuple(idx[:, v][:, None] for v in range(5)) + tuple(idx[:, v][None, :] for v in range(5))] = g_inv
        for v in range(5):                     # contract (m_v, n_v) with b_v b_v^T, level axis last
            outer = np.einsum("am,an->amn", b[v], b[v])
            m = np.tensordot(m, outer, axes=([0, 5 - v], [1, 2]))
        h = m.reshape(-1)[self.flat]
        e = y - fit
        return coef, np.sum((e / np.maximum(1.0 - h, 1e-12)[:, None]) ** 2, axis=0)


def select_orders(basis: _FitBasis, y: np.ndarray, odd: bool | None, start_orders,
                  tol: float) -> tuple[tuple[int, ...], list[tuple[int, ...]], np.ndarray, float]:
    """One coefficient's orders by backward elimination from ``start_orders`` on PRESS.

    The basis keeps the shared tensor's extents (``start_orders + 1``). Each pass lowers,
    among the inputs, the order whose removal raises the leave-one-out error the least (by 1, or by
    2 where parity makes the next order empty), and takes it while PRESS rises by at most ``tol``
    of itself; at round-off (an exact fit) every redundant order goes. A spline alpha keeps all
    its B-splines: the knots are shared by the six coefficients of the dense tensor.
    """
    ss = max(float(y @ y), 1e-300)
    floor = 1e-22 * ss

    extents = tuple(o + 1 for o in start_orders)

    def score(orders):
        idx = _multi_indices(orders, odd)
        c, p = basis.loo(extents, idx, y[:, None])
        return max(float(p[0]), floor), idx, c[:, 0]

    orders = tuple(start_orders)
    best, idx, coef = score(orders)
    variables = range(1, 5) if is_spline(orders[0] + 1) else range(5)
    while True:
        trials = []
        for v in variables:
            for step in (1, 2):
                if orders[v] - step < 0:
                    continue
                o = list(orders)
                o[v] -= step
                trials.append((score(tuple(o)), tuple(o)))
        if not trials:
            break
        (p, i, c), o = min(trials, key=lambda t: (t[0][0], sum(t[1])))
        if p <= (1.0 + tol) * best:
            best, idx, coef, orders = min(best, p) if p <= floor else p, i, c, o
        else:
            break
    return orders, idx, coef, best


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

        ``rudder`` is the table's fifth parameter (:attr:`rudder_input`).
        """
        a, b, v, r, d = np.broadcast_arrays(*(np.asarray(x, dtype=float)
                                              for x in (alpha, beta, speed, yaw_rate, rudder)))
        out = np.empty(a.shape + (6,))
        clamped = np.empty(a.shape, dtype=np.bool_)
        _surface_eval_many(self.rows, np.array(self.shape, dtype=np.int64), self.envelope, self.span_m,
                           a.ravel(), b.ravel(), v.ravel(), r.ravel(), d.ravel(),
                           out.reshape(-1, 6), clamped.reshape(-1))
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


def select_shared_shape(basis: _FitBasis, y: np.ndarray, symmetric: bool, max_orders,
                        max_terms: int, tol: float = 0.01) -> tuple[int, ...]:
    """Orders of the dense tensor shared by all coefficients, grown greedily by benefit per cost.

    The dense evaluation costs one multiply-add per evaluated term and coefficient, whatever the
    coefficients' own orders, so the shared shape is what is paid for. A shape is scored by the
    sum over the six coefficients of their leave-one-out error in units of what the project's
    accuracy standard allows them, ``PRESS / ((1 - R2_required) SS_about_mean)``: the terms go to
    the coefficients furthest from their required accuracy (a table's lift is easy, its drag and
    its yaw moment in sideslip are hard), not to making a good fit better.

    Each growth step raises one input's order by 1 or 2; the step with the largest reduction of
    the score per log increase of the stored tensor's size is taken while the evaluation stays
    within ``max_terms`` (:func:`evaluation_terms`) and the score still falls. Past a cubic, alpha
    becomes a spline with as many segments as the table's alpha levels identify (two levels per
    segment, :func:`max_alpha_order`): segments cost no evaluation, only storage; the spline must
    lower the score by ``tol`` of itself. Growth alone fills the budget with its first choices,
    so it is followed by exchanges (one input's order up by one and another's down by one; a
    spline alpha keeps its segments), the one lowering the score
    most taken while it lowers it by ``tol`` of itself, growth tried again after each. The search
    stops at round-off.
    """
    odd_sets = [(True, [k for k in range(6) if ODD_COEFFICIENTS[k]]),
                (False, [k for k in range(6) if not ODD_COEFFICIENTS[k]])] if symmetric else [(None, list(range(6)))]
    floor = 1e-22 * np.maximum(np.sum(y * y, axis=0), 1e-300)
    allowed = np.array([1.0 - R2_REQUIRED[name] for name in COEFFICIENTS]) * \
        np.maximum(np.sum((y - y.mean(axis=0)) ** 2, axis=0), 1e-300)

    def press(orders):
        out = np.empty(6)
        extents = tuple(o + 1 for o in orders)
        for odd, ks in odd_sets:
            out[ks] = basis.loo(extents, _multi_indices(orders, odd), y[:, ks])[1]
        return np.maximum(out, floor)

    def score(p) -> float:
        return float(np.sum(p / allowed))

    def size(orders):
        return int(np.prod(np.array(orders) + 1))

    def feasible(o):
        return all(0 <= o[v] <= max_orders[v] for v in range(5)) and \
            evaluation_terms(np.array(o) + 1) <= max_terms and basis_slots(np.array(o) + 1) <= BASIS_SLOTS

    orders = (0, 0, 0, 0, 0)
    current = press(orders)
    while np.any(current > floor):
        while np.any(current > floor):
            best = None
            for v in range(5):
                for step in (1, 2):
                    o = tuple(orders[w] + (step if w == v else 0) for w in range(5))
                    if v == 0 and is_spline(o[0] + 1):     # a spline takes all the segments it can
                        if step == 2 or is_spline(orders[0] + 1):
                            continue
                        o = (max_orders[0],) + o[1:]
                    if not feasible(o):
                        continue
                    p = press(o)
                    gain = score(current) - score(p)
                    ratio = gain / math.log(size(o) / size(orders))
                    needed = (tol if (v == 0 and is_spline(o[0] + 1)) else 1e-9) * score(current)
                    if gain > needed and (best is None or ratio > best[0]):
                        best = (ratio, o, p)
            if best is None:
                break
            _, orders, current = best
        best = None
        fixed = {0} if is_spline(orders[0] + 1) else set()
        for up in ((v,) for v in range(5)):
            for down in range(5):
                o = tuple(orders[w] + (1 if w in up else 0) - (1 if w == down else 0) for w in range(5))
                if down in up or fixed & ({down, *up}) or not feasible(o) or is_spline(o[0] + 1) != bool(fixed):
                    continue
                p = press(o)
                gain = score(current) - score(p)
                if gain > tol * score(current) and (best is None or gain > best[0]):
                    best = (gain, o, p)
        if best is None:
            break
        _, orders, current = best
    return orders


def fit_response_surface(table: CoefficientTable, span_m: float, symmetric: bool,
                         tol: float = 0.01, max_terms: int = 288, max_order: int = MAX_ORDER,
                         progress=None) -> ResponseSurface:
    """Fit the six coefficients of a table (any frame) as stored by designs.

    The shared tensor shape is chosen first (:func:`select_shared_shape`, at most ``max_terms``
    evaluated terms), alpha piecewise where a polynomial cannot follow it; within it each
    coefficient drops the orders that do not earn ``tol`` of its own PRESS
    (:func:`select_orders`), with parity for a symmetric kite.
    """
    body = table.to_body_frame()
    x = fit_inputs(body.inputs, span_m)
    env = np.column_stack([x.min(axis=0), x.max(axis=0)])
    if symmetric:
        for v in (1, 3, 4):
            m = float(np.max(np.abs(x[:, v])))
            env[v] = (-m, m)
    env[env[:, 1] <= env[:, 0], 1] += 1.0   # a single level: any span, order 0
    levels = distinct_levels(x)
    max_orders = [max_alpha_order(levels[0], min(max_order, ALPHA_LEGENDRE))] + \
        [min(max_order, n - 1) for n in levels[1:]]
    s = np.clip(2.0 * (x - env[:, 0]) / (env[:, 1] - env[:, 0]) - 1.0, -1.0, 1.0)
    basis = _FitBasis(s)
    shared = select_shared_shape(basis, body.outputs, symmetric, max_orders, max_terms, tol)
    shared_values = basis.values(tuple(o + 1 for o in shared))
    fits = {}
    for k, name in enumerate(COEFFICIENTS):
        y = body.outputs[:, k]
        odd = ODD_COEFFICIENTS[k] if symmetric else None
        orders, idx, coef, press = select_orders(basis, y, odd, shared, tol)
        resid = y - _basis(shared_values, idx) @ coef if idx else y
        ss_tot = float(np.sum((y - y.mean()) ** 2))
        fits[name] = (orders, idx, coef, {
            "r2": 1.0 - float(resid @ resid) / ss_tot if ss_tot > 0 else 1.0,
            "rms": float(np.sqrt(np.mean(resid**2))),
            "press_rms": float(np.sqrt(press / len(y))),
            "n_terms": len(idx),
        })
        if progress is not None:
            progress(name)
    shape = tuple(max(f[0][v] for f in fits.values()) + 1 for v in range(5))
    dense = np.zeros(shape + (6,))
    for k, name in enumerate(COEFFICIENTS):
        _, idx, coef, _ = fits[name]
        for m, c in zip(idx, coef, strict=True):
            dense[m + (k,)] = c
    return ResponseSurface(env, shape, dense.reshape(-1, 6).T, {n: f[0] for n, f in fits.items()},
                           {n: f[3] for n, f in fits.items()}, float(span_m), table.rudder_input,
                           table.sha256(), table, {"tol": tol, "max_terms": max_terms, "max_order": max_order})


# --- compiled evaluation -----------------------------------------------------------------------

ENVELOPE_TOLERANCE = 1e-8         # of an input's range


@njit(**_JIT)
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


@njit(**_JIT)
def surface_eval_t(rows, shape, envelope, span_m, alpha, beta, speed, yaw_rate, rudder, scratch):
    """The six coefficients and an envelope-clamp flag; a pure function of arrays.

    ``rows`` is :attr:`ResponseSurface.rows`, ``(prod(shape), LANES)``: a term's six coefficients
    side by side; ``scratch`` holds at least ``BASIS_SLOTS + prod(shape)`` floats. The basis values
    of the five scaled inputs (Legendre polynomials by their recurrence; for a spline alpha,
    ``shape[0] > 4``, its four non-zero B-splines, whose coefficients are contiguous from the
    segment's first spline on) go to the first ``BASIS_SLOTS`` floats, are multiplied out once into
    the weights of the first four inputs, and each weight meets the rows of its run over the fifth
    input, all six coefficients at once in the lanes of a vector (:func:`kite_env._numba.simd.weighted_rows`).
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
            scratch[0] = um * um * um / 6.0
            scratch[1] = (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0
            scratch[2] = (-3.0 * t3 + 3.0 * t2 + 3.0 * tu + 1.0) / 6.0
            scratch[3] = t3 / 6.0
            t = j * n1 * n2 * n3 * n4
            off = 4
        else:
            nk = shape[k]
            scratch[off] = 1.0
            if nk > 1:
                scratch[off + 1] = sk
            for i in range(2, nk):
                scratch[off + i] = ((2 * i - 1) * sk * scratch[off + i - 1] - (i - 1) * scratch[off + i - 2]) / i
            off += nk
    n = BASIS_SLOTS
    for i in range(min(n0, 4)):
        w0 = scratch[i]
        for j in range(n1):
            w1 = w0 * scratch[o1 + j]
            for m in range(n2):
                w2 = w1 * scratch[o2 + m]
                for o in range(n3):
                    scratch[n] = w2 * scratch[o3 + o]
                    n += 1
    y0, y1, y2, y3, y4, y5 = weighted_rows(rows, t, scratch, BASIS_SLOTS, n, scratch, o4, n4)
    if alpha > envelope[0, 1] or alpha < envelope[0, 0]:
        y0, y1, y4 = beyond_table_alpha_t(alpha, envelope[0, 0], envelope[0, 1], y0, y1, y4)
    return y0, y1, y2, y3, y4, y5, clamped


# Drag coefficient of the kite broadside to the flow (alpha 90 deg), on the wing area: a finite flat
# plate's, Viterna and Corrigan's CD_max = 1.11 + 0.018 AR (NASA CP-2230, 1982), 1.14-1.31 for the
# aspect ratios 1.7-11 of the designs here (Hoerner, Fluid-Dynamic Drag 3-16: 1.17 for a square plate)
FLAT_PLATE_CD_MAX = 1.2
BEYOND_TABLE_BLEND_RAD = math.radians(30.0)


@njit(**_JIT)
def beyond_table_alpha_t(alpha, alpha_lo, alpha_hi, cd_edge, cl_edge, cpitch_edge):
    """``(CD, CL, Cpitch)`` at an angle of attack beyond the table's, from the values at its nearer
    edge (the clamped surface's).

    The table ends past the stall (its post-stall rows already follow Viterna and Corrigan), but a
    kite at slack water, on the seabed or tumbling sees any angle up to +-180 deg. There the lift
    and drag become a flat plate's, ``CL = CD_max / 2 sin 2 alpha`` and ``CD = CD_max sin^2 alpha``
    (its normal force ``CN = CD_max sin alpha``: no lift broadside, at 90 deg, and a plate's with
    the flow from behind), reached from the edge's values by a weight ``(1 - d / 30 deg)^2`` over
    the first 30 deg ``d`` past the edge, so that they are continuous there. The pitching moment
    follows the normal force, ``Cpitch = Cpitch_edge CN / CN_edge`` (the centre of pressure stays
    where the edge has it, aft of the mass centre for a kite with a tail, which turns a kite
    broadside or flown backwards back into the flow). Holding the edge's values instead puts the
    lift of 30 deg on a kite broadside to the flow, pushing it along its own x axis. The lateral
    coefficients keep their edge values (the clamp).
    """
    edge = alpha_hi if alpha > alpha_hi else alpha_lo
    d = abs(alpha - edge)
    w = 1.0 - d / BEYOND_TABLE_BLEND_RAD
    w = w * w if w > 0.0 else 0.0
    s_edge, c_edge, s, c = math.sin(edge), math.cos(edge), math.sin(alpha), math.cos(alpha)
    cl = FLAT_PLATE_CD_MAX * s * c + w * (cl_edge - FLAT_PLATE_CD_MAX * s_edge * c_edge)
    cd = max(FLAT_PLATE_CD_MAX * s * s + w * (cd_edge - FLAT_PLATE_CD_MAX * s_edge * s_edge), 0.0)
    cn_edge = cl_edge * c_edge + cd_edge * s_edge
    cpitch = cpitch_edge
    if abs(cn_edge) > 0.1:
        cpitch = cpitch_edge * (cl * c + cd * s) / cn_edge
    return cd, cl, cpitch


@njit(**_JIT)
def _surface_eval_many(rows, shape, envelope, span_m, a, b, v, r, d, out, clamped):
    scratch = np.empty(BASIS_SLOTS + rows.shape[0])
    for i in range(a.shape[0]):
        y0, y1, y2, y3, y4, y5, c = surface_eval_t(rows, shape, envelope, span_m, a[i], b[i], v[i], r[i], d[i],
                                                   scratch)
        out[i, 0] = y0
        out[i, 1] = y1
        out[i, 2] = y2
        out[i, 3] = y3
        out[i, 4] = y4
        out[i, 5] = y5
        clamped[i] = c


@njit(**_JIT)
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

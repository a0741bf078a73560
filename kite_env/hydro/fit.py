"""Fitting a response surface to a coefficient table (:doc:`/physics/hydrodynamics`).

:func:`fit_response_surface`: a tensor-product basis (:mod:`kite_env.hydro.basis`) on inputs
scaled to [-1, 1], the order of each input chosen greedily by leave-one-out error (PRESS,
:class:`FitBasis`), parity for symmetric kites (CD, CL, Cpitch even and CSF, Croll, Cyaw odd in
beta, yaw rate and rudder jointly). The shape of the dense tensor shared by the six coefficients
is grown first (:func:`select_shared_shape`), then each coefficient drops the orders it does not
need (:func:`select_orders`). The result is a :class:`~kite_env.hydro.surface.ResponseSurface`.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from kite_env.hydro.basis import (
    ALPHA_LEGENDRE,
    BASIS_SLOTS,
    MAX_ORDER,
    basis_slots,
    bspline_values,
    distinct_levels,
    evaluation_terms,
    fit_inputs,
    is_spline,
    legendre_values,
    max_alpha_order,
)
from kite_env.hydro.surface import ResponseSurface
from kite_env.hydro.table import COEFFICIENTS, CoefficientTable

# Parity of each coefficient in (beta, yaw rate, rudder) jointly for a symmetric kite.
ODD_COEFFICIENTS = (False, False, True, True, False, True)
# R^2 a stored fit must reach against its table: the project's standard, and the fit's yardstick
R2_REQUIRED = {"CD": 0.995, "CL": 0.995, "CSF": 0.99, "Croll": 0.99, "Cpitch": 0.995, "Cyaw": 0.99}


def multi_indices(orders, odd: bool | None) -> list[tuple[int, ...]]:
    """Tensor-product indices up to ``orders``; with parity, only the even/odd ones."""
    out = []
    for m in itertools.product(*(range(o + 1) for o in orders)):
        if odd is None or ((m[1] + m[3] + m[4]) % 2 == 1) == odd:
            out.append(m)
    return out


def design_matrix(values, indices) -> np.ndarray:
    """Design matrix ``(N, n_terms)`` from per-input basis values (a list of five ``(N, n_v)``)."""
    n = values[0].shape[0]
    if not indices:
        return np.zeros((n, 0))
    idx = np.array(indices)                                   # (n_terms, 5)
    out = values[0][:, idx[:, 0]].copy()
    for v in range(1, 5):
        out *= values[v][:, idx[:, v]]
    return out


def _least_squares_loo(a: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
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


class FitBasis:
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
            return _least_squares_loo(design_matrix(self.values(extents), indices), y)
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
            return _least_squares_loo(design_matrix(self.values(extents), [tuple(m) for m in idx]), y)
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


def select_orders(basis: FitBasis, y: np.ndarray, odd: bool | None, start_orders,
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
        idx = multi_indices(orders, odd)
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



def select_shared_shape(basis: FitBasis, y: np.ndarray, symmetric: bool, max_orders,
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
            out[ks] = basis.loo(extents, multi_indices(orders, odd), y[:, ks])[1]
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
    basis = FitBasis(s)
    shared = select_shared_shape(basis, body.outputs, symmetric, max_orders, max_terms, tol)
    shared_values = basis.values(tuple(o + 1 for o in shared))
    fits = {}
    for k, name in enumerate(COEFFICIENTS):
        y = body.outputs[:, k]
        odd = ODD_COEFFICIENTS[k] if symmetric else None
        orders, idx, coef, press = select_orders(basis, y, odd, shared, tol)
        resid = y - design_matrix(shared_values, idx) @ coef if idx else y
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

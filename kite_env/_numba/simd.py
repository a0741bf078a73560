"""Arithmetic the compiler may not choose for itself: fused multiply-adds and explicit vectors.

The core is compiled without fastmath flags, so LLVM keeps every operation and its order as
written and the same source rounds the same way whether numba compiled it in this process or
loaded it from its cache (with ``contract`` or ``reassoc`` it decided per inlining context, and
the two differed in the last bit). Without them it may neither fuse a multiply and an add nor
reorder a sum, so the two places where that speed matters say it explicitly:

* :func:`fma`, ``a b + c`` rounded once (IEEE 754 fusedMultiplyAdd: the same bits on every CPU;
  one instruction where the CPU has FMA);
* :func:`weighted_rows`, the response surface's contraction as vectors of :data:`LANES` lanes,
  one lane per coefficient, each lane in :data:`PARTIAL_SUMS` partial sums whose order it states.
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

LANES = 8             # a coefficient row: the six coefficients and two zeros (one AVX-512 vector)


@intrinsic
def fma(typingctx, a, b, c):
    """``a * b + c`` with a single rounding."""
    if not all(isinstance(x, types.Float) for x in (a, b, c)):
        return None
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        return builder.fma(*args)

    return sig, codegen


def _vector_fma(builder, a, b, c):
    fnty = ir.FunctionType(a.type, [a.type] * 3)
    fn = cgutils.get_or_insert_function(builder.module, fnty, f"llvm.fma.v{a.type.count}f64")
    return builder.call(fn, [a, b, c])


def _splat(builder, x, vec):
    i32 = ir.IntType(32)
    undef = ir.Constant(vec, ir.Undefined)
    one = builder.insert_element(undef, x, ir.Constant(i32, 0))
    return builder.shuffle_vector(one, undef, ir.Constant(ir.VectorType(i32, vec.count), [0] * vec.count))


def _is_c_array(a, ndim):
    return isinstance(a, types.Array) and a.dtype == types.float64 and a.ndim == ndim and a.layout == "C"


PARTIAL_SUMS = 4      # independent accumulators of :func:`weighted_rows` over its weights


@intrinsic
def weighted_rows(typingctx, rows, t0, weights, q0, q1, basis, u0, n4):
    """``sum_q weights[q] (sum_u basis[u0 + u] rows[t0 + (q - q0) n4 + u, :])`` over ``q0 <= q < q1``
    and ``u < n4``, for a C-contiguous ``rows (n, LANES)``: its first six lanes, as a 6-tuple.

    Each lane is summed with fused multiply-adds: the inner sum over ``u`` in order, the outer one
    in ``PARTIAL_SUMS`` partial sums, sum ``k`` over ``q - q0 = k (mod PARTIAL_SUMS)`` in order, added
    pairwise ``(s0 + s1) + (s2 + s3)``. Four weights' inner sums run side by side, so the multiply-adds
    of one term do not wait on the last one's (one accumulator would make each term wait the latency
    of a multiply-add).
    """
    if not (_is_c_array(rows, 2) and _is_c_array(weights, 1) and _is_c_array(basis, 1)):
        return None
    sig = types.UniTuple(types.float64, 6)(rows, types.intp, weights, types.intp, types.intp, basis, types.intp,
                                           types.intp)

    def codegen(context, builder, signature, args):
        row_arr = context.make_array(signature.args[0])(context, builder, args[0])
        w_arr = context.make_array(signature.args[2])(context, builder, args[2])
        b_arr = context.make_array(signature.args[5])(context, builder, args[5])
        _, t_start, _, q_start, q_stop, _, u_start, n_inner = args
        vec = ir.VectorType(ir.DoubleType(), LANES)
        zero = ir.Constant(vec, [0.0] * LANES)
        idx = t_start.type
        row_ptr = builder.bitcast(row_arr.data, vec.as_pointer())
        partial = [cgutils.alloca_once_value(builder, zero) for _ in range(PARTIAL_SUMS)]
        inner = [cgutils.alloca_once_value(builder, zero) for _ in range(PARTIAL_SUMS)]

        def weigh(q, t, k_count):
            """The inner sums of the ``k_count`` weights from ``q`` on (rows from ``t``) into the
            partial sums ``0 .. k_count - 1``."""
            for k in range(k_count):
                builder.store(zero, inner[k])
            with cgutils.for_range(builder, n_inner) as loop:
                b = _splat(builder, builder.load(builder.gep(b_arr.data, [builder.add(u_start, loop.index)])), vec)
                for k in range(k_count):
                    ti = builder.add(t, builder.add(builder.mul(ir.Constant(idx, k), n_inner), loop.index))
                    row = builder.load(builder.gep(row_ptr, [ti]), align=8)
                    builder.store(_vector_fma(builder, row, b, builder.load(inner[k])), inner[k])
            for k in range(k_count):
                w = _splat(builder, builder.load(builder.gep(w_arr.data, [builder.add(q, ir.Constant(idx, k))])), vec)
                builder.store(_vector_fma(builder, builder.load(inner[k]), w, builder.load(partial[k])), partial[k])

        count = builder.sub(q_stop, q_start)
        groups = builder.sdiv(count, ir.Constant(idx, PARTIAL_SUMS))
        group_rows = builder.mul(ir.Constant(idx, PARTIAL_SUMS), n_inner)
        with cgutils.for_range(builder, groups) as loop:
            g = builder.mul(loop.index, ir.Constant(idx, PARTIAL_SUMS))
            weigh(builder.add(q_start, g), builder.add(t_start, builder.mul(loop.index, group_rows)), PARTIAL_SUMS)
        # the last weights, fewer than PARTIAL_SUMS, into the first partial sums
        done = builder.mul(groups, ir.Constant(idx, PARTIAL_SUMS))
        left = builder.sub(count, done)
        q_tail = builder.add(q_start, done)
        t_tail = builder.add(t_start, builder.mul(groups, group_rows))
        for k_count in range(1, PARTIAL_SUMS):
            with builder.if_then(builder.icmp_signed("==", left, ir.Constant(idx, k_count))):
                weigh(q_tail, t_tail, k_count)
        s = [builder.load(p) for p in partial]
        y = builder.fadd(builder.fadd(s[0], s[1]), builder.fadd(s[2], s[3]))
        lanes = [builder.extract_element(y, ir.Constant(ir.IntType(32), i)) for i in range(6)]
        return context.make_tuple(builder, signature.return_type, lanes)

    return sig, codegen


DOT_LANES = 4         # partial sums of :func:`dot` (one AVX2 vector)


def _dots(context, builder, arrays, pairs):
    """The sums ``sum_i a[i] b[i]`` of :func:`dot` for each ``(a, b)`` of ``pairs`` (indices into
    ``arrays``, array values), over the first array's length, in one loop: one vector accumulator
    per pair, so the pairs' chains of fused multiply-adds run side by side, each in :func:`dot`'s
    order."""
    n = builder.extract_value(arrays[0].shape, 0)
    vec = ir.VectorType(ir.DoubleType(), DOT_LANES)
    zero = ir.Constant(vec, [0.0] * DOT_LANES)
    lanes = ir.Constant(n.type, DOT_LANES)
    as_vec = [builder.bitcast(arr.data, vec.as_pointer()) for arr in arrays]
    acc = [cgutils.alloca_once_value(builder, zero) for _ in pairs]
    groups = builder.sdiv(n, lanes)
    with cgutils.for_range(builder, groups) as loop:
        loaded = [builder.load(builder.gep(p, [loop.index]), align=8) for p in as_vec]
        for (i, j), a in zip(pairs, acc, strict=True):
            builder.store(_vector_fma(builder, loaded[i], loaded[j], builder.load(a)), a)
    i32 = ir.IntType(32)
    totals = []
    for a in acc:
        v = builder.load(a)
        lane = [builder.extract_element(v, ir.Constant(i32, k)) for k in range(DOT_LANES)]
        totals.append(cgutils.alloca_once_value(builder, builder.fadd(builder.fadd(lane[0], lane[1]),
                                                                      builder.fadd(lane[2], lane[3]))))
    with cgutils.for_range_slice(builder, builder.mul(groups, lanes), n, ir.Constant(n.type, 1),
                                 inc=True) as (k, _):
        for (i, j), total in zip(pairs, totals, strict=True):
            x = builder.load(builder.gep(arrays[i].data, [k]))
            y = builder.load(builder.gep(arrays[j].data, [k]))
            builder.store(builder.fma(x, y, builder.load(total)), total)
    return [builder.load(total) for total in totals]


@intrinsic
def dot(typingctx, a, b):
    """``sum_i a[i] b[i]`` over ``len(a)`` (``b`` at least as long), C-contiguous float64 arrays:
    ``DOT_LANES`` partial sums, lane ``l`` over ``i = l (mod DOT_LANES)`` in order with fused
    multiply-adds, added pairwise ``(l0 + l1) + (l2 + l3)``; then the tail past the last whole
    group of lanes, in order."""
    if not (_is_c_array(a, 1) and _is_c_array(b, 1)):
        return None
    sig = types.float64(a, b)

    def codegen(context, builder, signature, args):
        arrays = [context.make_array(t)(context, builder, v) for t, v in zip(signature.args, args, strict=True)]
        return _dots(context, builder, arrays, [(0, 1)])[0]

    return sig, codegen


@intrinsic
def dot_3x2(typingctx, a0, a1, a2, b0, b1):
    """``(a0 . b0, a1 . b0, a2 . b0, a0 . b1, a1 . b1, a2 . b1)``, each bit for bit :func:`dot`'s,
    over ``len(a0)`` (the others at least as long), in one pass over the arrays."""
    if not all(_is_c_array(x, 1) for x in (a0, a1, a2, b0, b1)):
        return None
    sig = types.UniTuple(types.float64, 6)(a0, a1, a2, b0, b1)

    def codegen(context, builder, signature, args):
        arrays = [context.make_array(t)(context, builder, v) for t, v in zip(signature.args, args, strict=True)]
        sums = _dots(context, builder, arrays, [(0, 3), (1, 3), (2, 3), (0, 4), (1, 4), (2, 4)])
        return context.make_tuple(builder, signature.return_type, sums)

    return sig, codegen

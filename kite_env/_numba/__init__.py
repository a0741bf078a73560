"""The numba plumbing of the compiled kernels: their compile flags, the declarative layouts of the
flat vectors they share (:mod:`kite_env._numba.layout`), the cache guard
(:mod:`kite_env._numba.cache`) and the explicit SIMD helpers (:mod:`kite_env._numba.simd`).

Every kernel of the package is compiled with one of these flag sets: ``@njit(**JIT)``.
"""

# no fastmath flags: with them LLVM rounds a kernel differently when it compiles it in this process
# and when it loads it from the cache (inlining decides where it contracts and reassociates), so
# results would depend on whether the cache was warm (see .cache and tests/_numba/test_determinism.py);
# where vectorising needs a sum reordered, .simd says so explicitly
JIT = {"cache": True, "nogil": True}
# a kernel of the right-hand side's path that allocates nothing and only borrows the arrays it is
# handed (or views of them): compiled without numba's reference counting, whose atomic increments
# and decrements of every array argument at each call and return cost some 0.15 us of a steady
# 0.74 us right-hand side of deep_green, and 40 of a steady flow evaluation's 65 ns
# (scripts/rhs_cost.py); its caller keeps the arrays alive. numba refuses to compile an allocation
# under this flag set, so it cannot hide a leak
JIT_BORROW = {**JIT, "_nrt": False}
# a small kernel numba inlines into its caller at its IR level (the force blocks of the right-hand
# side: left to LLVM they stay calls that pass their tuples through memory, 7 % slower per
# right-hand side, scripts/rhs_cost.py)
JIT_INLINE = {**JIT, "inline": "always"}
# a kernel whose ``prange`` loop runs over numba's threads
JIT_PARALLEL = {**JIT, "parallel": True}

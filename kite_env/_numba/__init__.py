"""The numba plumbing of the compiled kernels: their compile flags, the cache guard
(:mod:`kite_env._numba.cache`) and the explicit SIMD helpers (:mod:`kite_env._numba.simd`)."""

# no fastmath flags: with them LLVM rounds a kernel differently when it compiles it in this process
# and when it loads it from the cache (inlining decides where it contracts and reassociates), so
# results would depend on whether the cache was warm (see .cache and tests/plant/test_determinism.py);
# where vectorising needs a sum reordered, .simd says so explicitly
JIT = {"cache": True, "nogil": True}

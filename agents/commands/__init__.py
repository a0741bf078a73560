"""The command-line tools: one module per command, each with ``main(argv) -> exit code``.

``kite-env COMMAND ...`` (:mod:`agents.cli`) runs them; ``scripts/COMMAND.py`` are thin callers of
the same ``main``.
"""

from __future__ import annotations


def set_threads(n: int) -> None:
    """Run torch (if installed) and numba's parallel kernels on ``n`` threads: on a few shared cores
    one thread each is several times faster than the defaults (measured: 58 s against 4.7 min for
    a short training run on 2 cores)."""
    if n < 1:
        raise SystemExit(f"--threads: must be at least 1, got {n}")
    import numba

    numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))
    try:
        import torch
    except ImportError:
        return
    torch.set_num_threads(n)

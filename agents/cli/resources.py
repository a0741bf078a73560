"""What a command runs on: the cores it is pinned to (``--cpu``) and its torch and numba threads
(``--threads``), for the commands of :mod:`agents.cli` (each a module with ``build_parser()`` and
``main(argv) -> exit code``; ``scripts/COMMAND.py`` are thin callers of the same ``main``)."""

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


def pin_to_cpus(cpus: str | None) -> None:
    """Run this process on the given cores (``"1"`` or ``"0,1"``; None leaves it free), so that
    two runs at a time on two cores do not share one. Set before torch or numba start threads,
    which inherit it."""
    if cpus is None:
        return
    import os

    try:
        wanted = {int(c) for c in str(cpus).split(",") if c.strip()}
    except ValueError:
        raise SystemExit(f"--cpu: expected core numbers like 1 or 0,1, got {cpus!r}") from None
    available = os.sched_getaffinity(0)
    if not wanted or not wanted <= available:
        raise SystemExit(f"--cpu: {sorted(wanted)} is not a subset of this process's cores {sorted(available)}")
    os.sched_setaffinity(0, wanted)


def add_resource_options(ap) -> None:
    """``--threads`` and ``--cpu`` on a command's parser (see :func:`use_resources`)."""
    ap.add_argument("--threads", type=int, default=1, help="torch and numba threads")
    ap.add_argument("--cpu", default=None, help="pin to these cores (e.g. 1, or 0,1)")


def use_resources(args) -> None:
    """Pin to ``args.cpu`` first (threads started later inherit it), then ``args.threads`` threads."""
    pin_to_cpus(args.cpu)
    set_threads(args.threads)

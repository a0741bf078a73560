"""A guard against stale compiled kernels in numba's cache.

numba keys a cached kernel on its own module's source only: a kernel of ``envs.step_kernel`` that
calls ``plant.kernel.rhs``, which calls the flow's kernels, is loaded from the cache after the flow's
module changed, with the old flow compiled into it. So the package keeps one stamp, a hash of every
module that holds kernels, next to each directory numba caches them in; :func:`check` (run by
``import kite_env`` before any kernel module is imported) deletes the package's cached kernels when
a stamp differs, and numba compiles them afresh. Editing, pulling or merging the package therefore
never runs stale code.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent.parent
STAMP_NAME = "kite_env-kernel-sources.sha256"
_KERNEL_MARKERS = (b"njit", b"intrinsic")


def kernel_sources() -> list[Path]:
    """The package's modules that define compiled kernels (or intrinsics they inline)."""
    here = Path(__file__).resolve()
    return sorted(p for p in PACKAGE_DIR.rglob("*.py")
                  if p != here and any(m in p.read_bytes() for m in _KERNEL_MARKERS))


def sources_stamp() -> str:
    h = hashlib.sha256()
    for path in kernel_sources():
        h.update(path.relative_to(PACKAGE_DIR).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def _probe():
    """A function whose only use is to ask numba's cache locators where this package caches."""


def cache_dir(source: Path) -> Path | None:
    """The directory numba caches the kernels of ``source`` in: the first of numba's own cache
    locators that accepts the file (``NUMBA_CACHE_DIR``, the in-tree ``__pycache__``, the user-wide
    cache, ...), or None if none does (numba then caches nothing)."""
    from numba.core.caching import CacheImpl

    for locator_class in CacheImpl._locator_classes:
        locator = locator_class.from_function(_probe, str(source))
        if locator is not None:
            return Path(locator.get_cache_path())
    return None


def cache_dirs() -> list[Path]:
    """Every directory numba caches this package's kernels in (one per subpackage in-tree)."""
    return sorted({d for d in map(cache_dir, kernel_sources()) if d is not None})


def check() -> bool:
    """Delete the package's cached kernels if its kernel sources changed since they were cached;
    returns whether it deleted anything."""
    directories = cache_dirs()
    stamp = sources_stamp()

    def current(directory: Path) -> bool:
        try:
            return (directory / STAMP_NAME).read_text().strip() == stamp
        except OSError:
            return False

    if all(current(d) for d in directories):
        return False
    # one kernel inlines another module's: a change anywhere makes every cached kernel stale
    stale = [p for d in directories if d.is_dir() for p in d.iterdir() if p.suffix in (".nbi", ".nbc")]
    for path in stale:
        path.unlink(missing_ok=True)
    for directory in directories:
        directory.mkdir(parents=True, exist_ok=True)
        stamp_file = directory / STAMP_NAME
        tmp = stamp_file.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(stamp + "\n")
        tmp.replace(stamp_file)      # atomic: a process starting now sees the old or the new stamp
    return bool(stale)

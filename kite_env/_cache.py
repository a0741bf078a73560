"""A guard against stale compiled kernels in numba's cache.

numba keys a cached kernel on its own module's source only: a kernel of ``_envcore`` that calls
``_core.rhs``, which calls ``flow.flow_eval_t``, is loaded from the cache after ``flow.py`` changed,
with the old flow compiled into it. So the package keeps one stamp, a hash of every module that
holds kernels, next to the cache; :func:`check` (run by ``import kite_env`` before any kernel
module is imported) deletes the package's cached kernels when the stamp differs, and numba
compiles them afresh. Editing, pulling or merging the package therefore never runs stale code.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
STAMP_NAME = "kite_env-kernel-sources.sha256"
_KERNEL_MARKERS = (b"njit", b"intrinsic")


def kernel_sources() -> list[Path]:
    """The package's modules that define compiled kernels (or intrinsics they inline)."""
    return sorted(p for p in PACKAGE_DIR.glob("*.py")
                  if p.name != "_cache.py" and any(m in p.read_bytes() for m in _KERNEL_MARKERS))


def sources_stamp() -> str:
    h = hashlib.sha256()
    for path in kernel_sources():
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def _probe():
    """A function whose only use is to ask numba's cache locators where this package caches."""


def cache_dir() -> Path | None:
    """The directory numba caches this package's kernels in: the first of numba's own cache
    locators that accepts the package's files (``NUMBA_CACHE_DIR``, the in-tree ``__pycache__``,
    the user-wide cache, ...), or None if none does (numba then caches nothing)."""
    from numba.core.caching import CacheImpl

    for locator_class in CacheImpl._locator_classes:
        locator = locator_class.from_function(_probe, str(PACKAGE_DIR / "_core.py"))
        if locator is not None:
            return Path(locator.get_cache_path())
    return None


def check() -> bool:
    """Delete the package's cached kernels if its kernel sources changed since they were cached;
    returns whether it deleted anything."""
    directory = cache_dir()
    if directory is None:
        return False
    stamp = sources_stamp()
    stamp_file = directory / STAMP_NAME
    try:
        if stamp_file.read_text().strip() == stamp:
            return False
    except OSError:
        pass
    stale = [p for p in directory.iterdir() if p.suffix in (".nbi", ".nbc")]
    for path in stale:
        path.unlink(missing_ok=True)
    tmp = stamp_file.with_suffix(f".{os.getpid()}.tmp")
    tmp.write_text(stamp + "\n")
    tmp.replace(stamp_file)          # atomic: a process starting now sees the old or the new stamp
    return bool(stale)

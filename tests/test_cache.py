"""The stale-cache guard: an edit in any kernel module empties numba's cache of the package, and
nothing else does."""

import shutil
from pathlib import Path

import pytest

from kite_env import _cache


@pytest.fixture
def package(tmp_path, monkeypatch):
    """A copy of the package's sources and a cache directory of its own, holding two kernels."""
    src = tmp_path / "kite_env"
    shutil.copytree(_cache.PACKAGE_DIR, src, ignore=shutil.ignore_patterns("__pycache__"))
    cache = tmp_path / "cache"
    cache.mkdir()
    monkeypatch.setattr(_cache, "PACKAGE_DIR", src)
    monkeypatch.setattr(_cache, "cache_dir", lambda: cache)
    return src, cache


def _cached_kernels(cache):
    for name in ("_core.rhs-329.py311.nbi", "_core.rhs-329.py311.1.nbc"):
        (cache / name).write_bytes(b"kernel")
    return sorted(p.name for p in cache.iterdir() if p.suffix in (".nbi", ".nbc"))


def test_unchanged_sources_keep_the_cache(package):
    src, cache = package
    _cache.check()                           # stamps the sources
    kernels = _cached_kernels(cache)
    assert not _cache.check()
    assert sorted(p.name for p in cache.iterdir() if p.suffix in (".nbi", ".nbc")) == kernels


@pytest.mark.parametrize("module", ["flow.py", "turbulence.py", "_core.py"])
def test_an_edit_in_a_kernel_module_empties_the_cache(package, module):
    """flow and turbulence are compiled into _core's and _envcore's cached kernels, which numba
    would load unchanged after an edit of flow.py alone."""
    src, cache = package
    _cache.check()
    _cached_kernels(cache)
    (src / module).write_text((src / module).read_text() + "\n# edited\n")
    assert _cache.check()
    assert not [p for p in cache.iterdir() if p.suffix in (".nbi", ".nbc")]
    assert (cache / _cache.STAMP_NAME).read_text().strip() == _cache.sources_stamp()


def test_the_kernel_modules_are_found():
    names = {p.name for p in _cache.kernel_sources()}
    assert {"_core.py", "_envcore.py", "flow.py", "turbulence.py", "hydro.py", "contact.py"} <= names
    assert "env.py" not in names                 # no kernels: editing it keeps the cache


def test_the_cache_directory_is_where_numba_caches_the_kernels():
    from kite_env import _core, _envcore

    assert _cache.cache_dir() == Path(_core.rhs._cache._cache_path) == Path(_envcore.env_step_serial._cache._cache_path)

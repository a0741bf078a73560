"""The stale-cache guard: an edit in any kernel module empties numba's cache of the package, and
nothing else does."""

import shutil
from pathlib import Path

import pytest

from kite_env._numba import cache as _cache


@pytest.fixture
def package(tmp_path, monkeypatch):
    """A copy of the package's sources, each subpackage with a cache directory of its own (as
    numba's in-tree ``__pycache__`` are), two of them holding two kernels each."""
    src = tmp_path / "kite_env"
    shutil.copytree(_cache.PACKAGE_DIR, src, ignore=shutil.ignore_patterns("__pycache__"))
    caches = tmp_path / "caches"
    monkeypatch.setattr(_cache, "PACKAGE_DIR", src)
    monkeypatch.setattr(_cache, "cache_dir", lambda source: caches / source.parent.relative_to(src))
    return src, caches


def _cached_kernels(caches):
    for wing, name in (("plant", "kernel.rhs-329.py311"), ("envs", "step_kernel.env_step_one-172.py311")):
        (caches / wing).mkdir(parents=True, exist_ok=True)
        for suffix in (".nbi", ".1.nbc"):
            (caches / wing / (name + suffix)).write_bytes(b"kernel")
    return _kernels(caches)


def _kernels(caches):
    return sorted(p.relative_to(caches).as_posix() for p in caches.rglob("*") if p.suffix in (".nbi", ".nbc"))


def test_unchanged_sources_keep_the_cache(package):
    src, caches = package
    _cache.check()                           # stamps the sources
    kernels = _cached_kernels(caches)
    assert not _cache.check()
    assert _kernels(caches) == kernels


@pytest.mark.parametrize("module", ["flow/tidal_flow.py", "flow/turbulence.py", "plant/kernel.py",
                                    "hydro/surface.py"])
def test_an_edit_in_a_kernel_module_empties_every_cache(package, module):
    """The flow's and the surface's kernels are compiled into the plant's and the envs' cached
    kernels, in other directories, which numba would load unchanged after an edit of the flow
    alone."""
    src, caches = package
    _cache.check()
    _cached_kernels(caches)
    (src / module).write_text((src / module).read_text() + "\n# edited\n")
    assert _cache.check()
    assert not _kernels(caches)
    for directory in _cache.cache_dirs():
        assert (directory / _cache.STAMP_NAME).read_text().strip() == _cache.sources_stamp()


def test_the_kernel_modules_are_found():
    names = {p.relative_to(_cache.PACKAGE_DIR).as_posix() for p in _cache.kernel_sources()}
    assert {"plant/kernel.py", "envs/step_kernel.py", "flow/tidal_flow.py", "flow/turbulence.py", "hydro/surface.py",
            "plant/contact.py", "_numba/simd.py", "plant/forces.py",
            # the layouts' offsets are compiled into kernels of other modules: their sources count too
            "plant/layout.py", "envs/layout.py", "_numba/layout.py"} <= names
    assert "envs/tidal_kite_env.py" not in names          # no kernels: editing it keeps the cache


def test_the_cache_directories_are_where_numba_caches_the_kernels():
    from kite_env.envs import step_kernel
    from kite_env.flow import tidal_flow
    from kite_env.plant import kernel

    for module, kernel_fn in ((kernel, kernel.rhs), (step_kernel, step_kernel.env_step_serial),
                              (tidal_flow, tidal_flow.flow_eval_t)):
        assert _cache.cache_dir(Path(module.__file__)) == Path(kernel_fn._cache._cache_path)
        assert Path(kernel_fn._cache._cache_path) in _cache.cache_dirs()

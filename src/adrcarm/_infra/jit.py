"""``njit`` with a disk cache that cannot serve stale code.

Numba's own ``cache=True`` keys a function's cache on its own source file only, but a compiled
function contains the code of every compiled function it calls: after an edit of a callee in
another module the caller's cache still holds the old callee (a friction function changed to
return 3.0 still returns 1.0 inside the cached plant kernel). Here every function of adrcarm compiled with
:func:`njit` is keyed on a hash of **all** of adrcarm's Python sources, so an edit anywhere in the
package invalidates every cached function of the package (tests/sim/test_jit_cache.py edits a
callee in a temporary copy of the package and sees the change in its callers).

Functions from outside the package (a user's compiled controller task) are never cached by this
decorator; the simulation loop that calls them is not cached either.

Several processes may compile into one cache at once (pytest-xdist workers, a study's Dask
workers, ``adrcarm reproduce``'s pool, all starting cold). Each of numba's files is written
atomically, but a function's index (signature -> data file) is read, extended and written back
without a lock: two processes saving two signatures of one function at once can lose one entry,
or leave the index naming for one signature the data file the other process wrote. Saves here
hold an exclusive ``flock`` of ``.adrcarm-save.lock`` in the cache folder (POSIX; elsewhere
numba's own behaviour), so each index update sees the one before it; loads need no lock, since
an entry is only ever added after its number was unused (tests/sim/test_jit_cache.py).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
from pathlib import Path

try:
    import fcntl
except ImportError:  # not POSIX: numba's unlocked saves
    fcntl = None

import numba
from numba.core.caching import CompileResultCacheImpl, FunctionCache, UserWideCacheLocator

__all__ = ["njit", "package_source_hash"]

PACKAGE = _PACKAGE = Path(__file__).resolve().parent.parent   # the adrcarm package


@functools.lru_cache(maxsize=None)
def package_source_hash(root: str = str(_PACKAGE)) -> str:
    """SHA-256 over the relative paths and contents of every ``.py`` file under ``root``."""
    h = hashlib.sha256()
    for path in sorted(Path(root).rglob("*.py")):
        h.update(str(path.relative_to(root)).encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


class _PackageLocator(UserWideCacheLocator):
    """The user-wide numba cache directory, a sub-directory per package source hash, and the
    package hash as every function's source stamp."""

    def __init__(self, py_func, py_file):
        super().__init__(py_func, py_file)
        if numba.config.CACHE_DIR:      # NUMBA_CACHE_DIR, as numba's own locators honour it
            self._cache_path = os.path.join(numba.config.CACHE_DIR,
                                            self.get_suitable_cache_subpath(py_file))
        self._cache_path = os.path.join(self._cache_path, "adrcarm-" + package_source_hash()[:16])

    def get_source_stamp(self):
        return package_source_hash()

    @classmethod
    def from_function(cls, py_func, py_file):
        if not Path(py_file).resolve().is_relative_to(_PACKAGE):
            return None
        return super().from_function(py_func, py_file)


class _PackageCacheImpl(CompileResultCacheImpl):
    _locator_classes = [_PackageLocator]


class _PackageCache(FunctionCache):
    _impl_class = _PackageCacheImpl

    def _save_overload(self, sig, data):
        if not self._enabled:
            return
        self._impl.locator.ensure_cache_path()          # the lock file lives in the folder
        with _save_lock(self._cache_path):
            super()._save_overload(sig, data)


@contextlib.contextmanager
def _save_lock(folder: str):
    """An exclusive lock of ``folder`` among processes (and threads: each call opens the file)."""
    if fcntl is None:
        yield
        return
    fd = os.open(os.path.join(folder, ".adrcarm-save.lock"), os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)                                    # releases the lock


def njit(fn=None, *, refcount: bool = True, **options):
    """``numba.njit`` whose disk cache is invalidated by an edit of any adrcarm source (see the
    module docstring). ``ADRCARM_NUMBA_CACHE=0`` in the environment turns the cache off.

    ``refcount=False`` compiles without numba's reference counting of arrays (its runtime, NRT):
    for functions that only read and write arrays their callers own and allocate nothing (a
    controller's tasks on its records, which live as long as the run). numba otherwise counts a
    reference up and down, an atomic operation each, for every array of every record a function
    takes, at every call: for a task on records of some 50 arrays that was most of its cost. A
    function that allocates does not compile so (numba finds no implementation of the allocation).
    """
    options.pop("cache", None)
    if not refcount:
        options["_nrt"] = False

    def wrap(f):
        disp = numba.njit(**options)(f)
        if os.environ.get("ADRCARM_NUMBA_CACHE", "1") != "0":
            try:
                disp._cache = _PackageCache(f)
            except RuntimeError:      # no writable cache directory: compile in memory
                pass
        return disp

    return wrap(fn) if fn is not None else wrap

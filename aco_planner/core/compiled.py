"""
The compiled loops' decorator and clock: numba's ``njit`` with the GIL released.

Every compiled loop of the core is decorated with :func:`njit` from here.  :func:`monotonic`
reads the clock of ``time.perf_counter`` (``CLOCK_MONOTONIC`` on Linux) from compiled code
by a direct call of ``clock_gettime``: no object-mode block, so no GIL taken back and nothing
compiled on a loop's first look at the clock (an object-mode block is compiled on its first
run in each process, 0.1 s and more).  Without numba the functions run as they are.
"""

import functools
import hashlib
from pathlib import Path
import time

PACKAGE = Path(__file__).resolve().parents[1]      # aco_planner/


@functools.lru_cache(maxsize=None)
def package_stamp() -> bytes:
    """
    Return a hash of every Python source of the package: the stamp of its compiled loops.

    numba keys a cached loop by its own file's contents only, while a loop holds the code of
    the loops it calls in other files (inlined, with their constants): a loop whose file did
    not change would load a stale copy of a callee that did.  The package's loops are
    therefore cached under this stamp (:func:`_package_locators`), so that a change to any of
    its files compiles them all again.
    """
    digest = hashlib.sha256()
    for path in sorted(PACKAGE.rglob('*.py')):
        digest.update(str(path.relative_to(PACKAGE)).encode())
        digest.update(path.read_bytes())
    return digest.digest()


def _package_locators(caching):
    """Put numba cache locators that stamp the package's loops with :func:`package_stamp` first."""
    def stamped(base):
        class Locator(base):
            def get_source_stamp(self):
                return package_stamp()

            @classmethod
            def from_function(cls, py_func, py_file):
                if not Path(py_file).resolve().is_relative_to(PACKAGE):
                    return None
                return super().from_function(py_func, py_file)

        Locator.__name__ = Locator.__qualname__ = 'Package' + base.__name__
        return Locator

    def named(name):                         # (numba before 0.61 kept them private)
        return getattr(caching, name, None) or getattr(caching, '_' + name)

    impl = named('CacheImpl')
    bases = [named('UserProvidedCacheLocator'), named('InTreeCacheLocator'),
             named('UserWideCacheLocator')]
    impl._locator_classes = [stamped(b) for b in bases] + list(impl._locator_classes)


try:  # pragma: no cover - numba is a pinned requirement; the fallback keeps the core usable
    import numpy as np
    from numba import njit as _numba_njit, types
    from numba.core import caching as _caching

    try:
        _package_locators(_caching)
    except AttributeError:     # another numba's internals: each loop stamped by its own file
        pass

    def njit(*args, **kwargs):
        """
        Return numba's ``njit`` of the function, releasing the GIL while it runs.

        The compiled loops touch no Python object, so a node's callbacks (a cloud being taken
        in) run on another core beside a plan.
        """
        kwargs.setdefault('nogil', True)
        return _numba_njit(*args, **kwargs)

    CLOCK_MONOTONIC = 1                     # Linux's id of the clock time.perf_counter reads
    # int clock_gettime(clockid_t, struct timespec *): the struct's address passed as an integer
    _clock_gettime = types.ExternalFunction('clock_gettime', types.int32(types.int32,
                                                                         types.intp))

    @njit(cache=True)
    def monotonic():
        """Return ``time.perf_counter()`` [s], from compiled code."""
        ts = np.empty(2, dtype=np.int64)                  # tv_sec, tv_nsec
        _clock_gettime(CLOCK_MONOTONIC, ts.ctypes.data)
        return ts[0] + 1e-9 * ts[1]
except ImportError:  # pragma: no cover

    def njit(*args, **kwargs):
        """Return the function unchanged (numba is absent)."""
        if args and callable(args[0]):
            return args[0]
        return lambda f: f

    def monotonic():
        """Return ``time.perf_counter()`` [s]."""
        return time.perf_counter()

"""
The compiled loops' decorator and clock: numba's ``njit`` with the GIL released.

Every compiled loop of the core is decorated with :func:`njit` from here.  :func:`monotonic`
reads the clock of ``time.perf_counter`` (``CLOCK_MONOTONIC`` on Linux) from compiled code
by a direct call of ``clock_gettime``: no object-mode block, so no GIL taken back and nothing
compiled on a loop's first look at the clock (an object-mode block is compiled on its first
run in each process, 0.1 s and more).  Without numba the functions run as they are.
"""

import time

try:  # pragma: no cover - numba is a pinned requirement; the fallback keeps the core usable
    import numpy as np
    from numba import njit as _numba_njit, types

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

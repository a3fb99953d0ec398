"""
The compiled loops' decorator: numba's ``njit`` with the GIL released, or plain Python.

Every compiled loop of the core is decorated with :func:`njit` from here; ``objmode`` runs a
block in Python inside one (the clock).  Without numba the functions run as they are.
"""

import warnings

try:  # pragma: no cover - numba is a pinned requirement; the fallback keeps the core usable
    from numba import njit as _numba_njit, NumbaWarning, objmode

    # the clock is read in an objmode block, which takes the GIL back on purpose
    warnings.filterwarnings('ignore', message="Code running in object mode won't allow",
                            category=NumbaWarning)

    def njit(*args, **kwargs):
        """
        Return numba's ``njit`` of the function, releasing the GIL while it runs.

        The compiled loops touch no Python object (the clock is read in an ``objmode``
        block, which takes the GIL back), so a node's callbacks (a cloud being taken in) run
        on another core beside a plan.
        """
        kwargs.setdefault('nogil', True)
        return _numba_njit(*args, **kwargs)
except ImportError:  # pragma: no cover
    import contextlib

    def njit(*args, **kwargs):
        """Return the function unchanged (numba is absent)."""
        if args and callable(args[0]):
            return args[0]
        return lambda f: f

    def objmode(**kwargs):
        """Run the block as it is (numba is absent)."""
        return contextlib.nullcontext()

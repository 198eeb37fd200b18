"""The one place for Numba JIT options of the whole project.

Both packages compile with these options. ``fastmath`` is off everywhere, and
must stay off in :mod:`certify`: reassociation turns ``(0 - inf) + inf`` from
NaN into 0.0 and contraction into FMA changes rounding, either of which breaks
the outward-rounding argument of :mod:`certify.intervals`. The fast map shares
those interval kernels, so it inherits the same option (a test walks the AST of
``certify/`` and fails on any ``fastmath=``).

``cache=True`` writes compiled kernels to ``__pycache__`` so that a user's
second run skips compilation (the alternative, ahead-of-time compilation, would
need a build step in ``pip install``).
"""
import numba

#: options for serial kernels
JIT_OPTIONS = dict(cache=True, nogil=True, error_model="numpy")
#: options for kernels that run ``prange`` loops over boxes
PARALLEL_OPTIONS = dict(JIT_OPTIONS, parallel=True)


def jit(func):
    """Compile ``func`` as a serial, cached, non-fastmath kernel."""
    return numba.njit(**JIT_OPTIONS)(func)


def pjit(func):
    """Compile ``func`` as a parallel (``prange``) cached kernel."""
    return numba.njit(**PARALLEL_OPTIONS)(func)

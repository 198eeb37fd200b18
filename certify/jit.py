"""The one place for Numba JIT options of the whole project.

Both packages compile with these options. ``fastmath`` is off everywhere, and
must stay off in :mod:`certify`: reassociation turns ``(0 - inf) + inf`` from
NaN into 0.0 and contraction into FMA changes rounding, either of which breaks
the outward-rounding argument of :mod:`certify.intervals`. The fast map shares
those interval kernels, so it inherits the same option (a test walks the AST of
``certify/`` and fails on any ``fastmath=``).

``cache=True`` writes compiled kernels to disk so that a user's second run
skips compilation (the alternative, ahead-of-time compilation, would need a
build step in ``pip install``). Numba invalidates a cached kernel when its own
source file changes, not when a kernel it calls in another file does: a cached
``certify.boxes`` kernel would go on running an old ``certify.intervals``.
So the cache lives in a folder named by a hash of every source file of the
two packages that holds kernels (``~/.cache/udom/numba-<hash>``, or under ``UDOM_CACHE_DIR``):
any change of any kernel starts a fresh cache. ``NUMBA_CACHE_DIR``, when set,
is left alone.
"""
import hashlib
import os
import warnings
from pathlib import Path

import numba
from numba.core.errors import NumbaExperimentalFeatureWarning


def _cache_dir() -> str:
    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha256(numba.__version__.encode())
    for pkg in ("certify", "octree"):
        # subpackages too: a kernel module may live in a folder of a package
        for f in sorted((root / pkg).rglob("*.py")):
            text = f.read_bytes()
            # only modules that hold kernels: editing the CLI keeps the cache
            if b"@jit" in text or b"@pjit" in text or f == Path(__file__).resolve():
                h.update(f.relative_to(root).as_posix().encode())
                h.update(text)
    base = os.environ.get("UDOM_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"),
        "udom")
    return os.path.join(base, "numba-" + h.hexdigest()[:16])


# The box tests take compiled polynomial kernels as first-class functions
# (certify.boxes.box_kernels): one compiled and cached box test serves every
# kernel. Numba calls the feature experimental and warns at each compilation;
# it is tested here (tests/test_codegen.py), so the warning is only noise.
warnings.filterwarnings("ignore", message="First-class function type feature is experimental",
                        category=NumbaExperimentalFeatureWarning)

if not os.environ.get("NUMBA_CACHE_DIR"):
    numba.config.CACHE_DIR = _cache_dir()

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

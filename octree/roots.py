"""Roots of a float polynomial in a kernel, without allocation.

The float labels of :mod:`octree.generic` find the real roots of a reduced DKP
polynomial at every labelled point. ``np.roots`` in Numba builds the companion
matrix and calls LAPACK's ``zgeev`` through ``np.linalg.eigvals``: eight
arrays a call (the coefficients' slices and copies, the matrix and its Fortran
copy, the eigenvalues, LAPACK's workspace after a size query). Here the same
``zgeev`` (SciPy's ``cython_lapack``, the routine Numba itself calls) runs on
the same companion matrix in the caller's scratch (:func:`roots_work`), so the
roots are bit for bit those of ``np.roots`` (a test compares them).

The workspace size does not change the result: for the orders here (at most
``MAX_ORDER``) ``zgehrd`` reduces to Hessenberg form unblocked (its block size,
32 or more, is not below the order) and ``zhseqr`` runs ``zlahqr`` (orders below
75), whatever ``lwork`` allows. The rejected alternative, a real-root isolator
(Sturm sequence and bisection), would drop the roots' small imaginary parts
that the labels accept as real near a double root (``|Im z| <= 1e-7 (1 + |Re
z|)``), and so move labels next to tangencies.

Examples
--------
>>> import numpy as np
>>> rw = roots_work(4)
>>> out = np.empty(4, dtype=np.complex128)
>>> c = np.array([-2.0, 0.0, 1.0])          # x^2 - 2, ascending
>>> n = poly_roots(c, 2, out, rw)
>>> sorted(round(float(z.real), 12) for z in out[:n])
[-1.414213562373, 1.414213562373]
"""
import llvmlite.binding as ll
import numpy as np
from numba import types
from numba.extending import get_cython_function_address

from certify.jit import jit

#: largest polynomial order the scratch of :func:`roots_work` is sized for
MAX_ORDER = 64

# called by symbol name, not as a ctypes pointer: a kernel holding a ctypes
# pointer cannot be cached on disk, and the label kernels would then compile
# again in every process; a named symbol is resolved when the cached kernel loads
ll.add_symbol("udom_scipy_zgeev",
              get_cython_function_address("scipy.linalg.cython_lapack", "zgeev"))
_ZGEEV = types.ExternalFunction("udom_scipy_zgeev", types.void(*([types.voidptr] * 14)))

# LAPACK's workspace, complex entries per order: at least 2n (zgeev's minimum);
# more only lets zgehrd block, which it does not at these orders
_LWORK = 66


@jit
def roots_work(order):
    """Scratch of :func:`poly_roots` for polynomials of degree at most ``order``.

    ``(a, w, vl, work, rwork, ints, jobs)``: the companion matrix (Fortran order,
    flat), the eigenvalues, a dummy for the eigenvectors (not computed), LAPACK's
    complex and real workspaces, the integer arguments, the ``'N'`` job codes.
    """
    n = max(order, 1)
    if n > MAX_ORDER:
        raise ValueError("polynomial order above octree.roots.MAX_ORDER")
    ints = np.zeros(8, dtype=np.int32)
    jobs = np.full(2, ord("N"), dtype=np.uint8)
    return (np.zeros(n * n, dtype=np.complex128), np.zeros(n, dtype=np.complex128),
            np.zeros(1, dtype=np.complex128), np.zeros(_LWORK * n, dtype=np.complex128),
            np.zeros(2 * n, dtype=np.float64), ints, jobs)


@jit
def poly_roots(c, deg, out, rw):
    """Roots of ``c[0] + c[1] x + ... + c[deg] x^deg`` (real coefficients), as
    ``np.roots(c[deg::-1].astype(np.complex128))`` gives them, in ``out``.

    Parameters
    ----------
    c : (>= deg + 1,) float64
        Coefficients, ascending.
    deg : int
        The degree taken (``c[deg]`` the leading coefficient; leading zeros are
        skipped as ``np.roots`` skips them).
    out : (>= deg,) complex128
        Receives the roots: the companion matrix's eigenvalues, then one 0 per
        zero constant coefficient.
    rw : tuple
        Scratch from :func:`roots_work` (order at least ``deg``).

    Returns
    -------
    int
        The number of roots written.
    """
    a, w, vl, work, rwork, ints, jobs = rw
    top = deg
    while top >= 0 and c[top] == 0.0:
        top -= 1
    if top < 0:
        return 0
    low = 0
    while c[low] == 0.0:
        low += 1
    # p (descending) = c[top], ..., c[low]; np.roots' companion matrix: first
    # row -p[1:] / p[0] (complex division, as np.roots divides), ones below
    n = top - low                       # the matrix order
    if n > 0:
        lead = complex(c[top], 0.0)
        for k in range(n * n):
            a[k] = 0.0
        for j in range(n):
            q = -complex(c[top - 1 - j], 0.0) / lead
            if not (np.isfinite(q.real) and np.isfinite(q.imag)):
                # as np.linalg.eigvals refuses a matrix with infs or NaNs
                raise ValueError("non-finite companion matrix")
            a[j * n] = q                  # row 0, column j
        for i in range(1, n):
            a[i + (i - 1) * n] = 1.0      # row i, column i - 1
        ints[0] = n                       # N, LDA
        ints[1] = n
        ints[2] = 1                       # LDVL, LDVR
        ints[3] = work.shape[0]           # LWORK
        ints[4] = 0                       # INFO
        _ZGEEV(jobs[0:].ctypes, jobs[1:].ctypes, ints[0:].ctypes, a.ctypes, ints[1:].ctypes,
               w.ctypes, vl.ctypes, ints[2:].ctypes, vl.ctypes, ints[2:].ctypes, work.ctypes,
               ints[3:].ctypes, rwork.ctypes, ints[4:].ctypes)
        if ints[4] != 0:
            raise ValueError("zgeev did not converge")
        for k in range(n):
            out[k] = w[k]
    for k in range(low):
        out[n + k] = 0.0
    return n + low

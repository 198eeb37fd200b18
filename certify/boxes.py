"""Rigorous signs of the model's functions over boxes (the one box test).

Both the fast map (:mod:`octree.labels`, to decide which boxes to accept) and
the certifier (:mod:`certify.maps`, to prove each leaf) call these kernels, so
the test that accepts a leaf and the test that proves it are one routine.

Workspace box (x, y, phi): :func:`ws_signs` returns three three-valued signs

* ``reach``: +1 every pose reachable (``|y| < l2`` and ``|x + b cos phi| <
  l3``, section IV.A), -1 none reachable, 0 undecided;
* ``sp``: sign of S_P (section IV.B) over the box, 0 if not proved;
* ``sc``: sign of S_C (section IV.E) over the box, 0 if not proved.

Joint box (rho1, alpha2, alpha3): :func:`jt_signs` returns the signs of
``cos alpha2``, ``sin alpha3`` (the working mode, S_s) and of the DKP
discriminant (eq. 11). Polynomials come as a bank of exact-coefficient
arrays (:func:`certify.algebra.kernel_polynomials`): rows 0-3 the form
``[P, dP/dv1, dP/dv2, dP/dv3]`` of S_P (workspace) or of eq. (11) (joint),
rows 4-7 that of S_C. The box tests evaluate them through compiled kernels
(:func:`box_kernels`, straight-line outward-rounded code of
:func:`certify.codegen.compile_runtime`), passed as first-class functions:
the value rows first, the whole bank only where a value straddles 0. The
rejected alternative, a kernel per bank called as a global, would compile
every box test again for each geometry and slice value (Numba caches a
function taking a dispatcher per dispatcher, and not across processes).

Tightening: the kernel's enclosure (each polynomial in the evaluation order
the generator chose on sample boxes: power form or a sparse Horner scheme,
:func:`certify.codegen.choose_form`) is tried first; when it straddles 0 the
mean-value form ``P(m) + sum_i dP/dv_i(box) (v_i - m_i)`` with the exact
gradient is intersected with it. No evaluation order alone does what the
mean-value form does: it removes the clouds of undecided boxes around the
cusps of S_C = 0 (boundary leaves then grow about x2 per level, as a curve
allows).
"""
import numpy as np

from . import intervals as ia
from .jit import jit


@jit
def _mean_value_sign(nat, mv, fl, fh, r, d1, d2, d3, f1, f2, f3):
    """Sign of ``nat`` intersected with the mean-value form of the value row ``r``.

    ``P(mid) + sum_i dP/dv_i(box) f_i (v_i - mid_i)``: ``mv`` is the
    enclosure of ``P`` at the midpoint, ``fl, fh`` the full bank over the
    box (the gradient rows ``r + 1 .. r + 3``), ``d1..d3`` the box minus its
    midpoint along the three coordinates ((0, 0) for a thin one), ``f1..f3``
    the chain-rule factors of the derivative rows (1 where the variable is
    the coordinate).
    """
    for j, dj, fj in ((1, d1, f1), (2, d2, f2), (3, d3, f3)):
        if dj[0] == 0.0 and dj[1] == 0.0:
            continue  # a thin coordinate
        gj = (fl[r + j], fh[r + j])
        mv = ia.add(mv, ia.mul(ia.mul(gj, fj), dj))
    return ia.sign(ia.intersect(nat, mv))


#: the two spaces (``octree.labels`` and ``octree.spaces`` use these codes)
WORKSPACE, JOINT = 0, 1
#: the coordinates of each space, in the order of a box's bounds
COORDS = {WORKSPACE: ("x", "y", "phi"), JOINT: ("rho1", "alpha2", "alpha3")}
#: the angle coordinates (periodic, in ``[-pi, pi)``)
ANGLES = frozenset({"phi", "alpha2", "alpha3"})

#: boxes handled per block of a parallel loop; each block allocates its
#: scratch arrays once (an allocation per box cost more than the box test)
BLOCK = 256


#: the value rows of each space's bank (the rest are their gradient rows)
VALUE_ROWS = {0: (0, 4), 1: (0,)}


@jit
def scratch(nv):
    """Work arrays of one box test: (vlo, vhi, mlo, mhi, (ol, oh), (ml, mh), (fl, fh)):
    the box and its midpoint, the value rows over the box and at the midpoint,
    the full bank over the box (8 polynomials at most)."""
    return (np.empty(nv), np.empty(nv), np.empty(nv), np.empty(nv),
            (np.empty(8), np.empty(8)), (np.empty(8), np.empty(8)),
            (np.empty(8), np.empty(8)))


@jit
def tables(vlo, vhi, mlo, mhi, dmax):
    """Power tables of a box ``[vlo, vhi]`` and of its midpoint enclosure (allocating)."""
    nv = vlo.shape[0]
    tb = (np.empty((nv, dmax + 1)), np.empty((nv, dmax + 1)))
    tm = (np.empty((nv, dmax + 1)), np.empty((nv, dmax + 1)))
    ia.power_table(vlo, vhi, dmax, tb[0], tb[1])
    ia.power_table(mlo, mhi, dmax, tm[0], tm[1])
    return tb, tm


def box_kernels(bank, space: int):
    """``kb = (kv, cv, kf, cf)``, the compiled polynomials of a box test.

    ``kv`` encloses the value rows of the bank (:data:`VALUE_ROWS`), ``kf``
    the whole bank (values and gradient rows); ``cv``, ``cf`` are their
    coefficient arrays. A kernel returns 1 for a box outside its fast path
    (non-finite, reversed or huge ends); the box tests then leave the sign
    open, which is always sound. Both kernels are runtime-coefficient kernels
    (:func:`certify.codegen.compile_runtime`): one compiled kernel per
    polynomial pattern, so every geometry and slice value shares it, and
    the box tests taking them are compiled once.
    """
    hit = _KB.get((id(bank), space))
    if hit is not None and hit[0] is bank:
        return hit[1]
    from .codegen import compile_runtime
    # the scratch of a box test holds 8 enclosures and the space's variables
    # (a kernel does no bounds check)
    nv = 4 if space == WORKSPACE else 3
    if len(bank.offsets) - 1 > 8 or len(bank.names) != nv:
        raise ValueError(f"a box test's bank has at most 8 polynomials in {nv} variables, "
                         f"got {len(bank.offsets) - 1} in {len(bank.names)}")
    v = compile_runtime(bank, rows=VALUE_ROWS[space])
    f = compile_runtime(bank)
    kb = (v.kernel, v.cf, f.kernel, f.cf)
    # per bank object (the banks of slice_bank are cached objects): keying the
    # kernels costs 0.4 ms, paid per call by leaf_signs on every level otherwise
    if len(_KB) >= 64:
        _KB.pop(next(iter(_KB)))
    _KB[(id(bank), space)] = (bank, kb)
    return kb


#: box_kernels' results by bank object (the bank is held, so its id stays its own)
_KB: dict = {}


@jit
def _delta(V, m):
    # V - m, or (0, 0) for a thin coordinate (no derivative term)
    if V[0] == V[1]:
        return (0.0, 0.0)
    return ia.sub(V, (m, m))


@jit
def ws_signs(blo, bhi, mid, g, kb, sc):
    """(reach, sp, sc) three-valued signs over a workspace box (module notes).

    ``mid`` is a point of the box (its centre); ``kb`` the kernels of
    :func:`box_kernels`, ``sc`` a :func:`scratch` of 4 variables. ``sp`` and
    ``sc`` are computed only where ``reach = +1`` (0 otherwise); the sign of
    S_C is reported only where ``sp != 0``.
    """
    l2, l3, b = g[0], g[1], g[3]
    X = (blo[0], bhi[0])
    Y = (blo[1], bhi[1])
    P = (blo[2], bhi[2])
    C = ia.cos(P)
    S = ia.sin(P)
    W = ia.add(X, ia.scale(b, C))
    inside = Y[0] > -l2 and Y[1] < l2 and W[0] > -l3 and W[1] < l3
    outside = Y[1] <= -l2 or Y[0] >= l2 or W[1] <= -l3 or W[0] >= l3
    if outside:
        return -1, 0, 0
    if not inside:
        return 0, 0, 0
    vlo, vhi, mlo, mhi = sc[0], sc[1], sc[2], sc[3]
    ol, oh = sc[4]
    vlo[0], vlo[1], vlo[2], vlo[3] = X[0], Y[0], C[0], S[0]
    vhi[0], vhi[1], vhi[2], vhi[3] = X[1], Y[1], C[1], S[1]
    if kb[0](vlo, vhi, kb[1], ol, oh) != 0:
        return 1, 0, 0      # outside the kernels' fast path (never for a finite map box)
    nat_p = (ol[0], oh[0])
    nat_c = (ol[1], oh[1])
    sp = ia.sign(nat_p)
    scs = ia.sign(nat_c)
    if sp != 0 and scs != 0:
        return 1, sp, scs
    # the mean-value forms: the value rows at the midpoint, the gradients on the box
    Cm = ia.cos((mid[2], mid[2]))
    Sm = ia.sin((mid[2], mid[2]))
    mlo[0], mlo[1], mlo[2], mlo[3] = mid[0], mid[1], Cm[0], Sm[0]
    mhi[0], mhi[1], mhi[2], mhi[3] = mid[0], mid[1], Cm[1], Sm[1]
    ml, mh = sc[5]
    fl, fh = sc[6]
    if kb[0](mlo, mhi, kb[1], ml, mh) != 0 or kb[2](vlo, vhi, kb[3], fl, fh) != 0:
        return 1, sp, (scs if sp != 0 else 0)
    d1 = _delta(X, mid[0])
    d2 = _delta(Y, mid[1])
    d3 = _delta(P, mid[2])
    one = (1.0, 1.0)
    if sp == 0:
        sp = _mean_value_sign(nat_p, (ml[0], mh[0]), fl, fh, 0, d1, d2, d3, one, one, one)
        if sp == 0:
            return 1, 0, 0   # S_C is reported only where S_P is decided
    if scs == 0:
        scs = _mean_value_sign(nat_c, (ml[1], mh[1]), fl, fh, 4, d1, d2, d3, one, one, one)
    return 1, sp, scs


@jit
def jt_signs(blo, bhi, mid, g, kb, sc):
    """(sign cos alpha2, sign sin alpha3, sign of eq. 11) over a joint box.

    ``kb`` the kernels of :func:`box_kernels`, ``sc`` a :func:`scratch` of 3
    variables.
    """
    R = (blo[0], bhi[0])
    A2 = (blo[1], bhi[1])
    A3 = (blo[2], bhi[2])
    C2 = ia.cos(A2)
    S3 = ia.sin(A3)
    Y = ia.scale(g[0], ia.sin(A2))
    K = ia.scale(g[1], ia.cos(A3))
    vlo, vhi, mlo, mhi = sc[0], sc[1], sc[2], sc[3]
    ol, oh = sc[4]
    vlo[0], vlo[1], vlo[2] = R[0], Y[0], K[0]
    vhi[0], vhi[1], vhi[2] = R[1], Y[1], K[1]
    if kb[0](vlo, vhi, kb[1], ol, oh) != 0:
        return ia.sign(C2), ia.sign(S3), 0     # outside the kernels' fast path
    nat = (ol[0], oh[0])
    disc = ia.sign(nat)
    if disc == 0:
        Ym = ia.scale(g[0], ia.sin((mid[1], mid[1])))
        Km = ia.scale(g[1], ia.cos((mid[2], mid[2])))
        mlo[0], mlo[1], mlo[2] = mid[0], Ym[0], Km[0]
        mhi[0], mhi[1], mhi[2] = mid[0], Ym[1], Km[1]
        ml, mh = sc[5]
        fl, fh = sc[6]
        if kb[0](mlo, mhi, kb[1], ml, mh) != 0 or kb[2](vlo, vhi, kb[3], fl, fh) != 0:
            return ia.sign(C2), ia.sign(S3), 0
        d1 = _delta(R, mid[0])
        d2 = _delta(A2, mid[1])
        d3 = _delta(A3, mid[2])
        # chain rule: dy/dalpha2 = l2 cos alpha2, dK/dalpha3 = -l3 sin alpha3
        f2 = ia.scale(g[0], C2)
        f3 = ia.scale(-g[1], S3)
        disc = _mean_value_sign(nat, (ml[0], mh[0]), fl, fh, 0, d1, d2, d3,
                                (1.0, 1.0), f2, f3)
    return ia.sign(C2), ia.sign(S3), disc

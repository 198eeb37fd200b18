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
:func:`certify.codegen.compile_block`), passed as first-class functions, on
blocks of boxes in structure-of-arrays layout (:func:`ws_signs_block`,
:func:`jt_signs_block`): the value rows of every box of a block in one
vectorised call, then the midpoint values and gradient rows of the boxes
where a value straddles 0 in one more. A single box (:func:`ws_signs`,
:func:`jt_signs`) is a block of one, so the map's and the certifier's signs
are one routine. Rejected: one box per kernel call (the 3D workspace map's
box tests at depth 9 took 5.0 s against 1.6 s, measured), and a kernel per bank
called as a global, which would compile every box test again for each
geometry and slice value (Numba caches a function taking a dispatcher per
dispatcher, and not across processes).

Tightening: the kernel's enclosure (each polynomial in the evaluation order
the generator chose on sample boxes: power form or a sparse Horner scheme,
:func:`certify.codegen.choose_form`) is tried first; when it straddles 0 the
mean-value form ``P(m) + sum_i dP/dv_i(box) (v_i - m_i)`` with the exact
gradient is intersected with it. No evaluation order alone does what the
mean-value form does: it removes the clouds of undecided boxes around the
cusps of S_C = 0 (boundary leaves then grow about x2 per level, as a curve
allows).
"""
import math

import numpy as np

from . import intervals as ia
from .jit import jit
from .spaces import JOINT, WORKSPACE


@jit
def _mean_value_sign(nat, mv, g1, g2, g3, d1, d2, d3, f1, f2, f3):
    """Sign of ``nat`` intersected with the mean-value form of a value row.

    ``P(mid) + sum_i dP/dv_i(box) f_i (v_i - mid_i)``: ``mv`` is the
    enclosure of ``P`` at the midpoint, ``g1..g3`` the gradient rows over the
    box, ``d1..d3`` the box minus its midpoint along the three coordinates
    ((0, 0) for a thin one), ``f1..f3`` the chain-rule factors of the
    derivative rows (1 where the variable is the coordinate).
    """
    for gj, dj, fj in ((g1, d1, f1), (g2, d2, f2), (g3, d3, f3)):
        if dj[0] == 0.0 and dj[1] == 0.0:
            continue  # a thin coordinate
        mv = ia.add(mv, ia.mul(ia.mul(gj, fj), dj))
    return ia.sign(ia.intersect(nat, mv))


#: the coordinates of each space, in the order of a box's bounds
COORDS = {WORKSPACE: ("x", "y", "phi"), JOINT: ("rho1", "alpha2", "alpha3")}
#: the angle coordinates (periodic, in ``[-pi, pi)``)
ANGLES = frozenset({"phi", "alpha2", "alpha3"})

#: boxes handled per block of a parallel loop; each block allocates its
#: scratch arrays once (an allocation per box cost more than the box test)
BLOCK = 256


#: the value rows of each space's bank, and their gradient rows (each value row
#: is followed by its three derivatives, module notes)
VALUE_ROWS = {0: (0, 4), 1: (0,)}
GRADIENT_ROWS = {s: tuple(r + j for r in v for j in (1, 2, 3)) for s, v in VALUE_ROWS.items()}


@jit
def scratch(nv, cols=BLOCK):
    """Work arrays of the box tests on blocks of up to ``cols`` boxes.

    ``(VL, VH, ML, MH, OL, OH, QL, QH, GL, GH, idx, BL1, BH1, BM1, O1)``: the
    kernels' variables over the boxes and at their midpoints (nv rows, the
    boxes still open packed to the left), the value rows over the boxes and
    at the midpoints, the gradient rows over the boxes, the packed boxes'
    indices, and one box's bounds, midpoint and signs for :func:`ws_signs` /
    :func:`jt_signs` (so that a one-box call inside a block's loop leaves the
    block's own arrays alone).
    """
    return (np.empty((nv, cols)), np.empty((nv, cols)), np.empty((nv, cols)),
            np.empty((nv, cols)), np.empty((2, cols)), np.empty((2, cols)),
            np.empty((2, cols)), np.empty((2, cols)), np.empty((6, cols)),
            np.empty((6, cols)), np.empty(cols, dtype=np.int64), np.empty((3, 1)), np.empty((3, 1)),
            np.empty((3, 1)), np.empty((1, 3), dtype=np.int64))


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
    """``kb = (kv, cv, kg, cg)``, the compiled polynomials of a box test.

    ``kv`` encloses the value rows of the bank (:data:`VALUE_ROWS`), ``kg``
    its gradient rows (:data:`GRADIENT_ROWS`), over a block of boxes;
    ``cv``, ``cg`` are their coefficient arrays. Both are block kernels
    (:func:`certify.codegen.compile_block`, structure of arrays, vectorised;
    the coefficients at run time, so every geometry and slice value shares a
    kernel and the box tests taking them are compiled once). A box outside a
    kernel's fast path (non-finite, reversed or huge ends) gets ``(-inf,
    inf)``; the box tests then leave its sign open, which is always sound.
    """
    hit = _KB.get((id(bank), space))
    if hit is not None and hit[0] is bank:
        return hit[1]
    from .codegen import compile_block
    # the scratch of a box test holds 2 value and 6 gradient rows and the
    # space's variables (a kernel does no bounds check)
    nv = 4 if space == WORKSPACE else 3
    npoly = len(bank.offsets) - 1
    if npoly != 4 * len(VALUE_ROWS[space]) or len(bank.names) != nv:
        raise ValueError(f"a box test's bank has {4 * len(VALUE_ROWS[space])} polynomials "
                         f"in {nv} variables, got {npoly} in {len(bank.names)}")
    v = compile_block(bank, rows=VALUE_ROWS[space])
    f = compile_block(bank, rows=GRADIENT_ROWS[space])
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
def _finite(L, H, rows, c):
    """Are rows ``0 .. rows - 1`` of column ``c`` finite (not refused by a kernel)?"""
    for k in range(rows):
        if not (math.isfinite(L[k, c]) and math.isfinite(H[k, c])):
            return False
    return True


@jit
def _point(BL, BH, BM, i):
    """Is box ``i`` a point, its midpoint itself? Its mean-value form is then its
    value at that point, the enclosure already taken (skipping it changes no sign)."""
    for j in range(3):
        if not (BL[j, i] == BH[j, i] and BM[j, i] == BL[j, i]):
            return False
    return True


@jit
def _same_ends(lo, hi, lo0, hi0):
    """Is ``[lo, hi]`` the interval ``[lo0, hi0]``, float for float (signed zeros
    told apart, NaN never)? The boxes of a level come as each parent's 2^n
    children, half of which share an angle's interval with the box before them,
    so the box tests enclose each angle's cos and sin once per run of such boxes:
    the same floats, at half the calls (they took 0.22 us of a 0.45 us workspace
    box test)."""
    return (lo == lo0 and hi == hi0 and math.copysign(1.0, lo) == math.copysign(1.0, lo0)
            and math.copysign(1.0, hi) == math.copysign(1.0, hi0))


@jit
def ws_signs_block(BL, BH, BM, n, g, kb, sc, out):
    """(reach, sp, sc) three-valued signs of workspace boxes ``i < n``, into ``out[i]``.

    Box ``i`` is ``[BL[:, i], BH[:, i]]`` (x, y, phi), ``BM[:, i]`` a point of
    it (its centre); ``kb`` the kernels of :func:`box_kernels`, ``sc`` a
    :func:`scratch` of 4 variables. ``sp`` and ``sc`` are computed only
    where ``reach = +1`` (0 otherwise); the sign of S_C is reported only where
    ``sp != 0``. Three passes, each kernel called once on the boxes still
    open: reachability (interval cos/sin of phi), the value rows (S_P and
    S_C together), then for the boxes where a value straddles 0 the value rows
    at the midpoints and the gradient rows, for the mean-value forms.
    """
    VL, VH, ML, MH, OL, OH, QL, QH, GL, GH, idx = sc[:11]
    l2, l3, b = g[0], g[1], g[3]
    m = 0
    # the enclosures of cos and sin of phi, computed once per run of boxes with one
    # phi interval (the same floats; _same_ends); likewise at the midpoints below
    p0, p1 = math.nan, math.nan
    C = S = (math.nan, math.nan)
    for i in range(n):
        X = (BL[0, i], BH[0, i])
        Y = (BL[1, i], BH[1, i])
        if not _same_ends(BL[2, i], BH[2, i], p0, p1):
            p0, p1 = BL[2, i], BH[2, i]
            C = ia.cos((p0, p1))
            S = ia.sin((p0, p1))
        W = ia.add(X, ia.scale(b, C))
        out[i, 1] = 0
        out[i, 2] = 0
        if Y[1] <= -l2 or Y[0] >= l2 or W[1] <= -l3 or W[0] >= l3:
            out[i, 0] = -1
            continue
        if not (Y[0] > -l2 and Y[1] < l2 and W[0] > -l3 and W[1] < l3):
            out[i, 0] = 0
            continue
        out[i, 0] = 1
        VL[0, m], VL[1, m], VL[2, m], VL[3, m] = X[0], Y[0], C[0], S[0]
        VH[0, m], VH[1, m], VH[2, m], VH[3, m] = X[1], Y[1], C[1], S[1]
        idx[m] = i
        m += 1
    kb[0](VL, VH, m, kb[1], OL, OH)
    q = 0
    pm = math.nan
    Cm = Sm = (math.nan, math.nan)
    for r in range(m):
        i = idx[r]
        if not _finite(OL, OH, 2, r):
            continue        # outside the kernels' fast path (never for a finite map box)
        sp = ia.sign((OL[0, r], OH[0, r]))
        scs = ia.sign((OL[1, r], OH[1, r]))
        out[i, 1] = sp
        out[i, 2] = scs if sp != 0 else 0
        if (sp != 0 and scs != 0) or _point(BL, BH, BM, i):
            continue
        # packed to the left (q <= r): the box, its value rows, its midpoint
        if not _same_ends(BM[2, i], BM[2, i], pm, pm):
            pm = BM[2, i]
            Cm = ia.cos((pm, pm))
            Sm = ia.sin((pm, pm))
        for j in range(4):
            VL[j, q] = VL[j, r]
            VH[j, q] = VH[j, r]
        OL[0, q], OH[0, q], OL[1, q], OH[1, q] = OL[0, r], OH[0, r], OL[1, r], OH[1, r]
        ML[0, q], ML[1, q], ML[2, q], ML[3, q] = BM[0, i], BM[1, i], Cm[0], Sm[0]
        MH[0, q], MH[1, q], MH[2, q], MH[3, q] = BM[0, i], BM[1, i], Cm[1], Sm[1]
        idx[q] = i
        q += 1
    if q == 0:
        return
    kb[0](ML, MH, q, kb[1], QL, QH)
    kb[2](VL, VH, q, kb[3], GL, GH)
    one = (1.0, 1.0)
    for r in range(q):
        i = idx[r]
        if not (_finite(QL, QH, 2, r) and _finite(GL, GH, 6, r)):
            continue        # the signs of the value rows stand
        d1 = _delta((BL[0, i], BH[0, i]), BM[0, i])
        d2 = _delta((BL[1, i], BH[1, i]), BM[1, i])
        d3 = _delta((BL[2, i], BH[2, i]), BM[2, i])
        sp = out[i, 1]
        if sp == 0:
            sp = _mean_value_sign((OL[0, r], OH[0, r]), (QL[0, r], QH[0, r]),
                                  (GL[0, r], GH[0, r]), (GL[1, r], GH[1, r]),
                                  (GL[2, r], GH[2, r]), d1, d2, d3, one, one, one)
            out[i, 1] = sp
            if sp == 0:
                continue     # S_C is reported only where S_P is decided
        scs = ia.sign((OL[1, r], OH[1, r]))
        if scs == 0:
            scs = _mean_value_sign((OL[1, r], OH[1, r]), (QL[1, r], QH[1, r]),
                                   (GL[3, r], GH[3, r]), (GL[4, r], GH[4, r]),
                                   (GL[5, r], GH[5, r]), d1, d2, d3, one, one, one)
        out[i, 2] = scs


@jit
def jt_signs_block(BL, BH, BM, n, g, kb, sc, out):
    """(sign cos alpha2, sign sin alpha3, sign of eq. 11) of joint boxes ``i < n``.

    As :func:`ws_signs_block` (box ``i`` is ``[BL[:, i], BH[:, i]]`` in
    (rho1, alpha2, alpha3), ``sc`` a :func:`scratch` of 3 variables): the
    value row of eq. (11) on every box, then its mean-value form (chain rule
    through ``y = l2 sin alpha2``, ``K = l3 cos alpha3``) where it straddles 0.
    """
    VL, VH, ML, MH, OL, OH, QL, QH, GL, GH, idx = sc[:11]
    # the angles' enclosures once per run of boxes with the same interval (as in
    # ws_signs_block): sin and cos of alpha2, cos and sin of alpha3
    a0, a1, b0, b1 = math.nan, math.nan, math.nan, math.nan
    Y = K = (math.nan, math.nan)
    s2 = s3 = 0
    for i in range(n):
        if not _same_ends(BL[1, i], BH[1, i], a0, a1):
            a0, a1 = BL[1, i], BH[1, i]
            Y = ia.scale(g[0], ia.sin((a0, a1)))
            s2 = ia.sign(ia.cos((a0, a1)))
        if not _same_ends(BL[2, i], BH[2, i], b0, b1):
            b0, b1 = BL[2, i], BH[2, i]
            K = ia.scale(g[1], ia.cos((b0, b1)))
            s3 = ia.sign(ia.sin((b0, b1)))
        out[i, 0] = s2
        out[i, 1] = s3
        VL[0, i], VL[1, i], VL[2, i] = BL[0, i], Y[0], K[0]
        VH[0, i], VH[1, i], VH[2, i] = BH[0, i], Y[1], K[1]
    kb[0](VL, VH, n, kb[1], OL, OH)
    q = 0
    am, bm = math.nan, math.nan
    Ym = Km = (math.nan, math.nan)
    for i in range(n):
        out[i, 2] = ia.sign((OL[0, i], OH[0, i]))
        if out[i, 2] != 0 or not _finite(OL, OH, 1, i) or _point(BL, BH, BM, i):
            continue
        if not _same_ends(BM[1, i], BM[1, i], am, am):
            am = BM[1, i]
            Ym = ia.scale(g[0], ia.sin((am, am)))
        if not _same_ends(BM[2, i], BM[2, i], bm, bm):
            bm = BM[2, i]
            Km = ia.scale(g[1], ia.cos((bm, bm)))
        for j in range(3):
            VL[j, q] = VL[j, i]
            VH[j, q] = VH[j, i]
        OL[0, q], OH[0, q] = OL[0, i], OH[0, i]
        ML[0, q], ML[1, q], ML[2, q] = BM[0, i], Ym[0], Km[0]
        MH[0, q], MH[1, q], MH[2, q] = BM[0, i], Ym[1], Km[1]
        idx[q] = i
        q += 1
    if q == 0:
        return
    kb[0](ML, MH, q, kb[1], QL, QH)
    kb[2](VL, VH, q, kb[3], GL, GH)
    for r in range(q):
        i = idx[r]
        if not (_finite(QL, QH, 1, r) and _finite(GL, GH, 3, r)):
            continue
        A2 = (BL[1, i], BH[1, i])
        A3 = (BL[2, i], BH[2, i])
        d1 = _delta((BL[0, i], BH[0, i]), BM[0, i])
        d2 = _delta(A2, BM[1, i])
        d3 = _delta(A3, BM[2, i])
        # chain rule: dy/dalpha2 = l2 cos alpha2, dK/dalpha3 = -l3 sin alpha3
        f2 = ia.scale(g[0], ia.cos(A2))
        f3 = ia.scale(-g[1], ia.sin(A3))
        out[i, 2] = _mean_value_sign((OL[0, r], OH[0, r]), (QL[0, r], QH[0, r]),
                                     (GL[0, r], GH[0, r]), (GL[1, r], GH[1, r]),
                                     (GL[2, r], GH[2, r]), d1, d2, d3, (1.0, 1.0), f2, f3)


@jit
def _one(blo, bhi, mid, sc):
    """One box into the scratch's own column (see :func:`scratch`)."""
    BL1, BH1, BM1 = sc[11], sc[12], sc[13]
    for j in range(3):
        BL1[j, 0] = blo[j]
        BH1[j, 0] = bhi[j]
        BM1[j, 0] = mid[j]
    return BL1, BH1, BM1, sc[14]


@jit
def ws_signs(blo, bhi, mid, g, kb, sc):
    """(reach, sp, sc) signs over one workspace box: :func:`ws_signs_block` on
    a block of one (the same routine; for the thin points of the certifier)."""
    BL1, BH1, BM1, O1 = _one(blo, bhi, mid, sc)
    ws_signs_block(BL1, BH1, BM1, 1, g, kb, sc, O1)
    return O1[0, 0], O1[0, 1], O1[0, 2]


@jit
def jt_signs(blo, bhi, mid, g, kb, sc):
    """(sign cos alpha2, sign sin alpha3, sign of eq. 11) over one joint box:
    :func:`jt_signs_block` on a block of one."""
    BL1, BH1, BM1, O1 = _one(blo, bhi, mid, sc)
    jt_signs_block(BL1, BH1, BM1, 1, g, kb, sc, O1)
    return O1[0, 0], O1[0, 1], O1[0, 2]

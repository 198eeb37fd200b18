"""Labels of workspace and joint points and the box uniformity test.

Encoding
--------
A label is a small integer code (``int16``), so leaves store one number:

* workspace X: bit 0 ``reachable``, bit 1 ``sp_sign > 0``, bits 2-4 ``dkp``,
  bits 5-7 ``dkp_in_aspect``; an unreachable pose is code 0.
* joint q: bit 0 ``cos alpha2 > 0``, bit 1 ``sin alpha3 > 0``, bits 2-4
  ``dkp``, bits 5-7 ``dkp_pos``, bits 8-10 ``dkp_neg``.

The uniformity test (document of record)
---------------------------------------
A box is *uniform* when every field of its label is proved constant on it by
interval bounds of the model's functions (:mod:`certify.intervals`, outward
rounded, coefficients enclosed), and the label is then the label of its
centre:

* workspace: reachability from ``y`` and ``x + b cos phi`` against
  ``(-l2, l2)`` and ``(-l3, l3)`` (all in or all out); ``sp_sign`` from an
  enclosure of S_P that excludes 0; ``dkp`` and ``dkp_in_aspect`` from an
  enclosure of S_C that excludes 0 (MODEL.md fact 3: off S_P and S_C the DKP
  discriminant keeps its sign, so the count and the det A signs of the
  solutions are constant on the box).
* joint: the mode from ``cos alpha2`` and ``sin alpha3`` excluding 0; ``dkp``,
  ``dkp_pos``, ``dkp_neg`` from an enclosure of the joint discriminant
  (eq. 11) excluding 0.

Point samples alone are not used to accept a box: on the y = 1/2 slice the
four corners and the centre of the root box all have S_C > 0 although
S_C < 0 on a tenth of the reachable area. The test is approximate only in
that the fast map does not re-verify the centre label rigorously (the centre's
DKP roots are floats) and in how boundary leaves are sampled; the certifier
proves each leaf.

Each box also reports which fields were proved (``proven`` bits), so that
coarser keys (the aspects) are known on boxes whose full label is not.
"""
from __future__ import annotations


import numpy as np
from numba import prange

from certify import intervals as ia
from certify._jit import jit, pjit

from .model import _jt_fields, _ws_fields

WORKSPACE, JOINT = 0, 1

# proven bits
W_REACH, W_SP, W_DKP = 1, 2, 4
W_FULL = W_REACH | W_SP | W_DKP
J_MODE, J_DKP = 1, 2
J_FULL = J_MODE | J_DKP
FULL = (W_FULL, J_FULL)

WORKSPACE_FIELDS = ("reachable", "sp_sign", "dkp", "dkp_in_aspect")
JOINT_FIELDS = ("mode", "dkp", "dkp_pos", "dkp_neg")


@jit
def _ws_code(x, y, phi, g):
    r, sp, n, inside = _ws_fields(x, y, phi, g)
    if r == 0:
        return 0
    return 1 | ((1 if sp > 0 else 0) << 1) | (n << 2) | (inside << 5)


@jit
def _jt_code(rho1, a2, a3, g):
    s2, s3, n, pos, neg = _jt_fields(rho1, a2, a3, g)
    return ((1 if s2 > 0 else 0) | ((1 if s3 > 0 else 0) << 1) | (n << 2)
            | (pos << 5) | (neg << 8))


@jit
def _point_code(space, p, g):
    if space == WORKSPACE:
        return _ws_code(p[0], p[1], p[2], g)
    return _jt_code(p[0], p[1], p[2], g)


def decode(space: int, code) -> dict:
    """The label fields of one code (``-1`` is a mixed / boundary leaf)."""
    code = int(code)
    if code < 0:
        return {"boundary": True}
    if space == WORKSPACE:
        if not code & 1:
            return {"reachable": False}
        return {"reachable": True, "sp_sign": 1 if code & 2 else -1,
                "dkp": (code >> 2) & 7, "dkp_in_aspect": (code >> 5) & 7}
    return {"mode": [1 if code & 1 else -1, 1 if code & 2 else -1],
            "dkp": (code >> 2) & 7, "dkp_pos": (code >> 5) & 7, "dkp_neg": (code >> 8) & 7}


def fields(space: int, codes) -> dict:
    """Vectorised :func:`decode`: a dict of arrays, one per field."""
    c = np.asarray(codes, dtype=np.int64)
    if space == WORKSPACE:
        reach = (c & 1).astype(bool)
        return {"reachable": reach, "sp_sign": np.where(c & 2, 1, -1) * reach,
                "dkp": (c >> 2) & 7, "dkp_in_aspect": (c >> 5) & 7}
    return {"s2": np.where(c & 1, 1, -1), "s3": np.where(c & 2, 1, -1),
            "dkp": (c >> 2) & 7, "dkp_pos": (c >> 5) & 7, "dkp_neg": (c >> 8) & 7}


def mode_index(s2, s3):
    """Index of a working mode in :data:`octree.model.MODES`."""
    return (np.asarray(s2) < 0) * 2 + (np.asarray(s3) < 0)


# --- boxes ---------------------------------------------------------------------
@jit
def _box(coords, i, level, lo, hi, axes, fixed, blo, bhi, centre):
    """Full 3D bounds and centre of box ``i`` at ``level``.

    Box bounds are ``lo + k * w`` with ``w = (hi - lo) / 2**level``; a face
    shared by two boxes of any levels is the same float in both (the dyadic
    products are equal reals, rounded once).
    """
    for j in range(3):
        blo[j] = fixed[j]
        bhi[j] = fixed[j]
        centre[j] = fixed[j]
    for d in range(axes.shape[0]):
        w = (hi[d] - lo[d]) / (2.0 ** level)
        k = coords[i, d]
        blo[axes[d]] = lo[d] + k * w
        bhi[axes[d]] = lo[d] + (k + 1) * w
        centre[axes[d]] = lo[d] + (k + 0.5) * w


@jit
def _form_sign(bank_e, bank_lo, bank_hi, offs, f, tbl_box, tbl_mid, d1, d2, d3,
               f1, f2, f3):
    """Sign of polynomial form ``f`` of a bank over a box: +1, -1 or 0.

    The natural enclosure is tried first; when it straddles 0, the centred
    (mean-value) form ``P(mid) + sum_i dP/dv_i(box) (v_i - mid_i)`` is
    intersected with it. ``d1..d3`` are the box minus its midpoint along the
    three coordinates, ``f1..f3`` the chain-rule factors of the three
    derivative rows (1 where the variable is the coordinate itself).
    """
    k = 4 * f
    nat = ia.poly_enclose_table(bank_e, bank_lo, bank_hi, offs[k], offs[k + 1],
                                tbl_box[0], tbl_box[1])
    sg = ia.sign(nat)
    if sg != 0:
        return sg
    mv = ia.poly_enclose_table(bank_e, bank_lo, bank_hi, offs[k], offs[k + 1],
                               tbl_mid[0], tbl_mid[1])
    for j, dj, fj in ((1, d1, f1), (2, d2, f2), (3, d3, f3)):
        if dj[0] == 0.0 and dj[1] == 0.0:
            continue  # a fixed (sliced) coordinate
        gj = ia.poly_enclose_table(bank_e, bank_lo, bank_hi, offs[k + j],
                                   offs[k + j + 1], tbl_box[0], tbl_box[1])
        mv = ia.add(mv, ia.mul(ia.mul(gj, fj), dj))
    return ia.sign(ia.intersect(nat, mv))


@jit
def _tables(vlo, vhi, mlo, mhi, dmax):
    nv = vlo.shape[0]
    tb = (np.empty((nv, dmax + 1)), np.empty((nv, dmax + 1)))
    tm = (np.empty((nv, dmax + 1)), np.empty((nv, dmax + 1)))
    ia.power_table(vlo, vhi, dmax, tb[0], tb[1])
    ia.power_table(mlo, mhi, dmax, tm[0], tm[1])
    return tb, tm


@jit
def _ws_proven(blo, bhi, mid, g, be, blo_c, bhi_c, offs, dmax):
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
        return W_FULL
    if not inside:
        return 0
    Cm = ia.cos((mid[2], mid[2]))
    Sm = ia.sin((mid[2], mid[2]))
    vlo = np.array([X[0], Y[0], C[0], S[0]])
    vhi = np.array([X[1], Y[1], C[1], S[1]])
    mlo = np.array([mid[0], mid[1], Cm[0], Sm[0]])
    mhi = np.array([mid[0], mid[1], Cm[1], Sm[1]])
    tb, tm = _tables(vlo, vhi, mlo, mhi, dmax)
    d1 = ia.sub(X, (mid[0], mid[0]))
    d2 = ia.sub(Y, (mid[1], mid[1])) if Y[0] != Y[1] else (0.0, 0.0)
    d3 = ia.sub(P, (mid[2], mid[2]))
    one = (1.0, 1.0)
    proven = W_REACH
    if _form_sign(be, blo_c, bhi_c, offs, 0, tb, tm, d1, d2, d3, one, one, one) == 0:
        return proven
    proven |= W_SP
    if _form_sign(be, blo_c, bhi_c, offs, 1, tb, tm, d1, d2, d3, one, one, one) != 0:
        proven |= W_DKP
    return proven


@jit
def _jt_proven(blo, bhi, mid, g, be, blo_c, bhi_c, offs, dmax):
    R = (blo[0], bhi[0])
    A2 = (blo[1], bhi[1])
    A3 = (blo[2], bhi[2])
    proven = 0
    C2 = ia.cos(A2)
    S3 = ia.sin(A3)
    if ia.sign(C2) != 0 and ia.sign(S3) != 0:
        proven |= J_MODE
    Y = ia.scale(g[0], ia.sin(A2))
    K = ia.scale(g[1], ia.cos(A3))
    Ym = ia.scale(g[0], ia.sin((mid[1], mid[1])))
    Km = ia.scale(g[1], ia.cos((mid[2], mid[2])))
    vlo = np.array([R[0], Y[0], K[0]])
    vhi = np.array([R[1], Y[1], K[1]])
    mlo = np.array([mid[0], Ym[0], Km[0]])
    mhi = np.array([mid[0], Ym[1], Km[1]])
    tb, tm = _tables(vlo, vhi, mlo, mhi, dmax)
    d1 = ia.sub(R, (mid[0], mid[0])) if R[0] != R[1] else (0.0, 0.0)
    d2 = ia.sub(A2, (mid[1], mid[1])) if A2[0] != A2[1] else (0.0, 0.0)
    d3 = ia.sub(A3, (mid[2], mid[2])) if A3[0] != A3[1] else (0.0, 0.0)
    # chain rule: dy/dalpha2 = l2 cos alpha2, dK/dalpha3 = -l3 sin alpha3
    f2 = ia.scale(g[0], C2)
    f3 = ia.scale(-g[1], S3)
    if _form_sign(be, blo_c, bhi_c, offs, 0, tb, tm, d1, d2, d3, (1.0, 1.0), f2, f3) != 0:
        proven |= J_DKP
    return proven


@pjit
def _classify(coords, level, lo, hi, axes, fixed, space, g, be, blo_c, bhi_c, offs,
              dmax, proven):
    """Uniformity bits of every box of one level (parallel over boxes).

    The bank (be, blo_c, bhi_c, offs) holds the forms of S_P and S_C for the
    workspace, of the joint discriminant for the joint space
    (:func:`octree.algebra.kernel_polynomials`).
    """
    for i in prange(coords.shape[0]):
        blo = np.empty(3)
        bhi = np.empty(3)
        c = np.empty(3)
        _box(coords, i, level, lo, hi, axes, fixed, blo, bhi, c)
        if space == WORKSPACE:
            proven[i] = _ws_proven(blo, bhi, c, g, be, blo_c, bhi_c, offs, dmax)
        else:
            proven[i] = _jt_proven(blo, bhi, c, g, be, blo_c, bhi_c, offs, dmax)


@pjit
def _centre_codes(coords, level, lo, hi, axes, fixed, space, g, out):
    """Label code of the centre of every box."""
    for i in prange(coords.shape[0]):
        blo = np.empty(3)
        bhi = np.empty(3)
        c = np.empty(3)
        _box(coords, i, level, lo, hi, axes, fixed, blo, bhi, c)
        out[i] = _point_code(space, c, g)


@pjit
def _sample(coords, level, lo, hi, axes, fixed, space, g, seen):
    """Labels seen at the centre and the 2^n corners of each box, distinct, -1 padded.

    Corners on a periodic upper end are evaluated there (the same pose as the
    lower end); corners are moved inwards by 1e-9 of the box width so that a
    corner exactly on a singular curve does not decide the label.
    """
    n = axes.shape[0]
    for i in prange(coords.shape[0]):
        blo = np.empty(3)
        bhi = np.empty(3)
        c = np.empty(3)
        p = np.empty(3)
        _box(coords, i, level, lo, hi, axes, fixed, blo, bhi, c)
        seen[i, :] = -1
        seen[i, 0] = _point_code(space, c, g)
        m = 1
        for corner in range(2 ** n):
            for j in range(3):
                p[j] = c[j]
            for d in range(n):
                ax = axes[d]
                eps = 1e-9 * (bhi[ax] - blo[ax])
                if (corner >> d) & 1:
                    p[ax] = bhi[ax] - eps
                else:
                    p[ax] = blo[ax] + eps
            code = _point_code(space, p, g)
            new = True
            for k in range(m):
                if seen[i, k] == code:
                    new = False
            if new:
                seen[i, m] = code
                m += 1


@pjit
def _codes_batch(space, P, g, out):
    for i in prange(P.shape[0]):
        out[i] = _point_code(space, P[i], g)


def point_labels(space, P, /, *, geom=None) -> np.ndarray:
    """Label codes of points (N, 3) of a space ("workspace" or "joint").

    This is the brute-force reference of the maps: a label per point, no
    boxes. Decode with :func:`fields` or :func:`decode`.
    """
    from .geometry import Geometry
    from .model import _points
    sp = {"workspace": WORKSPACE, "joint": JOINT}.get(space, space)
    P = _points(P, "P")
    out = np.empty(P.shape[0], dtype=np.int16)
    _codes_batch(sp, P, (geom or Geometry()).as_array(), out)
    return out

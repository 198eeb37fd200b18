"""Certified maps of any mechanism: the leaf proofs and exact counts of a generic map.

A generic map (:mod:`octree.generic`: ``map.geom`` is a design with a
``mechanism`` and a working ``mode``) is certified by the same skeleton as the
RPR-2PRR's (:func:`certify.maps.certify_map`: leaf proofs, the periodic seam,
count components, contradictions, straddles); this module gives it the
mechanism's proofs (:class:`MechanismProver`):

Leaf proofs
-----------
Each leaf's closed box (one ulp wider at a periodic end, as in
:mod:`certify.maps`) is proved with the derived banks' tests of
:mod:`certify.fibre`, on the leaf or on sub-boxes that tile it (up to
``SUB_LEVELS`` levels below the leaf). A field is proved on the leaf when it
is proved on every sub-box of a tiling with one value: the sub-boxes are
closed and share faces, so a sign that does not vanish on any of them is one
sign on the leaf, and a DKP count constant on each is constant on the union.

* joint box: the signs of the two-branch legs' ``dF_i/dq_i`` when the working
  mode is a function of the joints (the label's mode bits); the DKP count,
  and its split by the sign of det A, constant: the factors of the DKP
  discriminant excluding 0 (:func:`certify.fibre.disc_test`, tried first on
  the sub-boxes: it is cheap) or the fibre test (:func:`certify.fibre.fibre_test`,
  on the coarsest sub-boxes the discriminant leaves open). A sub-box on which
  a discriminant factor takes two proved signs is not tried further (the
  count most likely changes there; a leaf left undecided is never wrong).
* workspace box: reachability in the map's working mode
  (:func:`certify.fibre.ik_box`), the sign of det A at the pose and its
  joints (centred form), and the DKP count with the counts per det A sign and
  per mode constant: the characteristic surfaces (:func:`certify.fibre.sc_test`,
  where the mode is a function of the joints, so that every solution is in the
  pose's mode) or the fibre test with the legs' signs checked.

The reduced angle's pieces of the fibre test run over ``[-pi, pi]`` rounded
outwards (the float domain ``[-pi_f, pi_f]`` misses ``(pi_f, pi]``).

Exact counts
------------
Leaves with the count proved, sharing faces, form components on which the
count is constant; it is proved once per component at one rational point of
one of its leaves by :mod:`certify.generic_exact` (joint space: a rational
joint point of the leaf; workspace: a pose ``X*`` of the leaf that is a DKP
solution of a rational joint point in the map's working mode). A slice that
holds no rational point for the count (a thin angle other than 0; any
workspace slice, where ``X*`` is off the slice) counts on a bridge box that
reaches off the slice into a slab around it, proved with the same leaf
proofs, as :mod:`certify.maps` does for the RPR-2PRR.

The counts of the fast map are of solutions inside the pose domain; the
exact counts are of all real solutions. They agree, and a count is used at
all, only where :func:`domain_proof` has shown that no DKP solution of any
joint point of the region lies on the boundary of the pose domain (so none
lies outside: the solutions move continuously in the connected joint
region... and the fibre and discriminant tests see every solution). Without
that proof no count is certified.

Straddles
---------
A boundary leaf is STRADDLE when two of its points carry labels proved
different: first from the proved signs at thin points (the centre and the
corners: mode signs; reachability and det A), then, on the leaves where the
fast map saw two labels, from exact labels at rational points near the
centre and the corners (the fast map's sample points, moved inwards),
within a time budget.
"""
from __future__ import annotations

import math
import time
from fractions import Fraction

import numpy as np
from numba import prange

from . import exact, fibre as fb, intervals as ia
from .boxes import JOINT, WORKSPACE
from .derive import (characteristic_surfaces_trig, derive, diff, discriminant_factorization,
                     discriminant_factors)
from .expressions import split_slice
from .generic_exact import FIELD_MAX, exact_mechanism, rational_in
from .jit import jit, pjit
from .labels import J_DKP, J_MODE, W_DKP, W_FULL, W_REACH, W_SP, mode_bit
from .leaves import leaf_box, refuted, thin_point

#: sub-box levels below a leaf that its proofs may use (2D, 3D)
SUB_LEVELS = {2: 3, 3: 2}
#: rows of the sub-box search stacks: a depth-first search K levels deep in n
#: dimensions holds at most 1 + K (2^n - 1) boxes (each pop pushes 2^n children)
STACK = 64
#: cells of a leaf's sub-box grid (2^(K n) per array) allowed
MAX_CELLS = 1 << 15
#: fibre-test budget of a sub-box (evaluations)
CERT_FIBRE_BUDGET = fb.FIBRE_BUDGET
#: cells of the domain proof's subdivision of one face
DOMAIN_BUDGET = 200_000
#: seconds spent on exact straddle labels per certificate (None: no limit)
STRADDLE_BUDGET_S = 120.0


# --- kernels: boxes and sub-boxes --------------------------------------------------
@jit
def _frac(a, b, i, s):
    """The point ``i / s`` of the way from a to b; the ends exactly a and b."""
    if i == 0:
        return a
    if i == s:
        return b
    return a + (b - a) * (i / s)


@jit
def _sub_box(llo, lhi, axes, k, c, blo, bhi):
    """Sub-box ``c`` (integer coordinates at sub-level ``k``) of the leaf box."""
    for j in range(3):
        blo[j] = llo[j]
        bhi[j] = lhi[j]
    s = 1 << k
    for d in range(axes.shape[0]):
        a = axes[d]
        blo[a] = _frac(llo[a], lhi[a], c[d], s)
        bhi[a] = _frac(llo[a], lhi[a], c[d] + 1, s)


@jit
def _block(res, K, k, c, n, value):
    """Cells (at sub-level K) of sub-box (k, c): set them to ``value`` when it is
    non-zero, else return whether every one is non-zero already."""
    span = 1 << (K - k)
    G = 1 << K
    total = span ** n
    for t in range(total):
        idx = 0
        mul = 1
        r = t
        for d in range(n):
            g = c[d] * span + r % span
            r //= span
            idx += g * mul
            mul *= G
        if value != 0:
            res[idx] = value
        elif res[idx] == 0:
            return False
    return True


@jit
def _push_children(stack, top, k, c, n):
    for ch in range(2 ** n):
        stack[top, 0] = k + 1
        for d in range(3):
            stack[top, 1 + d] = 0
        for d in range(n):
            stack[top, 1 + d] = 2 * c[d] + ((ch >> d) & 1)
        top += 1
    return top


# --- kernels: joint boxes ------------------------------------------------------------
@jit
def _set_joints(roles, owner, ndof, blo, bhi, V, M, B):
    for j in range(ndof):
        fb.set_variable(V, roles, owner, ndof + j, blo[j], bhi[j])
        B[ndof + j, 0], B[ndof + j, 1] = blo[j], bhi[j]
        mid = 0.5 * (blo[j] + bhi[j])
        fb.set_variable(M, roles, owner, ndof + j, mid, mid)


@jit
def _jt_modes(bk, ints, msign, V, plo, phi, modes):
    """Proved signs of the mode bits (``dF/dq`` of the two-branch legs times
    their mode sign; 0 not proved). True when every one is proved."""
    ok = True
    for k in range(3):
        modes[k] = 0
    if ints[fb.H_JMODES] != 1:
        return True
    base = fb.H_RED + ints[fb.H_NRED] * fb.R_STRIDE
    for i in range(ints[fb.H_NLEG]):
        o = base + i * fb.L_STRIDE
        if ints[o + 6] == 2:
            s = fb.bank_value(bk, ints[o + 5], V, plo, phi)
            k = ints[o + 7]
            if s[0] > 0.0:
                modes[k] = msign[i]
            elif s[1] < 0.0:
                modes[k] = -msign[i]
            else:
                ok = False
    return ok


@jit
def _disc_changes(bk, ints, roles, owner, ndof, blo, bhi, axes, W, plo, phi, odd):
    """Does a factor of odd multiplicity in the DKP discriminant take two proved
    signs at the corners of the box? (then the discriminant changes sign: the
    count most likely changes in the box; a factor of even multiplicity, such
    as the 3-RPR's degeneracy factor, does not tell)"""
    nf = ints[fb.H_NDISC]
    nvar = 2 * ndof
    n = axes.shape[0]
    for f in range(nf):
        if not odd[f]:
            continue
        row = ints[fb.H_DISC] + f * (1 + nvar)
        pos = False
        neg = False
        for corner in range(2 ** n):
            for j in range(ndof):
                fb.set_variable(W, roles, owner, ndof + j, blo[j], bhi[j])
            for d in range(n):
                a = axes[d]
                v = bhi[a] if (corner >> d) & 1 else blo[a]
                fb.set_variable(W, roles, owner, ndof + a, v, v)
            e = fb.bank_value(bk, row, W, plo, phi)
            if e[0] > 0.0:
                pos = True
            elif e[1] < 0.0:
                neg = True
            if pos and neg:
                return True
    return False


@jit
def _jt_leaf(bk, ints, roles, owner, dlo, dhi, msign, ndof, llo, lhi, axes, K, budget,
             whole, odd, V, M, B, W, plo, phi, res, resm, stack, c, blo, bhi, modes, acc, fw,
             out):
    """Proofs of one joint leaf (module notes): ``out[0]`` 1 when the DKP count
    is proved constant, ``out[1:4]`` the proved mode signs (0 not proved).

    ``whole``: try the tests on the whole leaf first (the order of the fast
    map's test); then, or without it, on sub-boxes: the discriminant's factors
    down to ``K`` levels, then the fibre test on the coarsest sub-boxes left
    open below the leaf itself.
    """
    n = axes.shape[0]
    if whole:
        for d in range(3):
            c[d] = 0
        _sub_box(llo, lhi, axes, 0, c, blo, bhi)
        _set_joints(roles, owner, ndof, blo, bhi, V, M, B)
        if _jt_modes(bk, ints, msign, V, plo, phi, modes):
            ok = ints[fb.H_NDISC] > 0 and fb.disc_test(bk, ints, V, M, B, plo, phi)
            if not ok and not (ints[fb.H_NDISC] > 0 and _disc_changes(
                    bk, ints, roles, owner, ndof, blo, bhi, axes, W, plo, phi, odd)):
                ok = fb.fibre_test_in(bk, ints, roles, owner, dlo, dhi, V, plo, phi, False,
                                      budget, B, fw, fb.FULL_SYSTEM_BUDGET)
            if ok:
                out[0] = 1
                for j in range(3):
                    out[1 + j] = modes[j]
                return
    ncell = (1 << K) ** n
    for t in range(ncell):
        res[t] = 0
        resm[t] = 0
    for k in range(3):
        acc[k] = 2          # not seen yet
        out[1 + k] = 0
    out[0] = 0
    ndisc = ints[fb.H_NDISC]
    dkp_fail = False
    mode_fail = False
    # phase 1: modes and the discriminant's factors, on sub-boxes
    top = 1
    stack[0, 0] = 0
    stack[0, 1] = 0
    stack[0, 2] = 0
    stack[0, 3] = 0
    while top > 0:
        top -= 1
        k = stack[top, 0]
        for d in range(3):
            c[d] = stack[top, 1 + d]
        _sub_box(llo, lhi, axes, k, c, blo, bhi)
        _set_joints(roles, owner, ndof, blo, bhi, V, M, B)
        need = False
        if not mode_fail and not _block(resm, K, k, c, n, 0):
            if _jt_modes(bk, ints, msign, V, plo, phi, modes):
                for j in range(3):
                    if modes[j] != 0:
                        if acc[j] == 2:
                            acc[j] = modes[j]
                        elif acc[j] != modes[j]:
                            mode_fail = True
                _block(resm, K, k, c, n, 1)
            else:
                need = True
        if ndisc > 0 and not dkp_fail and not _block(res, K, k, c, n, 0):
            if fb.disc_test(bk, ints, V, M, B, plo, phi):
                _block(res, K, k, c, n, 1)
            elif (k == 0 or k == K) and _disc_changes(bk, ints, roles, owner, ndof, blo, bhi,
                                                      axes, W, plo, phi, odd):
                # (looked for on the leaf and on the smallest sub-boxes only)
                dkp_fail = True
            else:
                need = True
        if need and k < K:
            top = _push_children(stack, top, k, c, n)
    # phase 2: the fibre test on the coarsest sub-boxes left open
    if not dkp_fail:
        top = 1
        stack[0, 0] = 0
        stack[0, 1] = 0
        stack[0, 2] = 0
        stack[0, 3] = 0
        while top > 0:
            top -= 1
            k = stack[top, 0]
            for d in range(3):
                c[d] = stack[top, 1 + d]
            if _block(res, K, k, c, n, 0):
                continue
            _sub_box(llo, lhi, axes, k, c, blo, bhi)
            B[:, :] = 0.0
            _set_joints(roles, owner, ndof, blo, bhi, V, M, B)
            if k > 0 and fb.fibre_test_in(bk, ints, roles, owner, dlo, dhi, V, plo, phi,
                                          False, budget, B, fw, 0):
                _block(res, K, k, c, n, 1)
            elif k < K:
                top = _push_children(stack, top, k, c, n)
            else:
                dkp_fail = True
                break
    if not dkp_fail:
        out[0] = 1
    for d in range(3):
        c[d] = 0
    if not mode_fail and _block(resm, K, 0, c, n, 0):
        for j in range(3):
            out[1 + j] = acc[j] if acc[j] != 2 else 0


# --- kernels: workspace boxes --------------------------------------------------------
@jit
def _ws_node(bk, ints, roles, owner, dlo, dhi, branches, ndof, blo, bhi, V, plo, phi, B, X,
             fw, tw, fibre, budget, use_sc, strong, eb, etab, out):
    """reach, det A sign and the DKP proof level (``out``) on one pose box.

    As the fast map's test (:func:`octree.generic` ``_box_bits``): the joints of
    the working mode from :func:`certify.fibre.ik_box` (reach +1, -1, 0), det A
    in the centred form on the pose and joint box (its sign, 0 not proved),
    then the count. Level 2: the counts per det A sign and per mode are
    constant over the joints of the box: the characteristic surfaces (with
    ``use_sc``: the mode is a function of the joints) or the fibre test with
    the legs' signs. Level 1: the counts per det A sign only: a quadratic
    reduction (:func:`_two_roots`), the factors of the DKP discriminant
    excluding 0 on the joints' box, or the fibre test without the legs' signs
    (where the mode is a function of the joints these give level 2). ``fibre``:
    the fibre test may run; ``strong``: only level 2 is sought. ``fw``
    (:func:`certify.fibre.fibre_work`) and ``tw`` (:func:`two_roots_work`):
    scratch.
    """
    out[0] = 0
    out[1] = 0
    out[2] = 0
    jm = ints[fb.H_JMODES] == 1
    for j in range(ndof):
        X[j, 0], X[j, 1] = blo[j], bhi[j]
    reach, da, finite, M = fb.det_a_over_pose(bk, ints, roles, owner, dlo, dhi, branches, V,
                                              plo, phi, X, B, fw)
    out[0] = reach
    if reach != 1:
        return
    if da[0] > 0.0:
        out[1] = 1
    elif da[1] < 0.0:
        out[1] = -1
    else:
        return
    if use_sc and finite and fb.sc_test(bk, ints, V, M, B, plo, phi):
        out[2] = 2
        return
    if (jm or not strong) and _two_roots(bk, ints, roles, owner, eb, etab, branches, ndof, V, X,
                                             plo, phi, tw):
        out[2] = 2 if jm else 1
        return
    if (jm or not strong) and finite and ints[fb.H_NDISC] > 0 and \
            fb.disc_test(bk, ints, V, M, B, plo, phi):
        out[2] = 2 if jm else 1
        return
    if not fibre:
        return
    if not finite:
        B[0, 0] = math.nan      # natural form only
    if fb.fibre_test_in(bk, ints, roles, owner, dlo, dhi, V, plo, phi, strong and not jm,
                        budget, B, fw, 0):
        out[2] = 2 if (strong or jm) else 1


@jit
def _composed(eb, row, nd, V, W, G, X, plo, phi):
    """Enclosure of ``P(q(X))`` over the pose box ``X`` for the extra-bank row
    ``row`` (P, then its nd joint derivatives): the natural enclosure over the
    joints' box ``V`` intersected with the mean-value form through the joints
    ``W`` of the box's centre, ``P(q(m)) + sum_j (sum_i dP/dq_i(V) dq_i/dX_j) (X_j - m_j)``
    (``G[i, j]`` encloses ``dq_i/dX_j``; NaN first entry: natural form only).
    ``plo, phi``: the extra bank's power tables (scratch)."""
    nat = fb.enclose(eb[0], eb[1], eb[2], eb[3], row, V, plo, phi, eb[4])
    if math.isnan(G[0, 0, 0]) or nat[0] > 0.0 or nat[1] < 0.0:
        return nat
    mv = fb.enclose(eb[0], eb[1], eb[2], eb[3], row, W, plo, phi, eb[4])
    for j in range(X.shape[0]):
        if X[j, 0] == X[j, 1]:
            continue
        m = 0.5 * (X[j, 0] + X[j, 1])
        acc = (0.0, 0.0)
        for i in range(nd):
            d = fb.enclose(eb[0], eb[1], eb[2], eb[3], row + 1 + i, V, plo, phi, eb[4])
            acc = ia.add(acc, ia.mul(d, (G[i, j, 0], G[i, j, 1])))
        mv = ia.add(mv, ia.mul(acc, ia.sub((X[j, 0], X[j, 1]), (m, m))))
    return ia.intersect(nat, mv)


@jit
def two_roots_work(eb, nv, ndof):
    """Scratch of :func:`_two_roots`, built once per block of boxes: ``G``
    (ndof x ndof x 2), the centre's joints (nv x 2) and the extra bank's power
    tables."""
    return (np.empty((ndof, ndof, 2)), np.empty((nv, 2)), np.empty((nv, eb[4] + 1)),
            np.empty((nv, eb[4] + 1)))


@jit
def _two_roots(bk, ints, roles, owner, eb, etab, branches, ndof, V, X, plo, phi, tw):
    """A reduction of degree 2 with a joint-only D (a 2-DOF mechanism's), definite,
    whose leading coefficient and D exclude 0 on the joints of the pose box.

    At a reachable pose box with det A proved non-zero this proves the counts:
    the pose is a real solution with ``G' = +-D det A != 0`` (a simple root),
    so the quadratic's other root is real and simple too, both are solutions
    (D != 0) and their det A signs are opposite (G' has opposite signs at the
    two roots, D one sign): two solutions, one of each sign, on the whole box.
    ``etab`` lists the reductions (and their rows in the extra bank ``eb``);
    D and the leading coefficient are enclosed as functions of the pose
    (:func:`_composed`), which stays tight where the joints' box is wide.
    ``tw`` (:func:`two_roots_work`): scratch.
    """
    if etab.shape[0] == 0:
        return False
    base = fb.H_RED + ints[fb.H_NRED] * fb.R_STRIDE
    nleg = ints[fb.H_NLEG]
    # dq_i/dX_j = -(dF_i/dX_j) / (dF_i/dq_i) over the box, and the centre's joints
    G, W, eplo, ephi = tw
    G[:, :, :] = 0.0
    W[:, :] = V
    for j in range(ndof):
        m = 0.5 * (X[j, 0] + X[j, 1])
        fb.set_variable(W, roles, owner, j, m, m)
    ok = True
    for i in range(nleg):
        o = base + i * fb.L_STRIDE
        dq = fb.bank_value(bk, ints[o + 5], V, plo, phi)
        st, q, cq, sq = fb.leg_solve(bk, ints, o, W, plo, phi, float(branches[i]))
        if not (dq[0] > 0.0 or dq[1] < 0.0) or st != 1:
            ok = False
            break
        var = ints[o + 1]
        for j in range(ndof):
            g = fb.bank_value(bk, ints[o + 8] + j, V, plo, phi)
            e = ia.neg(ia.div(g, dq))
            G[var - ndof, j, 0], G[var - ndof, j, 1] = e[0], e[1]
        if ints[o] == 0:
            r = fb.role_row(roles, owner, var, fb.ROLE_LENGTH)
            W[r, 0], W[r, 1] = q[0], q[1]
        else:
            r = fb.role_row(roles, owner, var, fb.ROLE_COS)
            W[r, 0], W[r, 1] = cq[0], cq[1]
            r = fb.role_row(roles, owner, var, fb.ROLE_SIN)
            W[r, 0], W[r, 1] = sq[0], sq[1]
    if not ok:
        G[0, 0, 0] = math.nan
    for k in range(etab.shape[0]):
        row = etab[k, 1]
        D = _composed(eb, row, ndof, V, W, G, X, eplo, ephi)
        if not (D[0] > 0.0 or D[1] < 0.0):
            continue
        lc = _composed(eb, row + 1 + ndof, ndof, V, W, G, X, eplo, ephi)
        if lc[0] > 0.0 or lc[1] < 0.0:
            return True
    return False


@jit
def _ws_leaf(bk, ints, roles, owner, dlo, dhi, branches, ndof, llo, lhi, axes, K, budget,
             use_sc, strong, whole, eb, etab, V, plo, phi, B, X, fw, tw, rr, rs, rd, stack, c,
             blo, bhi, node, out):
    """Proofs of one workspace leaf: ``out`` = reach (+1, -1, 0), det A sign
    (0 not proved), DKP proof level (:func:`_ws_node`; the lowest over the
    sub-boxes, 0 not proved); ``whole`` as in :func:`_jt_leaf`."""
    n = axes.shape[0]
    need_level = 2 if strong else 1
    if whole:
        for d in range(3):
            c[d] = 0
        _sub_box(llo, lhi, axes, 0, c, blo, bhi)
        _ws_node(bk, ints, roles, owner, dlo, dhi, branches, ndof, blo, bhi, V, plo, phi, B,
                 X, fw, tw, True, budget, use_sc, strong, eb, etab, node)
        if node[0] == -1 or (node[0] == 1 and node[1] != 0 and node[2] >= need_level):
            out[0] = node[0]
            out[1] = node[1] if node[0] == 1 else 0
            out[2] = node[2] if node[0] == 1 else 0
            return
    ncell = (1 << K) ** n
    for t in range(ncell):
        rr[t] = 0
        rs[t] = 0
        rd[t] = 0
    out[0] = 0
    out[1] = 0
    out[2] = 0
    seen_in = False
    seen_out = False
    sp_pos = False
    sp_neg = False
    top = 1
    for d in range(4):
        stack[0, d] = 0
    while top > 0:
        top -= 1
        k = stack[top, 0]
        for d in range(3):
            c[d] = stack[top, 1 + d]
        _sub_box(llo, lhi, axes, k, c, blo, bhi)
        _ws_node(bk, ints, roles, owner, dlo, dhi, branches, ndof, blo, bhi, V, plo, phi, B,
                 X, fw, tw, False, budget, use_sc, strong, eb, etab, node)
        if node[0] == -1:
            seen_out = True
            _block(rr, K, k, c, n, -1)
            _block(rs, K, k, c, n, 2)
            _block(rd, K, k, c, n, 2)
        elif node[0] == 1:
            seen_in = True
            _block(rr, K, k, c, n, 1)
            if node[1] != 0:
                _block(rs, K, k, c, n, node[1])
                if node[1] > 0:
                    sp_pos = True
                else:
                    sp_neg = True
            if node[2] >= need_level:
                _block(rd, K, k, c, n, node[2])
        if seen_in and seen_out:
            return                # reachable and unreachable poses: nothing is uniform
        need = node[0] == 0 or (node[0] == 1 and node[1] == 0)
        if sp_pos and sp_neg:
            need = node[0] == 0
        if need and k < K:
            top = _push_children(stack, top, k, c, n)
    for d in range(3):
        c[d] = 0
    if not _block(rr, K, 0, c, n, 0):
        return
    if seen_out:
        out[0] = -1
        return
    out[0] = 1
    if sp_pos and sp_neg or not _block(rs, K, 0, c, n, 0):
        return
    out[1] = 1 if sp_pos else -1
    # phase 2: the fibre test on the coarsest sub-boxes left open
    top = 1
    for d in range(4):
        stack[0, d] = 0
    while top > 0:
        top -= 1
        k = stack[top, 0]
        for d in range(3):
            c[d] = stack[top, 1 + d]
        if _block(rd, K, k, c, n, 0):
            continue
        _sub_box(llo, lhi, axes, k, c, blo, bhi)
        _ws_node(bk, ints, roles, owner, dlo, dhi, branches, ndof, blo, bhi, V, plo, phi, B,
                 X, fw, tw, k > 0, budget, use_sc, strong, eb, etab, node)
        if node[0] == 1 and node[1] != 0 and node[2] >= need_level:
            _block(rd, K, k, c, n, node[2])
        elif k < K:
            top = _push_children(stack, top, k, c, n)
        else:
            return
    level = 2
    for t in range(ncell):
        if rd[t] < level:
            level = rd[t]
    out[2] = level


# --- kernels: leaves of a map ------------------------------------------------------
@pjit
def _leaf_proofs(levels, coords, lo, hi, axes, flo, fhi, per, space, bk, ints, roles, owner,
                 dlo, dhi, branches, msign, ndof, eb, etab, odd, K, budget, use_sc, strong,
                 whole, out):
    """(L, 4) proofs of leaves (see :func:`_jt_leaf`, :func:`_ws_leaf`)."""
    L = coords.shape[0]
    nv = roles.shape[0]
    n = axes.shape[0]
    ncell = (1 << K) ** n
    for blk in prange((L + 63) // 64):
        V = np.zeros((nv, 2))
        M = np.zeros((nv, 2))
        W = np.zeros((nv, 2))
        plo, phi = fb.power_tables(nv, bk[4])
        B = np.zeros((2 * ndof, 2))
        X = np.zeros((ndof, 2))
        fw = fb.fibre_work(V, B)
        tw = two_roots_work(eb, nv, ndof)
        r1 = np.zeros(ncell, dtype=np.int8)
        r2 = np.zeros(ncell, dtype=np.int8)
        r3 = np.zeros(ncell, dtype=np.int8)
        stack = np.zeros((STACK, 4), dtype=np.int64)
        c = np.zeros(3, dtype=np.int64)
        llo = np.empty(3)
        lhi = np.empty(3)
        blo = np.empty(3)
        bhi = np.empty(3)
        modes = np.zeros(3, dtype=np.int64)
        acc = np.zeros(3, dtype=np.int64)
        node = np.zeros(3, dtype=np.int64)
        res = np.zeros(4, dtype=np.int64)
        for i in range(blk * 64, min(L, (blk + 1) * 64)):
            leaf_box(coords, i, levels[i], lo, hi, axes, flo, fhi, per, llo, lhi)
            V[:, :] = 0.0
            M[:, :] = 0.0
            W[:, :] = 0.0
            B[:, :] = 0.0
            res[:] = 0
            if space == WORKSPACE:
                _ws_leaf(bk, ints, roles, owner, dlo, dhi, branches, ndof, llo, lhi, axes, K,
                         budget, use_sc, strong, whole[i], eb, etab, V, plo, phi, B, X, fw, tw,
                         r1, r2, r3, stack, c, blo, bhi, node, res)
            else:
                _jt_leaf(bk, ints, roles, owner, dlo, dhi, msign, ndof, llo, lhi, axes, K,
                         budget, whole[i], odd, V, M, B, W, plo, phi, r1, r2, stack, c, blo,
                         bhi, modes, acc, fw, res)
            for j in range(4):
                out[i, j] = res[j]


#: the kernel every certificate of a mechanism's map calls (for the CLI's notice)
PROOF_KERNELS = (_leaf_proofs,)


@pjit
def _sign_straddles(levels, coords, lo, hi, axes, flo, fhi, space, bk, ints, roles, owner,
                    dlo, dhi, branches, msign, ndof, eb, etab, out):
    """``out[i]``: two thin points of leaf i (its centre, then its corners) have
    proved signs that give different labels (mode signs; reachability, det A)."""
    n = axes.shape[0]
    nv = roles.shape[0]
    per = np.zeros(n, dtype=np.bool_)
    nb = coords.shape[0]
    for blk in prange((nb + 63) // 64):
        # scratch per block of leaves, zeroed per leaf as it was allocated per leaf
        V = np.zeros((nv, 2))
        M = np.zeros((nv, 2))
        plo, phi = fb.power_tables(nv, bk[4])
        B = np.zeros((2 * ndof, 2))
        X = np.zeros((ndof, 2))
        fw = fb.fibre_work(V, B)
        tw = two_roots_work(eb, nv, ndof)
        llo = np.empty(3)
        lhi = np.empty(3)
        plo3 = np.empty(3)
        phi3 = np.empty(3)
        mid3 = np.empty(3)
        node = np.zeros(3, dtype=np.int64)
        modes = np.zeros(3, dtype=np.int64)
        seen = np.zeros((2 ** n + 1, 3), dtype=np.int64)
        for i in range(blk * 64, min(nb, (blk + 1) * 64)):
            for arr in (V, M, B, X):
                arr[:, :] = 0.0
            node[:] = 0
            modes[:] = 0
            seen[:, :] = 0
            leaf_box(coords, i, levels[i], lo, hi, axes, flo, fhi, per, llo, lhi)
            for j in range(3):
                mid3[j] = 0.5 * llo[j] + 0.5 * lhi[j]
            out[i] = False
            for p in range(2 ** n + 1):
                thin_point(p, axes, llo, lhi, mid3, plo3, phi3)
                if space == WORKSPACE:
                    _ws_node(bk, ints, roles, owner, dlo, dhi, branches, ndof, plo3, phi3, V,
                             plo, phi, B, X, fw, tw, False, 0, False, False, eb, etab, node)
                    s0, s1, s2 = node[0], node[1] if node[0] == 1 else 0, 0
                else:
                    _set_joints(roles, owner, ndof, plo3, phi3, V, M, B)
                    _jt_modes(bk, ints, msign, V, plo, phi, modes)
                    s0, s1, s2 = modes[0], modes[1], modes[2]
                found = False
                for q in range(p):
                    a0, a1, a2 = seen[q, 0], seen[q, 1], seen[q, 2]
                    if space == WORKSPACE:
                        if (s0 != 0 and a0 != 0 and s0 != a0) or (
                                s0 == 1 and a0 == 1 and s1 != 0 and a1 != 0 and s1 != a1):
                            found = True
                    elif ((s0 != 0 and a0 != 0 and s0 != a0)
                          or (s1 != 0 and a1 != 0 and s1 != a1)
                          or (s2 != 0 and a2 != 0 and s2 != a2)):
                        found = True
                if found:
                    out[i] = True
                    break
                seen[p, 0] = s0
                seen[p, 1] = s1
                seen[p, 2] = s2


@jit
def _domain_cells(bk, ints, roles, owner, nvar, box, scale, budget):
    """Is there no solution of the equations in the box of mechanism variables?

    ``box`` (nvar x 2); each cell is done when one equation excludes 0 on it;
    otherwise its widest variable (relative to ``scale``) is halved. False when
    ``budget`` cells do not decide it.
    """
    nv = roles.shape[0]
    V = np.zeros((nv, 2))
    plo = np.empty((nv, bk[4] + 1))
    phi = np.empty((nv, bk[4] + 1))
    stack = np.empty((256, nvar, 2))
    stack[0] = box
    cell = np.empty((nvar, 2))        # the popped cell (a copy per cell before)
    top = 1
    used = 0
    while top > 0:
        top -= 1
        cell[:, :] = stack[top]
        used += 1
        if used > budget:
            return False
        for j in range(nvar):
            fb.set_variable(V, roles, owner, j, cell[j, 0], cell[j, 1])
        done = False
        for i in range(ints[fb.H_DOF]):
            f = fb.bank_value(bk, ints[fb.H_F] + i, V, plo, phi)
            if f[0] > 0.0 or f[1] < 0.0:
                done = True
                break
        if done:
            continue
        best = -1
        wbest = 0.0
        for j in range(nvar):
            w = (cell[j, 1] - cell[j, 0]) / scale[j]
            if w > wbest:
                wbest, best = w, j
        if best < 0 or wbest < 1e-12 or top + 2 > stack.shape[0]:
            return False
        mid = 0.5 * (cell[best, 0] + cell[best, 1])
        stack[top] = cell
        stack[top, best, 1] = mid
        stack[top + 1] = cell
        stack[top + 1, best, 0] = mid
        top += 2
    return True


# --- the mechanism's kernels for a region ----------------------------------------------
_PACKED: dict = {}


def _pack(mech, key):
    k = (mech, key)     # the object: equal fields, never a hash collision
    if k not in _PACKED:
        d = derive(mech)
        if key == "sc":
            # the workspace: the characteristic surfaces, and the factors of the
            # DKP discriminant in all the joints for the joints' box of a pose box
            _PACKED[k] = fb.pack(d, discriminant_factors(mech, ()),
                                 characteristic_surfaces_trig(mech))
        elif key == "plain":
            _PACKED[k] = fb.pack(d)
        else:
            _PACKED[k] = fb.pack(d, discriminant_factors(mech, key))
    return _PACKED[k]


def slice_value(text: str, angle: bool):
    """``(q, flo, fhi)`` of a slice ``name=expr`` from one exact parse
    (:func:`certify.mechanism.exact_eval`, which reads each literal as written).

    ``q`` is the exact value (a Fraction) of a length slice whose expression is
    rational, else None; ``[flo, fhi]`` are floats that contain the exact value:
    thin where it is exactly a float (a thin non-zero angle holds no rational
    point: :mod:`certify.exact`), else its ball's ends rounded outwards and
    padded by :data:`certify.exact.SLAB` (relative, at least absolute) so that
    the slab holds rational points, as :func:`certify.exact.slice_enclosure`
    pads. An angle is brought into ``[-pi, pi)`` on the ball. ``q`` is kept
    only when it is checked (in rationals) to lie in ``[flo, fhi]``.
    """
    from .mechanism import exact_eval
    expr = split_slice(text)[1] if "=" in text else text.strip()
    q, ball = exact_eval(expr, {}, "the slice value")
    if angle:
        k = math.floor((float(ball.mid()) + math.pi) / (2 * math.pi))
        if k != 0:
            import flint
            q, ball = None, ball - 2 * k * flint.arb.pi()
        q = None           # the factors are substituted for a length slice only
    lo, hi = exact.ball_floats(ball)
    if lo != hi:
        width = exact.SLAB * max(1.0, abs(float(ball.mid())))
        lo, hi = ia.round_down(lo - width), ia.round_up(hi + width)
    if q is not None and not Fraction(lo) <= q <= Fraction(hi):
        q = None           # never: the ball holds q
    return q, lo, hi


def region_kernels(mech, region):
    """(kernels, exact slice value, odd) of a region, as the fast map chooses the
    kernels (:meth:`octree.generic.Pipeline.kernels_for`): a joint map whose slice
    fixes a length joint at a rational value (or no slice) gets the factors of
    the DKP discriminant with the value substituted exactly; a workspace map
    the characteristic surfaces and the discriminant's factors in all the
    joints. The exact value (a Fraction) is returned where the factors hold on
    the exact slice only, else None; ``odd`` flags the factors of odd
    multiplicity (:func:`odd_factors`)."""
    if region.space != JOINT:
        return _pack(mech, "sc"), None, odd_factors(mech, ())
    if region.slice_name is None:
        return _pack(mech, ()), None, odd_factors(mech, ())
    v = mech.variable(region.slice_name)
    value = slice_value(region.slice_text, v.is_angle)[0]
    if value is None:
        return _pack(mech, "plain"), None, np.zeros(0, dtype=np.bool_)
    fixed = ((v.name, value),)
    return _pack(mech, fixed), value, odd_factors(mech, fixed)


def odd_factors(mech, fixed) -> np.ndarray:
    """Which factors of :func:`certify.derive.discriminant_factors` (in its order)
    have odd multiplicity in the DKP discriminant: only these change its sign
    (:func:`certify.derive.discriminant_factorization`, cached there)."""
    return np.array([e % 2 == 1 for _, e in discriminant_factorization(mech, fixed)],
                    dtype=np.bool_)


_EXTRA: dict = {}


def extra_bank(mech):
    """(eb, etab): the extra polynomials of :func:`_two_roots`, D and the leading
    coefficient of each 2-DOF reduction of degree 2 (definite, D of the
    joints alone), each followed by its derivatives in the joints; ``etab``
    rows ``(reduction, first row)``."""
    key = mech
    if key not in _EXTRA:
        from .algebra import PolyBank
        d = derive(mech)
        R = mech.ring
        polys, tab = [R.constant(1)], []
        for r, red in enumerate(d.reductions):
            if mech.dof != 2 or red.degree != 2 or not red.definite or not red.D_joint:
                continue
            tab.append((r, len(polys)))
            for P in (red.D, red.coeffs[2]):
                polys.append(P)
                polys.extend(diff(P, mech, v.name) for v in mech.joints)
        b = PolyBank.from_flint(polys, R.names())
        _EXTRA[key] = ((b.exps, b.clo, b.chi, b.offsets, max(b.dmax, 1)),
                       np.array(tab, dtype=np.int64).reshape(-1, 2))
    return _EXTRA[key]


def _args(k):
    b = k.bank
    return fb.bank_args(b), k.ints, k.roles, k.owner


def max_sub_levels(ndim: int) -> int:
    """The deepest sub-box level the search stacks and cell grids hold."""
    k = 0
    while 1 + (k + 1) * (2 ** ndim - 1) <= STACK and (1 << (k + 1)) ** ndim <= MAX_CELLS:
        k += 1
    return k


# --- the prover ----------------------------------------------------------------------
_DOMAIN: dict = {}


class MechanismProver:
    """The proofs of :func:`certify.maps.certify_map` for a generic map (module notes).

    ``m``: a map whose ``geom`` has ``mechanism`` and ``mode`` (a design of
    :mod:`octree.generic`) and whose region is one of the mechanism's
    (``Pipeline.region``).
    """

    def __init__(self, m, *, sub_levels: int | None = None,
                 straddle_budget_s: float | None = STRADDLE_BUDGET_S):
        self.m = m
        self.mech = m.geom.mechanism
        self.mode = int(getattr(m.geom, "mode", 0))
        self.d = derive(self.mech)
        r = m.region
        self.region = r
        self.space = r.space
        self.ndof = self.mech.dof
        self.kernels, self.exact_slice, self.odd = region_kernels(self.mech, r)
        self.branches = np.array(self.d.modes[self.mode], dtype=np.int64)
        self.msign = np.array([l.mode_sign for l in self.d.legs], dtype=np.int64)
        self.K = SUB_LEVELS[r.ndim] if sub_levels is None else int(sub_levels)
        if not (0 <= self.K and 1 + self.K * (2 ** r.ndim - 1) <= STACK
                and (1 << self.K) ** r.ndim <= MAX_CELLS):
            raise ValueError(f"sub_levels {self.K} in {r.ndim}D: the sub-box search holds "
                             f"{STACK} boxes and {MAX_CELLS} cells; take 0 to "
                             f"{max_sub_levels(r.ndim)}")
        self.budget = CERT_FIBRE_BUDGET
        self.straddle_budget_s = straddle_budget_s
        # the reduced angle's domain rounded outwards (module notes)
        lo, hi = self.kernels.lo.copy(), self.kernels.hi.copy()
        for k, v in enumerate(self.mech.variables):
            if v.is_angle:
                lo[k], hi[k] = ia.round_down(-math.pi), ia.round_up(math.pi)
        self.dlo, self.dhi = lo, hi
        # the characteristic surfaces decide the count only where every solution
        # is in the pose's working mode (the mode is a function of the joints)
        self.use_sc = bool(self.d.joint_modes)
        self.flo, self.fhi = self.fixed_enclosure()
        self.exact = exact_mechanism(self.mech)
        self.eb, self.etab = extra_bank(self.mech)
        self._domain = None
        note = self.mech.rational_note()
        self.notes = [] if note is None else [note]
        #: (edge leaves, their widened boxes' proofs), set by certify_map
        self.seam = None

    # ---- enclosures ----
    def slice_index(self):
        r = self.region
        if r.slice_text is None:
            return None
        return [k for k in range(self.ndof) if k not in r.axis_index][0]

    def fixed_enclosure(self):
        """(flo, fhi): the three coordinates' fixed values; the slice value enclosed
        exactly (:func:`slice_value`)."""
        r = self.region
        flo = r.fixed.astype(np.float64).copy()
        fhi = flo.copy()
        j = self.slice_index()
        if j is not None:
            name = split_slice(r.slice_text)[0]
            # the same parse as the exact value of region_kernels: it lies inside
            _, flo[j], fhi[j] = slice_value(r.slice_text, self.mech.variable(name).is_angle)
        return flo, fhi

    def _kernel_args(self, levels, coords, widen, fixed=None):
        r = self.region
        flo, fhi = (self.flo, self.fhi) if fixed is None else fixed
        bk, ints, roles, owner = _args(self.kernels)
        return (levels.astype(np.int64), np.ascontiguousarray(coords, dtype=np.int64), r.lo,
                r.hi, r.axis_index, flo, fhi, np.array(r.periodic, dtype=np.bool_) & widen,
                r.space, bk, ints, roles, owner, self.dlo, self.dhi, self.branches,
                self.msign, self.ndof, self.eb, self.etab)

    # ---- the skeleton's interface ----
    def signs(self, levels=None, coords=None, widen=False, fixed=None, whole=None,
              strong=False) -> np.ndarray:
        """(L, 4) proofs of the leaves (or the given boxes): joint ``[dkp, mode
        signs...]``, workspace ``[reach, det A sign, dkp level, 0]`` (level 1:
        the counts per det A sign are proved constant, 2: per mode too;
        ``strong``: seek level 2 only).

        ``whole`` (L,) bool: try the tests on each whole box before its
        sub-boxes (default: on the map's own leaves, where the fast map's test
        passed on the leaf, ``m.proven``; on other boxes, always). An order of
        work only: the proofs are the same either way.
        """
        m = self.m
        if whole is None:
            if levels is None and coords is None:
                whole = (m.proven & (W_DKP if self.space == WORKSPACE else J_DKP)) > 0
            else:
                whole = np.ones(len(levels), dtype=bool)
        levels = m.level if levels is None else levels
        coords = m.coords if coords is None else coords
        out = np.zeros((coords.shape[0], 4), dtype=np.int8)
        if coords.shape[0]:
            _leaf_proofs(*self._kernel_args(levels, coords, widen, fixed), self.odd, self.K,
                         self.budget, self.use_sc, bool(strong),
                         np.ascontiguousarray(whole, dtype=np.bool_), out)
        return out

    def count_ok(self, signs) -> np.ndarray:
        """Leaves with the DKP count proved constant (and the domain proof)."""
        if not self.domain_proved():
            return np.zeros(signs.shape[0], dtype=bool)
        if self.space == WORKSPACE:
            return (signs[:, 0] == 1) & (signs[:, 1] != 0) & (signs[:, 2] >= 1)
        return signs[:, 0] == 1

    def uniform(self, signs) -> np.ndarray:
        """Leaves with every field proved constant (the count itself comes later)."""
        if self.space == WORKSPACE:
            return (signs[:, 0] == -1) | ((signs[:, 0] == 1) & (signs[:, 1] != 0)
                                          & (signs[:, 2] >= 1))
        return (signs[:, 0] == 1) & self._modes_proved(signs)

    def proven_bits(self, signs) -> np.ndarray:
        """The fast map's proven bits (:mod:`certify.labels`) from the proofs."""
        if self.space == WORKSPACE:
            out = np.where(signs[:, 0] != 0, W_REACH, 0)
            out = np.where(signs[:, 0] == -1, W_FULL, out)
            out = np.where((signs[:, 0] == 1) & (signs[:, 1] != 0), out | W_SP, out)
            out = np.where((signs[:, 0] == 1) & (signs[:, 1] != 0) & (signs[:, 2] >= 1),
                           W_FULL, out)
            return out.astype(np.uint8)
        out = np.where(self._modes_proved(signs), J_MODE, 0)
        out = np.where(signs[:, 0] == 1, out | J_DKP, out)
        return out.astype(np.uint8)

    def _n_modes(self) -> int:
        return sum(len(l.branches) == 2 for l in self.d.legs) if self.d.joint_modes else 0

    def _modes_proved(self, signs) -> np.ndarray:
        k = self._n_modes()
        return (signs[:, 1:1 + k] != 0).all(axis=1) if k else np.ones(signs.shape[0], bool)

    # ---- the domain proof ----
    def domain_proved(self) -> bool:
        if self._domain is None:
            t0 = time.perf_counter()
            box = domain_box(self)
            # keyed by the mechanism object and the exact box (floats): equal
            # keys are the same proof, never a hash collision
            key = (self.mech, box.tobytes(), self.kernels.lo.tobytes(),
                   self.kernels.hi.tobytes())
            if key not in _DOMAIN:
                _DOMAIN[key] = domain_proof(self, box)
            self._domain = _DOMAIN[key]
            if not self._domain:
                self.notes.append("no DKP count is certified: solutions of the region's "
                                  "joint points were not proved to stay off the boundary "
                                  "of the pose domain")
            self.domain_seconds = time.perf_counter() - t0
        return self._domain

    # ---- counts ----
    def count_box(self, leaf):
        """Box (blo, bhi) of the three coordinates in which a leaf's count is
        proved, and whether it is a bridge (off the slice: to be proved first)."""
        lo, hi = self._bounds()
        r = self.region
        blo, bhi = self.flo.copy(), self.fhi.copy()
        blo[r.axis_index] = lo[leaf]
        bhi[r.axis_index] = hi[leaf]
        slab = self.bridge_slab()
        if slab is None:
            return blo, bhi, False
        j = self.slice_index()
        blo[j], bhi[j] = slab
        return blo, bhi, True

    def bridge_slab(self):
        """``(lo, hi)`` of the slice coordinate on the bridge boxes of the counts,
        or None where the counts are taken on the slice's own enclosure: a joint
        slice that holds rational points (a length; the angle 0; a padded
        enclosure), a workspace slice that is a padded slab (``X*`` near the
        slice lies in it)."""
        j = self.slice_index()
        if j is None:
            return None
        lo, hi = self.flo[j], self.fhi[j]
        if self.space == JOINT:
            v = self.mech.joints[j]
            if self.exact_slice is not None or not v.is_angle or lo != hi \
                    or exact.angle_point(lo, hi) is not None:
                return None
        elif lo != hi:
            return None
        return exact.slab(float(lo), angle=self._coord_is_angle(j))

    def _bounds(self):
        if getattr(self, "_bb", None) is None:
            self._bb = self.m.box_bounds()
        return self._bb

    def _coord_is_angle(self, j) -> bool:
        vars_ = self.mech.pose if self.space == WORKSPACE else self.mech.joints
        return vars_[j].is_angle

    def prepare_counts(self, leaves, signs):
        """Prove the bridge boxes of the candidate leaves (one batch); ``signs``
        are the leaves' proofs (a workspace count is checked against them)."""
        self._bridged = {}
        self._signs = signs
        j = self.slice_index()
        if j is None or not len(leaves):
            return
        blo, bhi, bridge = self.count_box(int(leaves[0]))
        if not bridge:
            return
        fixed = (self.flo.copy(), self.fhi.copy())
        fixed[0][j], fixed[1][j] = blo[j], bhi[j]
        s = self.signs(self.m.level[leaves], self.m.coords[leaves], fixed=fixed)
        ok = self.count_ok(s)
        for leaf, good in zip(leaves, ok):
            self._bridged[int(leaf)] = bool(good)

    def count(self, leaf, members=None):
        """(n, a, b) proved at a rational point of the leaf's count box (joint:
        n, dkp_pos, dkp_neg; workspace: n, dkp_in_aspect, det A sign), or None.

        A workspace count per mode (dkp_in_aspect) needs the legs' signs of the
        solutions proved constant (proof level 2) on every leaf of the
        component (``members``), unless the pose's own solution is the only
        one with its det A sign: then dkp_in_aspect is 1 (the pose is in its
        mode); where neither holds it is -1 (not proved)."""
        blo, bhi, bridge = self.count_box(leaf)
        if bridge and not self._bridged.get(int(leaf), False):
            return None
        if self.space == JOINT:
            for f in (0.5, 0.3, 0.7):
                q = self._joint_point(blo, bhi, f)
                if q is None:
                    continue
                lab = self.exact.joint_label(self.exact.joint_values(q))
                if lab is not None:
                    return lab[1], lab[2], lab[3]
            return None
        for f in (0.5, 0.3, 0.7):
            X0 = [blo[k] + f * (bhi[k] - blo[k]) for k in range(self.ndof)]
            lab = self.exact.pose_label(blo, bhi, X0, list(self.branches), self._domains())
            if lab is None:
                continue
            code, sp, n, inside, same_sign = lab
            if sp != self._signs[leaf, 1]:
                # X* lies in the count box, whose det A sign is the leaf's proved
                # one: never happens; if it did, the leaf is left undecided
                self.notes.append(f"leaf {leaf}: det A sign {sp} at an exact solution, "
                                  f"{self._signs[leaf, 1]} proved; its count is not used")
                return None
            if same_sign != 1 and not self._per_mode(leaf, members, bridge, sp):
                inside = -1
            return n, inside, sp
        return None

    def _per_mode(self, leaf, members, bridge, sp) -> bool:
        """Is the count per mode carried over the component? Level-2 proofs (the
        legs' signs) on every box the count is carried through: the
        component's leaves (``members``; the leaf alone without it), their boxes
        widened by one ulp at a periodic end (the seam's glued faces,
        :func:`certify.maps.certify_map`: ``self.seam``), and the bridge box."""
        members = np.array([leaf] if members is None else members, dtype=np.int64)
        if not self._strong(members):
            return False
        m = self.m
        if self.seam is not None:
            edge, wide = self.seam
            at = members[edge[members]]
            need = at[wide[at, 2] != 2]
            if need.size:
                s = self.signs(m.level[need], m.coords[need], widen=True, strong=True)
                if not ((s[:, 0] == 1) & (s[:, 1] == sp) & (s[:, 2] == 2)).all():
                    return False
        if bridge:
            blo, bhi, _ = self.count_box(leaf)
            j = self.slice_index()
            fixed = (self.flo.copy(), self.fhi.copy())
            fixed[0][j], fixed[1][j] = blo[j], bhi[j]
            s = self.signs(m.level[[leaf]], m.coords[[leaf]], fixed=fixed, strong=True)
            if not (s[0, 0] == 1 and s[0, 1] == sp and s[0, 2] == 2):
                return False
        return True

    def _strong(self, members) -> bool:
        """Level-2 proofs (the legs' signs) on every leaf of a component."""
        m = self.m
        need = members[self._signs[members, 2] != 2]
        if not need.size:
            return True
        s = self.signs(m.level[need], m.coords[need], strong=True)
        return bool(((s[:, 0] == 1) & (s[:, 1] == self._signs[need, 1]) & (s[:, 2] == 2)).all())

    def _domains(self):
        return {v.name: self.mech.domain(v.name) for v in self.mech.joints if not v.is_angle}

    def _joint_point(self, blo, bhi, f):
        q = {}
        j = self.slice_index()
        for k, v in enumerate(self.mech.joints):
            if k == j and self.exact_slice is not None:
                q[v.name] = self.exact_slice
                continue
            p = rational_in(blo[k], bhi[k], v.is_angle, f if k != j else 0.5)
            if p is None:
                return None
            q[v.name] = p
        return q

    def fill(self, value):
        """Per-leaf arrays (count, detail) entries of a component's value
        (detail -1: not proved)."""
        n, a, b = value
        if self.space == JOINT:
            return n, (a, b)
        return n, (a, 0)

    def expected(self, signs, count, detail) -> np.ndarray:
        """The label code the proofs give each leaf (-2 where not all is proved)."""
        n = np.minimum(count.astype(np.int64), FIELD_MAX)
        a = np.minimum(detail[:, 0].astype(np.int64), FIELD_MAX)
        b = np.minimum(detail[:, 1].astype(np.int64), FIELD_MAX)
        s = signs.astype(np.int64)
        if self.space == WORKSPACE:
            code = 1 | ((s[:, 1] > 0) << 1) | (n << 2) | (a << 5)
            code = np.where(s[:, 0] == -1, 0, code)
            full = (s[:, 0] == -1) | ((s[:, 0] == 1) & (s[:, 1] != 0) & (count >= 0)
                                      & (detail[:, 0] >= 0))
            return np.where(full, code, -2)
        code = (n << 2) | (a << 5) | (b << 8)
        for k in range(self._n_modes()):
            code |= (s[:, 1 + k] > 0).astype(np.int64) << mode_bit(k)
        full = (count >= 0) & self._modes_proved(signs)
        return np.where(full, code, -2)

    def contradictions(self, label, signs, count, detail):
        """(mask, reasons) of labelled leaves that a proved field refutes."""
        c = np.maximum(label, 0).astype(np.int64)
        has = label >= 0
        n = count.astype(np.int64)
        a = detail[:, 0].astype(np.int64)
        b = detail[:, 1].astype(np.int64)
        s = signs.astype(np.int64)
        checks = []
        lab_n, lab_a, lab_b = (c >> 2) & 7, (c >> 5) & 7, (c >> 8) & 7
        if self.space == WORKSPACE:
            reach = (c & 1) > 0
            sp = np.where(c & 2, 1, -1)
            checks.append(("proved unreachable, labelled reachable", (s[:, 0] == -1) & reach))
            checks.append(("proved reachable, labelled unreachable", (s[:, 0] == 1) & ~reach))
            checks.append(("det A sign proved opposite", (s[:, 0] == 1) & reach
                           & (s[:, 1] != 0) & (s[:, 1] != sp)))
            checks.append(("DKP count proved different", (s[:, 0] == 1) & reach & (n >= 0)
                           & ((lab_n != np.minimum(n, 7))
                              | ((a >= 0) & (lab_a != np.minimum(a, 7))))))
        else:
            for k in range(self._n_modes()):
                bit = np.where((c >> mode_bit(k)) & 1, 1, -1)
                checks.append((f"mode sign {k} proved opposite",
                               (s[:, 1 + k] != 0) & (s[:, 1 + k] != bit)))
            checks.append(("DKP count proved different", (n >= 0) & (
                (lab_n != np.minimum(n, 7)) | (lab_a != np.minimum(a, 7))
                | (lab_b != np.minimum(b, 7)))))
        return refuted(checks, has)

    # ---- straddles ----
    def straddles(self, leaves) -> np.ndarray:
        """Boundary leaves with two points whose labels are proved different."""
        m = self.m
        leaves = np.asarray(leaves, dtype=np.int64)
        out = np.zeros(leaves.size, dtype=np.bool_)
        if not leaves.size:
            return out
        a = self._kernel_args(m.level[leaves], m.coords[leaves], False)
        # (no widening: every point of the leaf's own closed box is the map's)
        _sign_straddles(*(a[:7] + a[8:]), out)
        # exact labels where the fast map saw two labels among its sample
        # points (the same points, moved inwards): an order of work, not a proof
        rest = np.flatnonzero(~out & ((m.seen[leaves] >= 0).sum(axis=1) > 1))
        if not self.domain_proved():
            return out
        if rest.size and not self._slice_points_exact():
            self.notes.append("the slice value is not a rational on the slice: straddles "
                              "are proved by the thin points' signs only")
            return out
        t0 = time.perf_counter()
        for k in rest:
            if self.straddle_budget_s is not None and \
                    time.perf_counter() - t0 > self.straddle_budget_s:
                self.notes.append("straddle budget spent: some boundary leaves were not "
                                  "examined with exact labels")
                break
            out[k] = self._exact_straddle(int(leaves[k]))
        return out

    def _slice_points_exact(self) -> bool:
        """Do the exact labels' points lie on the exact slice? No slice; a thin
        enclosure (the value is that float: a rational point of it is on the
        slice, and a thin non-zero angle gives none); a joint length slice
        with its exact value (used as is). A padded enclosure of an irrational
        value (``sqrt(300)``, ``pi/3``) is a slab: its rational points are off
        the slice, and a straddle resting on them would be a claim about
        another slice."""
        j = self.slice_index()
        if j is None or self.flo[j] == self.fhi[j]:
            return True
        return self.space == JOINT and self.exact_slice is not None

    def _exact_straddle(self, leaf) -> bool:
        """Exact labels at the centre, then near each corner, until two differ."""
        lo, hi = self._bounds()
        r = self.region
        n = r.ndim
        blo, bhi = self.flo.copy(), self.fhi.copy()
        blo[r.axis_index] = lo[leaf]
        bhi[r.axis_index] = hi[leaf]
        seen = None
        fr = [[0.5] * n] + [[1e-3 if not (c >> d) & 1 else 1 - 1e-3 for d in range(n)]
                            for c in range(2 ** n)]
        for f in fr:
            lab = self._point_label(blo, bhi, dict(zip(r.axis_index.tolist(), f)))
            if lab is None:
                continue
            if seen is None:
                seen = lab
            elif lab != seen:
                return True
        return False

    def _point_label(self, blo, bhi, frac):
        """An exact label of a point of the box near the fractions ``frac`` of its
        axes (None: not proved)."""
        if self.space == JOINT:
            q = {}
            j = self.slice_index()
            for k, v in enumerate(self.mech.joints):
                if k == j and self.exact_slice is not None:
                    q[v.name] = self.exact_slice
                    continue
                f = frac.get(k, 0.5)
                if v.is_angle:
                    w = 1e-3 * (bhi[k] - blo[k])
                    c = blo[k] + f * (bhi[k] - blo[k])
                    p = rational_in(max(blo[k], c - w), min(bhi[k], c + w), True) \
                        if blo[k] < bhi[k] else rational_in(blo[k], bhi[k], True)
                else:
                    p = rational_in(blo[k], bhi[k], False, f)
                if p is None:
                    return None
                q[v.name] = p
            lab = self.exact.joint_label(self.exact.joint_values(q))
            return None if lab is None else lab[0]
        # workspace: a proved unreachable rational pose, else X* near it
        X0 = [blo[k] + frac.get(k, 0.5) * (bhi[k] - blo[k]) for k in range(self.ndof)]
        j = self.slice_index()
        if self.ndof == 3 and (j is None or j != 2):
            w = 1e-3 * (bhi[2] - blo[2])
            T = rational_in(max(blo[2], X0[2] - w), min(bhi[2], X0[2] + w), True) \
                if blo[2] < bhi[2] else rational_in(blo[2], bhi[2], True)
        elif self.ndof == 3:
            T = rational_in(blo[2], bhi[2], True)
        else:
            T = None
        if self.ndof == 2 or T is not None:
            P = list(X0[:2]) + ([T] if self.ndof == 3 else [])
            if self.exact.unreachable(P, list(self.branches)):
                return 0
        lab = self.exact.pose_label(blo, bhi, X0, list(self.branches), self._domains())
        return None if lab is None else lab[0]


def domain_box(p: MechanismProver) -> np.ndarray:
    """The box (2 ndof x 2: pose variables, then joints) of :func:`domain_proof`.

    Pose variables: their domains. Joints: the joint map's region (the leaves'
    union, one ulp wider at a periodic end, and the slice enclosure; where the
    counts are proved on bridge boxes off a thin slice, the bridge's slab, so
    that the exact counts taken there are covered too: :meth:`MechanismProver.
    count_box`); a workspace map's: every joint point the IK can give, the
    joint domain.
    """
    mech = p.mech
    nd = p.ndof
    box = np.zeros((2 * nd, 2))
    for k, v in enumerate(mech.variables):
        box[k] = (p.dlo[k], p.dhi[k])
    r = p.region
    if p.space == JOINT:
        for j in range(nd):
            box[nd + j] = (p.flo[j], p.fhi[j])
        for d, j in enumerate(r.axis_index):
            a, b = r.lo[d], r.hi[d]
            if r.periodic[d]:
                a, b = ia.round_down(a), ia.round_up(b)
            box[nd + j] = (a, b)
        j = p.slice_index()
        if j is not None and p.bridge_slab() is not None:
            slo, shi = p.bridge_slab()
            box[nd + j] = (min(box[nd + j, 0], slo), max(box[nd + j, 1], shi))
    return box


def domain_proof(p: MechanismProver, box: np.ndarray | None = None) -> bool:
    """No DKP solution of a joint point of the region lies on the boundary of
    the pose domain (module notes): for each end of each pose length variable,
    the equations have no solution with that variable at the end, the other
    pose variables in their domains (angles: the whole circle) and the joints
    in :func:`domain_box`."""
    mech = p.mech
    nvar = 2 * p.ndof
    box = domain_box(p) if box is None else box
    scale = np.maximum(box[:, 1] - box[:, 0], 1e-300)
    bk, ints, roles, owner = _args(p.kernels)
    for k, v in enumerate(mech.pose):
        if v.is_angle:
            continue
        for end in (p.kernels.lo[k], p.kernels.hi[k]):
            face = box.copy()
            face[k] = (end, end)
            if not _domain_cells(bk, ints, roles, owner, nvar, face, scale, DOMAIN_BUDGET):
                return False
    return True

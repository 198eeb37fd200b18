"""Certified lift of a joint-space loop: non-singular assembly-mode changes.

A closed loop ``q(t)``, ``t in [0, 1]``, in a joint slice ``alpha2 = const``
(a circle of radius ``r`` around a centre in the (rho1, alpha3) plane) is
lifted by continuing one DKP solution ``phi(t)`` of

    f(phi; q) = (K - c cos phi)^2 + (y - a sin phi)^2 - rho1^2,   c = a + b

(docs/model.md; ``y = l2 sin alpha2``, ``K = l3 cos alpha3``). The float
continuation (Newton from the previous angle, :func:`octree.loop.lift_loop`)
proposes the lift; the certificate (:func:`certify_lift`) then proves it
piece by piece. On each piece ``[t_k, t_k+1]``:

* ``Q_k`` encloses ``q(t)`` over the piece and ``Phi_k`` is a small interval
  around the proposed angles;
* the interval Newton image ``N_k = m - f(m; Q_k) / f'(Phi_k; Q_k)`` lies in
  the interior of ``Phi_k``: for every ``q`` of the piece there is exactly one
  root in ``Phi_k`` and ``f' != 0`` there (Moore 1966);
* ``N_k`` lies in ``Phi_k+1``: the root at ``t_k+1`` is the same in both
  pieces, so the roots chain into one continuous lift. ``Phi_k`` starts at the
  proposed angles widened by the spread ``width(f(m; Q_k)) / |f'|`` and is
  doubled until the Newton image fits.

det A at the lifted pose equals ``-f'(phi)`` (checked exactly by
``udom verify-paper``), so its sign is proved constant along the whole lift: the
motion meets no parallel singularity. The start and end poses have the same
joint values (the loop is closed exactly: ``q(0) = q(1)``); they are proved
different when ``N_last`` is disjoint from the start root's enclosure modulo
``2 pi``, and equal when it lies inside it.
"""
from __future__ import annotations

import math

from . import intervals as ia
from .jit import jit


@jit
def _q_piece(t0, t1, rc, ac, r, th0, sgn, l3):
    """Enclosures of (rho1, K) over t in [t0, t1] on the circle (module notes)."""
    T = (t0, t1)
    TH = ia.add((th0, th0), ia.scale(sgn, ia.mul(ia.TWO_PI, T)))
    R = ia.add((rc, rc), ia.scale(r, ia.cos(TH)))
    A3 = ia.add((ac, ac), ia.scale(r, ia.sin(TH)))
    return R, ia.scale(l3, ia.cos(A3))


@jit
def _f(P, R, K, Y, A, Cc):
    """(f, df/dphi) over ``P``; ``A``, ``Cc`` enclose a and c = a + b."""
    C = ia.cos(P)
    S = ia.sin(P)
    u = ia.sub(K, ia.mul(Cc, C))
    v = ia.sub(Y, ia.mul(A, S))
    f = ia.sub(ia.add(ia.sqr(u), ia.sqr(v)), ia.sqr(R))
    d = ia.scale(2.0, ia.sub(ia.mul(Cc, ia.mul(u, S)), ia.mul(A, ia.mul(v, C))))
    return f, d


@jit
def _newton(plo, phi, R, K, Y, a, c):
    """(N, sign of f') of the interval Newton step over Phi = [plo, phi]."""
    m = 0.5 * plo + 0.5 * phi
    fm, _ = _f((m, m), R, K, Y, a, c)
    _, d = _f((plo, phi), R, K, Y, a, c)
    sg = ia.sign(d)
    if sg == 0:
        return (math.nan, math.nan), 0
    return ia.sub((m, m), ia.div(fm, d)), sg


#: the kernel every lift of a loop calls (for the CLI's notice)
LIFT_KERNELS = (_newton,)


def certify_lift(phis, ts, rc, ac, r, th0, sgn, Y, geom):
    """Prove a proposed lift (module notes). Returns a dict of the verdicts."""
    e = geom.enclosed
    a, c, l3 = e.a, e.c, geom.l3
    n = ts.size - 1
    boxes, signs, newton = [], [], []
    for k in range(n):
        R, K = _q_piece(ts[k], ts[k + 1], rc, ac, r, th0, sgn, l3)
        mid = 0.5 * (phis[k] + phis[k + 1])
        # start from the proposed angles and widen: Q_k is a box, so the roots
        # over it spread by about width(f(m; Q_k)) / |f'|
        fm, d = _f((mid, mid), R, K, Y, a, c)
        w = abs(phis[k + 1] - phis[k]) + (fm[1] - fm[0]) / max(abs(0.5 * (d[0] + d[1])), 1e-300)
        w = 2.0 * w + 1e-12 * (1 + abs(mid))
        for _ in range(8):
            box = (mid - w, mid + w)
            N, sg = _newton(box[0], box[1], R, K, Y, a, c)
            if sg != 0 and box[0] < N[0] and N[1] < box[1]:
                break
            w *= 2.0
        else:
            return {"certified": False, "failed_piece": k, "pieces": n}
        if boxes and not (box[0] <= newton[-1][0] and newton[-1][1] <= box[1]):
            return {"certified": False, "failed_piece": k, "pieces": n}
        boxes.append(box)
        signs.append(sg)
        newton.append(N)
    if len(set(signs)) != 1:
        return {"certified": False, "failed_piece": -1, "pieces": n}
    # the start root: unique in boxes[0] at t = 0 (first piece), enclosed by a
    # Newton step at t = 0 alone; the end root is in newton[-1]
    R0, K0 = _q_piece(0.0, 0.0, rc, ac, r, th0, sgn, l3)
    start, _ = _newton(boxes[0][0], boxes[0][1], R0, K0, Y, a, c)
    end = newton[-1]
    # the number of turns is a float guess; the membership tests below are the proof
    k = round((0.5 * (end[0] + end[1]) - 0.5 * (start[0] + start[1])) / math.tau)
    shift = ia.mul((float(k), float(k)), ia.TWO_PI)
    end_mod = ia.sub(end, shift)
    same = boxes[0][0] < end_mod[0] and end_mod[1] < boxes[0][1]
    different = end_mod[1] < start[0] or start[1] < end_mod[0]
    if same:
        # the end root lies where the start root is the only one: same pose
        different = False
    return {"certified": True, "pieces": n, "det_a_sign": int(-signs[0]),
            "start_phi": list(start), "end_phi": list(end_mod),
            "same_pose": bool(same), "different_pose": bool(different)}

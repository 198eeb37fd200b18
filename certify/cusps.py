"""Cusp points of a joint slice, certified.

A cusp point of the joint space is a joint point where three DKP solutions
meet: a triple root in ``phi`` of

    f(phi) = (K - c cos phi)^2 + (y - a sin phi)^2 - rho1^2,   c = a + b,

(eq. 10 read as in docs/model.md: ``y = l2 sin alpha2``, ``K = l3 cos alpha3``).
``f' = f'' = 0`` does not involve ``rho1``, so in a slice ``alpha2 = const``
the cusps are the solutions ``(K, phi)`` of the 2x2 system

    g1 = f'/2  = (K - c cos phi) c sin phi - (y - a sin phi) a cos phi = 0
    g2 = f''/2 = c^2 sin^2 phi + (K - c cos phi) c cos phi + a^2 cos^2 phi
                 + (y - a sin phi) a sin phi = 0,

with ``rho1 = sqrt((K - c cos phi)^2 + (y - a sin phi)^2)`` and, for each
``|K| < l3``, two cusps ``alpha3 = +-acos(K / l3)``.

Method: branch and prune over ``[-l3, l3] x [-pi, pi]`` with outward-rounded
interval enclosures of ``g1, g2`` (a box is discarded when either excludes
0), then the Krawczyk operator on each cluster of remaining boxes proves
existence and uniqueness of one zero in an inflated hull of the cluster, and
is iterated until the zero's box is narrower than ``tol``. Every remaining
box lies in a box with a proved unique zero, so no other cusp exists in the
slice: ``excluded_elsewhere``. ``f''' = 2 dg2/dphi`` is proved non-zero on each
box, so every cusp is a triple root exactly (not a quadruple one).

The slice value is enclosed with arb (:func:`certify.exact.slice_enclosure`),
so ``y`` is an interval holding the exact ``l2 sin alpha2``.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import flint
import numpy as np
from numba import prange

from . import intervals as ia
from .errors import InputError
from .exact import slice_enclosure
from .geometry import Geometry
from .jit import jit, pjit
from .krawczyk import krawczyk, midpoint, touching_clusters


@jit
def _g(K, P, Y, k):
    """Enclosures of (g1, g2, g3 = dg2/dphi) over the box K x P (module notes).

    ``k`` is a (5, 2) array of the geometry's enclosed constants ``a, c, a^2,
    c^2, c^2 - a^2`` (:attr:`certify.geometry.Geometry.enclosed`; an array
    because Numba's parallel loops take no nested tuples).
    """
    A, Cc, A2, C2, D = ((k[0, 0], k[0, 1]), (k[1, 0], k[1, 1]), (k[2, 0], k[2, 1]),
                        (k[3, 0], k[3, 1]), (k[4, 0], k[4, 1]))
    C = ia.cos(P)
    S = ia.sin(P)
    u = ia.sub(K, ia.mul(Cc, C))             # K - c cos
    v = ia.sub(Y, ia.mul(A, S))              # y - a sin
    g1 = ia.sub(ia.mul(Cc, ia.mul(u, S)), ia.mul(A, ia.mul(v, C)))
    g2 = ia.add(ia.add(ia.mul(C2, ia.sqr(S)), ia.mul(Cc, ia.mul(u, C))),
                ia.add(ia.mul(A2, ia.sqr(C)), ia.mul(A, ia.mul(v, S))))
    # g3 = 4 (c^2 - a^2) sin cos - c K sin + a y cos
    g3 = ia.add(ia.sub(ia.mul(ia.scale(4.0, D), ia.mul(S, C)), ia.mul(Cc, ia.mul(K, S))),
                ia.mul(A, ia.mul(Y, C)))
    return g1, g2, g3


@jit
def _jac(K, P, Y, k):
    """Enclosure of the Jacobian of (g1, g2) in (K, phi) over a box."""
    C = ia.cos(P)
    S = ia.sin(P)
    g1, g2, g3 = _g(K, P, Y, k)
    Cc = (k[1, 0], k[1, 1])
    return ia.mul(Cc, S), g2, ia.mul(Cc, C), g3


@pjit
def _prune(boxes, ylo, yhi, k, keep):
    """``keep[i]``: box i may hold a zero of (g1, g2)."""
    Y = (ylo, yhi)
    for i in prange(boxes.shape[0]):
        g1, g2, _ = _g((boxes[i, 0], boxes[i, 1]), (boxes[i, 2], boxes[i, 3]), Y, k)
        keep[i] = ia.sign(g1) == 0 and ia.sign(g2) == 0


#: the kernel every cusp search calls (for the CLI's notice)
CUSP_KERNELS = (_prune,)


@dataclass
class Cusp:
    """One certified cusp: enclosures (lo, hi) of its coordinates, joint and pose."""

    rho1: tuple
    alpha2: tuple
    alpha3: tuple
    x: tuple
    y: tuple
    phi: tuple
    K: tuple
    triple: bool   # f''' proved non-zero: exactly three solutions meet

    def as_dict(self) -> dict:
        """Every joint and pose variable by name as ``[lo, hi]``, and K = l3 cos alpha3."""
        return {"rho1": list(self.rho1), "alpha2": list(self.alpha2),
                "alpha3": list(self.alpha3), "x": list(self.x), "y": list(self.y),
                "phi": list(self.phi), "K": list(self.K), "triple_root": self.triple}


def _fj(Y, k):
    """The system's midpoint values and Jacobian over a box, for :func:`krawczyk`."""
    def fj(X):
        m = midpoint(X)
        g1, g2, _ = _g((m[0], m[0]), (m[1], m[1]), Y, k)
        J = _jac(X[0], X[1], Y, k)
        return [g1, g2], [[J[0], J[1]], [J[2], J[3]]]
    return fj


def _acos_interval(lo, hi):
    """Outward float bounds of acos over [lo, hi] within (-1, 1), via arb."""
    b_lo = flint.arb(hi).acos()   # acos decreases
    b_hi = flint.arb(lo).acos()
    return ia.round_down(float(b_lo.lower())), ia.round_up(float(b_hi.upper()))


def find_cusps(slice_text: str = "alpha2=asin(1/6)", geom=None, *, tol: float = 1e-12,
               prune_width: float = 1e-3, max_boxes: int = 2_000_000) -> dict:
    """All cusp points of a joint slice ``alpha2 = value``, certified.

    Parameters
    ----------
    slice_text : str
        ``"alpha2=..."``; the value is any expression of
        :func:`certify.expressions.parse_value`.
    geom : Geometry, optional
    tol : float
        Width below which each cusp's (K, phi) box is reported.
    prune_width : float
        Boxes narrower than this are left to the Krawczyk test.
    max_boxes : int
        Budget of the branch and prune: past it the search stops and reports
        the hull of the boxes it did not examine.

    Returns
    -------
    dict with ``cusps`` (list of :class:`Cusp` dicts), ``excluded_elsewhere``
    (bool: every zero of the system in the slice is one of ``cusps``),
    ``undecided`` (``{"K", "phi", "boxes", "reason"}``: hulls of clusters where
    the Krawczyk test failed, zeros at ``alpha3 = 0, pi``, or what the budget
    left; ``excluded_elsewhere`` is then False), ``boxes_examined``,
    ``seconds``.
    """
    geom = geom or Geometry()
    name, _, expr = (s.strip() for s in slice_text.partition("="))
    if name != "alpha2" or not expr:
        raise InputError("cusps are found in a joint slice alpha2=VALUE, "
                         "e.g. --slice alpha2=asin(1/6)")
    t0 = time.perf_counter()
    alo, ahi = slice_enclosure(expr, angle=True, pad=False)
    A2 = ia.sin((alo, ahi))
    Y = ia.scale(geom.l2, A2)
    b, l3 = geom.b, geom.l3
    e = geom.enclosed
    k = np.array([e.a, e.c, e.a2, e.c2, e.c2_a2])
    # the domain, widened by one ulp so that its closure holds phi = +-pi, K = +-l3
    boxes = np.array([[ia.round_down(-l3), ia.round_up(l3),
                       ia.round_down(-math.pi), ia.round_up(math.pi)]])
    small = []
    examined = 0
    failed = []
    while boxes.shape[0]:
        if examined + boxes.shape[0] > max_boxes:
            # the budget: what is left is reported, not searched (a slice holding a
            # curve of degenerate points never ends otherwise)
            failed.append({"K": [float(boxes[:, 0].min()), float(boxes[:, 1].max())],
                           "phi": [float(boxes[:, 2].min()), float(boxes[:, 3].max())],
                           "boxes": int(boxes.shape[0]), "reason": "box budget"})
            break
        examined += boxes.shape[0]
        keep = np.empty(boxes.shape[0], dtype=np.bool_)
        _prune(boxes, Y[0], Y[1], k, keep)
        boxes = boxes[keep]
        wk = boxes[:, 1] - boxes[:, 0]
        wp = boxes[:, 3] - boxes[:, 2]
        done = np.maximum(wk, wp) < prune_width
        small.append(boxes[done])
        boxes = boxes[~done]
        # bisect along the wider side
        alongk = wk[~done] >= wp[~done]
        mk = 0.5 * (boxes[:, 0] + boxes[:, 1])
        mp = 0.5 * (boxes[:, 2] + boxes[:, 3])
        left = boxes.copy()
        right = boxes.copy()
        left[alongk, 1] = mk[alongk]
        right[alongk, 0] = mk[alongk]
        left[~alongk, 3] = mp[~alongk]
        right[~alongk, 2] = mp[~alongk]
        boxes = np.concatenate([left, right])
    small = np.concatenate(small) if small else np.empty((0, 4))
    roots, excluded = [], not failed
    for cl in touching_clusters(small):
        hull = (cl[:, 0].min(), cl[:, 1].max(), cl[:, 2].min(), cl[:, 3].max())
        pad_k = 0.5 * (hull[1] - hull[0]) + 1e-9
        pad_p = 0.5 * (hull[3] - hull[2]) + 1e-9
        X = ((hull[0] - pad_k, hull[1] + pad_k), (hull[2] - pad_p, hull[3] + pad_p))
        ok, box = krawczyk(_fj(Y, k), X, tol)
        if not ok:
            excluded = False
            failed.append({"K": [hull[0], hull[1]], "phi": [hull[2], hull[3]],
                           "boxes": int(cl.shape[0]), "reason": "no Krawczyk proof"})
            continue
        roots.append((X, box))
    # the same zero found from two clusters: merge (each X holds one zero only)
    unique = []
    for X, box in roots:
        same = [u for u in unique if all(u[0][i][0] <= box[i][0] and box[i][1] <= u[0][i][1]
                                         for i in range(2))]
        if not same:
            unique.append((X, box))
    cusps = []
    for X, (Kb, Pb) in unique:
        if Kb[1] < -l3 or Kb[0] > l3:
            continue   # alpha3 would not be real
        _, _, g3 = _g(Kb, Pb, Y, k)
        C, S = ia.cos(Pb), ia.sin(Pb)
        r = ia.sqrt(ia.add(ia.sqr(ia.sub(Kb, ia.mul(e.c, C))), ia.sqr(ia.sub(Y, ia.mul(e.a, S)))))
        q = ia.div(Kb, (l3, l3))
        if not (q[0] > -1.0 and q[1] < 1.0):
            excluded = False   # a zero at alpha3 = 0 or pi: not isolated in the slice
            failed.append({"K": list(Kb), "phi": list(Pb), "boxes": 0,
                           "reason": "a zero at alpha3 = 0 or pi"})
            continue
        lo3, hi3 = _acos_interval(q[0], q[1])
        # the pose where the three solutions meet (eq. 10): x = l3 cos alpha3 - b cos phi
        X = ia.sub(Kb, ia.scale(b, C))
        for sgn in (1, -1):
            a3 = (lo3, hi3) if sgn > 0 else (-hi3, -lo3)
            cusps.append(Cusp(rho1=r, alpha2=(alo, ahi), alpha3=a3, x=X, y=Y, phi=Pb, K=Kb,
                              triple=ia.sign(g3) != 0))
    cusps.sort(key=lambda u: (u.alpha3[0], u.rho1[0]))
    return {"slice": slice_text, "geometry": geom.as_dict(),
            "cusps": [u.as_dict() for u in cusps], "excluded_elsewhere": excluded,
            "boxes_examined": int(examined), "clusters": len(roots),
            "undecided": failed,
            "seconds": time.perf_counter() - t0}

"""What both provers of a map share: a leaf's closed box, its sample points, the
statuses and the refutation table.

:mod:`certify.maps` (the RPR-2PRR's prover and the driver
:func:`certify.maps.certify_map`) and :mod:`certify.generic_maps` (any
mechanism's prover) both build on this module; it imports neither.
"""
from __future__ import annotations

import numpy as np

from . import intervals as ia
from .jit import jit

CERTIFIED, UNDECIDED, CONTRADICTED, STRADDLE = 1, 0, -1, 2
STATUS_NAMES = {CERTIFIED: "certified", UNDECIDED: "undecided",
                CONTRADICTED: "contradicted", STRADDLE: "straddle"}


@jit
def leaf_box(coords, i, level, lo, hi, axes, flo, fhi, per, blo, bhi):
    """Closed box of leaf ``i``: the fast map's floats; ends at the domain's
    edge on an axis with ``per[d]`` widened by one ulp (:mod:`certify.maps`, rigour at the edges). The one
    leaf box of both provers (:mod:`certify.maps`, :mod:`certify.generic_maps`)."""
    for j in range(3):
        blo[j] = flo[j]
        bhi[j] = fhi[j]
    for d in range(axes.shape[0]):
        w = (hi[d] - lo[d]) / (2.0 ** level)
        k = coords[i, d]
        a = lo[d] + k * w
        b = lo[d] + (k + 1) * w
        if per[d]:
            if a == lo[d]:
                a = ia.round_down(a)
            if b == hi[d]:
                b = ia.round_up(b)
        blo[axes[d]] = a
        bhi[axes[d]] = b


@jit
def thin_point(p, axes, blo, bhi, mid, plo, phi):
    """Point ``p`` of a leaf for the straddle tests, as the thin box
    ``[plo, phi]``: ``p = 0`` its centre ``mid``, ``p = 1 + c`` its corner ``c``
    (bit d: upper end of axis d); a coordinate off the axes keeps the leaf's
    enclosure (a slice value)."""
    n = axes.shape[0]
    corner = (p - 1) if p > 0 else 2 ** n
    for j in range(3):
        plo[j] = blo[j]
        phi[j] = bhi[j]
    for d in range(n):
        ax = axes[d]
        if corner == 2 ** n:
            v = mid[ax]
        elif (corner >> d) & 1:
            v = bhi[ax]
        else:
            v = blo[ax]
        plo[ax] = v
        phi[ax] = v


def refuted(checks, has):
    """(mask, reasons) of the labelled leaves (``has``) that a check refutes:
    ``checks`` lists ``(why, mask)``; each leaf is given the first check that
    refutes it, the reasons sorted by leaf."""
    bad = np.zeros(has.shape[0], dtype=bool)
    reasons = []
    for why, mask in checks:
        mask = mask & has & ~bad
        reasons += [(int(i), why) for i in np.flatnonzero(mask)]
        bad |= mask
    return bad, sorted(reasons)


def leaf_problem(level, coords, ndim, depth, min_depth) -> str | None:
    """What is wrong with a map's leaves, or None: each leaf's level lies in
    ``[min_depth, depth]`` and its integer coordinates in ``[0, 2**level)`` on
    each of the ``ndim`` axes (a leaf outside the region would be proved on a
    box that is not the region's)."""
    level = np.asarray(level)
    coords = np.asarray(coords)
    if coords.ndim != 2 or coords.shape[1] != ndim or level.shape != (coords.shape[0],):
        return "leaf arrays are inconsistent"
    if not 0 <= min_depth <= depth <= 62:
        return f"depths min {min_depth}, max {depth} are not 0 <= min <= max <= 62"
    lev = level.astype(np.int64)
    bad = np.flatnonzero((lev < min_depth) | (lev > depth))
    if bad.size:
        return (f"leaf {int(bad[0])} has level {int(lev[bad[0]])} outside "
                f"[{min_depth}, {depth}]")
    c = coords.astype(np.int64)
    size = (np.int64(1) << lev)[:, None]
    bad = np.flatnonzero(((c < 0) | (c >= size)).any(axis=1))
    if bad.size:
        i = int(bad[0])
        return (f"leaf {i} at level {int(lev[i])} has coordinates {c[i].tolist()} outside "
                f"[0, {1 << int(lev[i])}) (outside the region)")
    return None

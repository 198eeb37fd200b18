"""Bounds proved from a map's certificate: a label set's measure, the W-aspects.

The claims of :mod:`certify.claims` about maps (``region_measure``,
``w_aspects``) read a map (:class:`octree.maps.Map`, or anything with its
attributes: ``region``, ``level``, ``coords``, ``label``, ``measures()``,
``geom.decode``) and its :class:`certify.maps.Certificate`. A bound uses
what the certificate proves and nothing else; the fast map's labels enter
only on CERTIFIED leaves, where the certificate proved them.

What a leaf proves
------------------
* A CERTIFIED leaf: every point of its closed box carries the map's label of
  the leaf (:mod:`certify.maps`; the one exception, the RPR-2PRR's sign of
  ``sin alpha3`` on a face on ``alpha3 = 0``, is a set of measure zero where
  the working mode is not defined, and no workspace matter).
* A workspace leaf of any status: the certificate's proved signs (``signs``;
  the same two first columns for both provers, :class:`certify.maps.PaperProver`
  and :class:`certify.generic_maps.MechanismProver`): column 0 is 1 where the
  whole closed box is proved reachable in the map's working mode, -1 where
  it is proved unreachable; column 1, where column 0 is 1, the sign of det A
  proved on the box (0: not proved). So such a leaf proves the part
  ``{reachable: True, sp_sign: s}`` of its label, or the whole label
  ``{reachable: False}``, even where its DKP count is not proved (a leaf
  across S_C, or in a region whose count the certifier cannot prove).

Measures (:func:`measure_enclosure`)
------------------------------------
The set of the points carrying a label (a table of fields such as
``{sp_sign: 1, dkp: 4}``: every point whose label has these fields, in all
the regions of that label, not one connected region) is enclosed by
``lower`` = the measure of the leaves proved to lie in it and ``upper`` =
the measure of the domain minus that of the leaves proved to lie outside it.
A leaf neither proved in nor out (a boundary leaf, an undecided one) counts in
``upper`` only: a small piece of the set may hide in it. Measures are those
of :meth:`octree.maps.Map.measures` (the map's coordinates, angles in
radians: the numbers of ``udom map``), sums of dyadic fractions of the
domain box. Two roundings are left: the leaf boxes the proofs hold on are the
floats of these dyadic boxes (one rounding at each end), and the angle domain
``[-pi_f, pi_f]`` (the float ``pi_f < pi``) misses a strip of width
``2 (pi - pi_f) < 2.5e-16``, whose labels are not proved. Both are covered by
widening the enclosure outwards by :data:`MARGIN` of the domain's measure,
orders of magnitude above them.

W-aspects (:func:`w_aspect_bound`)
----------------------------------
A W-aspect of sign ``s`` (in the map's working mode) is a connected component
of ``S_s``: the reachable poses with ``sign det A = s``. A leaf proved
``{reachable: True, sp_sign: s}`` holds points of ``S_s``, hence of some
aspect. Let ``U_s`` be the leaves NOT proved outside ``S_s`` (not proved
unreachable, not proved of sign ``-s``); a leaf at a periodic end is taken on
its box widened by one ulp (the certificate's seam proofs,
``prover.seam``), which covers the strip ``(pi_f, pi]`` the domain misses.
``S_s`` lies in the union of the ``U_s`` boxes, and the union of the boxes
of one connected component of their intersection graph (closed boxes that
share a point, a corner included; across the periodic cut, boxes whose other
coordinates meet) is closed and disjoint from the others': a connected
aspect lies in one component. So the components of ``U_s`` that hold a leaf
proved of sign ``s`` hold pairwise different aspects, and their number,
summed over the two signs, is a proved lower bound of the W-aspects: two
pieces of one sign count twice only when every way between them is closed
by leaves proved of the other sign or unreachable. No upper bound is proved:
a tiny aspect may hide in one undecided leaf, and two pieces not proved
apart may still be two aspects. The intersection graph is taken on the
finest grid of the map (:data:`RASTER_CELLS` cells at most; above that only
the signs present are counted, a weaker bound).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from .leaves import CERTIFIED
from .spaces import WORKSPACE

#: the enclosure of a measure is widened outwards by this fraction of the
#: domain's measure (module notes: float leaf boxes, the angle strip)
MARGIN = 1e-9
#: the finest grid on which the W-aspect pieces are told apart holds at most
#: this many cells (a 2D map to depth 11, a 3D map to depth 7)
RASTER_CELLS = 1 << 23


def matches(proved: dict, full: bool, label: dict) -> tuple[bool, bool]:
    """``(all, none)``: does every point carrying the fields ``proved`` carry
    ``label`` (``all``), or none of them (``none``)?

    ``proved`` are fields proved on a leaf; ``full``: they are the points'
    whole label (a label without some field of ``label``, such as an
    unreachable pose and ``sp_sign``, does not carry it).
    """
    every, no = True, False
    for name, want in label.items():
        if name in proved:
            same = list(proved[name]) == list(want) if isinstance(want, (list, tuple)) \
                else proved[name] == want
            every = every and same
            no = no or not same
        else:
            every = False
            no = no or full
    return every, no


def key_proofs(space: int, signs) -> tuple:
    """``(kind, key)`` per leaf from proved signs (module notes): ``kind`` 1 for
    a workspace leaf proved reachable with a proved sign of det A (``key``
    that sign), 3 for one proved unreachable, 0 otherwise (and everywhere in
    the joint space)."""
    s = np.asarray(signs)
    kind = np.zeros(s.shape[0], dtype=np.int8)
    key = np.zeros(s.shape[0], dtype=np.int8)
    if space == WORKSPACE:
        reach = (s[:, 0] == 1) & (s[:, 1] != 0)
        kind[reach] = 1
        key[reach] = np.sign(s[reach, 1])
        kind[s[:, 0] == -1] = 3
    return kind, key


#: what each kind of :func:`key_proofs` proves: (kind, key, fields, whole label)
KEY_FIELDS = ((1, 1, {"reachable": True, "sp_sign": 1}, False),
              (1, -1, {"reachable": True, "sp_sign": -1}, False),
              (3, 0, {"reachable": False}, True))


@dataclass
class Enclosure:
    """A proved enclosure ``[lower, upper]`` of a label set's measure."""

    lower: float
    upper: float
    domain: float            # the map's domain measure
    proved_in: float         # leaves proved to lie in the set
    proved_out: float        # leaves proved to lie outside it
    fast: float              # the fast map's own measure of the label (not proved)
    margin: float

    def as_dict(self) -> dict:
        return {"lower": self.lower, "upper": self.upper, "domain": self.domain,
                "proved_in": self.proved_in, "proved_out": self.proved_out,
                "not_decided": self.domain - self.proved_in - self.proved_out,
                "margin": self.margin, "fast_map_measure_not_proved": self.fast}


def measure_enclosure(m, cert, label: dict) -> Enclosure:
    """The measure of the points of ``m``'s domain whose label has the fields
    ``label`` (``{name: value}`` as :meth:`decode` gives them), enclosed from
    the certificate (module notes)."""
    space = m.region.space
    decode = m.geom.decode
    meas = m.measures()
    total = float(np.prod(np.asarray(m.region.hi, float) - np.asarray(m.region.lo, float)))
    lab = np.asarray(m.label, dtype=np.int64)
    inside = np.zeros(lab.size, dtype=bool)
    outside = np.zeros(lab.size, dtype=bool)
    certified = cert.status == CERTIFIED
    for code in np.unique(lab[certified]):
        a, b = matches(decode(space, int(code)), True, label)
        at = certified & (lab == code)
        inside |= at & a
        outside |= at & b
    kind, key = key_proofs(space, cert.signs)
    for k, s, proved, full in KEY_FIELDS:
        at = (kind == k) & (key == s)
        a, b = matches(proved, full, label)
        inside |= at & a
        outside |= at & b
    if (inside & outside).any():
        raise AssertionError("a leaf proved both in and out of a label set")
    fast = 0.0
    for code in np.unique(lab[lab >= 0]):
        if matches(decode(space, int(code)), True, label)[0]:
            fast += float(meas[lab == code].sum())
    p_in, p_out = float(meas[inside].sum()), float(meas[outside].sum())
    margin = MARGIN * total
    return Enclosure(lower=max(0.0, p_in - margin), upper=total - p_out + margin,
                     domain=total, proved_in=p_in, proved_out=p_out, fast=fast,
                     margin=margin)


@dataclass
class AspectBound:
    """A proved lower bound of the W-aspects of a workspace map (one working mode)."""

    lower: int
    by_sign: dict                   # sign of det A -> pieces proved apart
    method: str
    signs_present: int              # signs of det A with a leaf proved of that sign
    notes: list = field(default_factory=list)

    def as_dict(self) -> dict:
        return {"proved_at_least": self.lower,
                "by_sign": {str(k): v for k, v in self.by_sign.items()},
                "method": self.method, "signs_present": self.signs_present,
                "notes": list(self.notes)}


def _raster(m, depth: int) -> np.ndarray:
    """The leaf holding each cell of the finest grid (level ``depth``)."""
    n = m.region.ndim
    N = 1 << depth
    grid = np.full((N,) * n, -1, dtype=np.int32)
    level = np.asarray(m.level, dtype=np.int64)
    coords = np.asarray(m.coords, dtype=np.int64)
    for L in np.unique(level):
        idx = np.flatnonzero(level == L)
        coarse = np.full((1 << int(L),) * n, -1, dtype=np.int32)
        coarse[tuple(coords[idx].T)] = idx
        up = coarse
        for ax in range(n):
            up = np.repeat(up, 1 << (depth - int(L)), axis=ax)
        np.copyto(grid, up, where=up >= 0)
    return grid


def _pieces_apart(m, grid, in_u, seed) -> int:
    """Components of the cells of ``in_u`` leaves (a cell meets the 3^n - 1
    around it, the periodic axes glued with the other coordinates within one
    cell) that hold a cell of a ``seed`` leaf."""
    n = m.region.ndim
    mask = in_u[grid]
    lab, k = ndimage.label(mask, structure=np.ones((3,) * n, dtype=bool))
    if k == 0:
        return 0
    src, dst = [], []
    N = grid.shape[0]
    periodic = list(m.region.periodic)
    for d in range(n):
        if not periodic[d]:
            continue
        a = lab.take(0, axis=d)
        b = lab.take(N - 1, axis=d)
        others = [e for e in range(n) if e != d]
        for off in np.ndindex(*(3,) * (n - 1)):
            sh = b
            for ax, o in enumerate(off):
                o -= 1
                if o == 0:
                    continue
                if periodic[others[ax]]:
                    sh = np.roll(sh, o, axis=ax)
                else:
                    moved = np.zeros_like(sh)
                    src_sl = [slice(None)] * sh.ndim
                    dst_sl = [slice(None)] * sh.ndim
                    if o > 0:
                        src_sl[ax], dst_sl[ax] = slice(0, -o), slice(o, None)
                    else:
                        src_sl[ax], dst_sl[ax] = slice(-o, None), slice(0, o)
                    moved[tuple(dst_sl)] = sh[tuple(src_sl)]
                    sh = moved
            both = (a > 0) & (sh > 0)
            src.append(a[both].ravel())
            dst.append(sh[both].ravel())
    if src:
        s = np.concatenate(src)
        t = np.concatenate(dst)
        g = coo_matrix((np.ones(s.size, dtype=np.int8), (s, t)), shape=(k + 1, k + 1))
        _, root = connected_components(g, directed=False)
    else:
        root = np.arange(k + 1)
    seeds = lab[seed[grid]]
    seeds = seeds[seeds > 0]
    return int(np.unique(root[seeds]).size)


def w_aspect_bound(m, cert, wide=None) -> AspectBound:
    """A proved lower bound of the W-aspects of a workspace map in its working
    mode (module notes).

    ``wide``: the proved signs with the leaves at a periodic end proved on
    their boxes widened by one ulp (``prover.seam[1]`` after
    :func:`certify.maps.certify_map`); required when an axis is periodic.
    """
    if m.region.space != WORKSPACE:
        raise ValueError("W-aspects are regions of the workspace")
    kind, key = key_proofs(WORKSPACE, cert.signs)
    seeds = {s: (kind == 1) & (key == s) for s in (1, -1)}
    present = sum(bool(v.any()) for v in seeds.values())
    weak = {s: int(v.any()) for s, v in seeds.items()}
    if any(m.region.periodic):
        if wide is None:
            return AspectBound(present, weak, "signs present", present,
                               ["no widened proofs at the periodic ends: the signs only"])
        wkind, wkey = key_proofs(WORKSPACE, wide)
    else:
        wkind, wkey = kind, key
    depth = int(np.max(m.level)) if len(m.level) else 0
    if (1 << depth) ** m.region.ndim > RASTER_CELLS:
        return AspectBound(present, weak, "signs present", present,
                           [f"the finest grid (depth {depth}) is too large to tell pieces "
                            "apart: the signs only"])
    grid = _raster(m, depth)
    if (grid < 0).any():
        raise AssertionError("the leaves do not tile the domain")
    by = {}
    for s in (1, -1):
        out = (wkind == 3) | ((wkind == 1) & (wkey == -s))
        by[s] = _pieces_apart(m, grid, ~out, seeds[s]) if seeds[s].any() else 0
    return AspectBound(sum(by.values()), by, "pieces proved apart", present)

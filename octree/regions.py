"""Connected regions of a map's leaves: label regions, W-aspects, Q-aspects.

Two leaves are adjacent when their boxes share a face of positive measure,
whatever their levels, across periodic axes too (a region crossing
phi = +-pi is one region): the adjacency of :mod:`certify.adjacency` (Morton
keys, no rasterisation to the finest grid), which the certifier uses too.
Components come from its union-find (:func:`certify.adjacency.label_components`)
over the map's face table (:meth:`octree.maps.Map.faces`: 2n int32 a leaf,
searched once and kept, so label regions and aspects of one map share it),
which builds no edge list: region building holds a few words per leaf.

A *label region* is a component of leaves whose label the interval test
proved, joined to the other components of its label that local refinement
proves to touch it (:mod:`octree.joins`); pieces that neither join nor
separate within the budget are listed apart (``unresolved``), never as
regions. Ids are canonical (:func:`canonical_order`: by label code, then
decreasing measure), so a region keeps its id across depths.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from certify.adjacency import component_keys, label_components
from certify.boxes import JOINT, WORKSPACE
from certify.jit import jit
from certify.labels import J_MODE, W_DKP, W_REACH, W_SP, field

from .generic import pipeline
from .joins import label_keys, region_key, w_aspect_key, w_aspect_keys
from .labels import mode_index
from .maps import Map, locate, sampled_label  # noqa: F401 (the regions' API names them)
from .model import MODES


@dataclass
class Component:
    """A connected set of leaves sharing one key."""

    id: int
    key: int
    label: dict
    measure: float
    leaves: int
    point: list
    bbox: list

    def as_dict(self) -> dict:
        return {"id": self.id, "label": self.label, "measure": self.measure,
                "leaves": self.leaves, "point": self.point, "bbox": self.bbox}


class Components(NamedTuple):
    """Connected components of a map's leaves (:func:`components`).

    A named tuple, so ``comp, regions = label_regions(m)`` unpacks as before.

    Attributes
    ----------
    component : (L,) int64 array
        The component (index into ``regions``) of each leaf, -1 for a leaf
        that takes no part.
    regions : list of Component
        By decreasing measure; ``regions[i].id == i``.
    """

    component: np.ndarray
    regions: list


@jit
def _component_stats(comp, level, coords, k, depth):
    """Per component: leaves, measure (fraction of the domain), the leaf of
    its interior point (largest leaf, first in index order) and the bounding
    box in finest-grid cells; one pass, no per-leaf float arrays."""
    L, n = coords.shape
    count = np.zeros(k, dtype=np.int64)
    frac = np.zeros(k, dtype=np.float64)
    best = np.full(k, -1, dtype=np.int64)
    lo = np.full((k, n), np.iinfo(np.int64).max, dtype=np.int64)
    hi = np.full((k, n), -1, dtype=np.int64)
    for i in range(L):
        c = comp[i]
        if c < 0:
            continue
        lv = np.int64(level[i])
        count[c] += 1
        frac[c] += 2.0 ** (-n * lv)         # dyadic: exact in float64 to depth 17 (3D)
        if best[c] < 0 or lv < level[best[c]]:
            best[c] = i
        s = depth - lv
        for d in range(n):
            a = np.int64(coords[i, d]) << s
            b = a + (np.int64(1) << s)
            if a < lo[c, d]:
                lo[c, d] = a
            if b > hi[c, d]:
                hi[c, d] = b
    return count, frac, best, lo, hi


#: measures of one label within this relative difference count as equal in
#: :func:`canonical_order` (they are then ordered by position)
SAME_MEASURE = 0.01


def canonical_order(ckey, measure, bblo) -> np.ndarray:
    """Ids of components: by label code, then decreasing measure, measures
    within :data:`SAME_MEASURE` of each other ordered by the lowest corner of
    their bounding boxes.

    So a region keeps its id across depths: a region's measure changes with
    the depth by about the boundary leaves' measure, which can reorder two
    regions of nearly equal measure (the two dkp = 4 regions of an aspect of
    the paper's 3D workspace differ by 0.03 %), while their positions stay
    apart. Returns ``rank``: ``rank[c]`` is the id of component ``c``.
    """
    k = len(ckey)
    order = []
    for key in sorted(set(int(v) for v in ckey)):
        group = sorted((c for c in range(k) if int(ckey[c]) == key),
                       key=lambda c: -float(measure[c]))
        run = []
        for c in group + [None]:
            if run and (c is None or float(measure[c]) < (1 - SAME_MEASURE) * float(measure[run[-1]])):
                order.extend(sorted(run, key=lambda r: tuple(float(v) for v in bblo[r])))
                run = []
            if c is not None:
                run.append(c)
    rank = np.empty(k, dtype=np.int64)
    rank[np.array(order, dtype=np.int64)] = np.arange(k)
    return rank


@jit
def _renumber(comp, rank):
    """Component numbers replaced by ``rank`` (-1 stays), as int64."""
    out = np.empty(comp.shape[0], dtype=np.int64)
    for i in range(comp.shape[0]):
        out[i] = rank[comp[i]] if comp[i] >= 0 else -1
    return out


def _describe_all(m: Map, comp, k, ckey, describe):
    """(:class:`Component` list in id order, ``rank``: the id of each
    component number) of the ``k`` components of ``comp``."""
    r = m.region
    count, frac, best, blo, bhi = _component_stats(comp, m.level, m.coords, k, m.depth)
    vol = float(np.prod(r.hi - r.lo))
    cell = (r.hi - r.lo) / float(2 ** m.depth)
    rank = canonical_order(ckey, frac, blo)
    out = [None] * k
    for c in range(k):
        b = best[c]
        w = (r.hi - r.lo) / 2.0 ** int(m.level[b])
        centre = r.lo + (m.coords[b] + 0.5) * w
        out[rank[c]] = Component(
            id=int(rank[c]), key=int(ckey[c]), label=describe(int(ckey[c])),
            measure=float(frac[c] * vol), leaves=int(count[c]),
            point=[float(v) for v in centre],
            bbox=[[float(v) for v in r.lo + blo[c] * cell],
                  [float(v) for v in r.lo + bhi[c] * cell]])
    return out, rank


def components(m: Map, key: np.ndarray, describe, periodic=None) -> Components:
    """Connected components of the leaves with equal ``key >= 0``.

    Parameters
    ----------
    m : Map
    key : (L,) int array
        Leaves with ``key < 0`` take no part.
    describe : callable
        ``describe(key) -> dict``, the label reported for a component.
    periodic : sequence of bool, optional
        Which axes are glued (default the region's: phi = +-pi).

    Returns
    -------
    Components
        ``(component, regions)``: the component of each leaf (-1 outside)
        and the components as :class:`Component`, with ids by
        :func:`canonical_order`.
    """
    key = np.asarray(key, dtype=np.int64)
    if periodic is None:                 # the region's gluing: the map's kept table
        raw, k = label_components(m.level, m.coords, key, m.depth, m.region.periodic,
                                  table=m.faces()[1])
    else:
        raw, k = label_components(m.level, m.coords, key, m.depth, periodic)
    ckey = component_keys(key, raw)[0]
    regions, rank = _describe_all(m, raw, k, ckey, describe)
    return Components(_renumber(raw, rank), regions)


def count_sampled(m: Map) -> bool:
    """Whether the map's box test proves the DKP count on no reachable
    workspace leaf while it proves reachability and the sign of det A on some.

    The fast map of a mechanism without an equation of its characteristic
    surfaces and with a large DKP (the 3-RPR) decides the count on a
    workspace box only by the fibre test, which fails on the boxes of a fast
    map. Its label regions then read the count from samples
    (:func:`region_key`) and say so (``Regions.basis``); a map that proves
    the count anywhere (the RPR-2PRR, the five-bar) never reads it from
    samples.
    """
    if m.region.space != WORKSPACE:
        return False
    both = (m.proven & (W_REACH | W_SP)) == (W_REACH | W_SP)
    reach = both & ((m.seen[:, 0] & 1) > 0)
    return bool(reach.any()) and not bool((reach & ((m.proven & W_DKP) > 0)).any())


class Regions(NamedTuple):
    """Label regions of a map (:func:`label_regions`).

    Attributes
    ----------
    component : (L,) int64 array
        The region (index into ``regions``) of each leaf; -1 for a leaf whose
        label is not proved, or that lies in an unresolved piece.
    regions : list of Component
        Ids by :func:`canonical_order`.
    unresolved : list of dict
        Pieces whose join to a region of their label is not settled within
        the budget: ``label``, ``measure``, ``leaves``, ``point``, ``bbox``
        and ``next_to`` (the id of the region it may belong to).
    joins : dict
        ``proved`` (number of joins), ``boxes`` (boxes the local refinement
        classified), ``level`` (its deepest level), ``pieces`` (components of
        proved leaves before the joins) and, for label regions, ``basis``:
        ``"proved"``, or ``"count sampled"`` where the map proves no DKP
        count (:func:`count_sampled`; then ``proved`` is named
        ``joined_by_samples``: the chains' count is read from samples).
    """

    component: np.ndarray
    regions: list
    unresolved: list
    joins: dict


def joined(m: Map, key, describe, child_key, *, levels: int | None = None,
           max_boxes: int | None = None) -> Regions:
    """Components of the leaves with one ``key >= 0``, with proved joins.

    Parameters
    ----------
    m : Map
    key : (L,) int array
        The proved key of each leaf, -1 for a leaf that takes no part.
    describe : callable
        ``describe(key) -> dict``.
    child_key : callable
        ``child_key(boxes, level) -> keys``, the same key from the fast map's
        test on finer boxes (:func:`octree.joins.label_keys`).
    levels, max_boxes : int, optional
        Budget of the local refinement (:data:`octree.joins.JOIN_LEVELS`,
        :func:`octree.joins.budget`); ``levels=0`` joins nothing.

    Returns
    -------
    Regions
    """
    from . import joins as jn

    key = np.asarray(key, dtype=np.int64)
    raw, k = label_components(m.level, m.coords, key, m.depth, m.region.periodic,
                              table=m.faces()[1])
    levels = jn.JOIN_LEVELS if levels is None else levels
    if levels > 0:
        j = jn.prove_joins(m, key, raw, k, child_key, levels=levels,
                           max_boxes=jn.budget(m) if max_boxes is None else max_boxes)
        group, unsettled = j.group, j.unsettled
        info = {"proved": len(j.joins), "boxes": j.boxes, "level": j.level, "pieces": k}
    else:
        group, unsettled = np.arange(k), []
        info = {"proved": 0, "boxes": 0, "level": m.depth, "pieces": k}
    # one number per group, the groups renumbered 0..g-1
    roots, gnum = np.unique(group, return_inverse=True)
    merged = _renumber(raw, gnum.astype(np.int64))
    del raw
    g = roots.size
    gkey = component_keys(key, merged)[0]          # every group has leaves: g keys
    pieces, rank = _describe_all(m, merged, g, gkey, describe)
    # pieces linked by unsettled pairs: the largest of each linked set stays a
    # region, every other is unresolved, next to it (a set of several small
    # pieces must not keep one of them as a region)
    by_id = {int(rank[x]): x for x in range(g)}
    meas = {p.id: p.measure for p in pieces}
    link = list(range(g))

    def top(a):
        while link[a] != a:
            link[a] = link[link[a]]
            a = link[a]
        return a
    for a, b in unsettled:
        ra, rb = top(int(rank[gnum[a]])), top(int(rank[gnum[b]]))
        if ra != rb:
            link[max(ra, rb)] = min(ra, rb)
    sets = {}
    for pid in {int(rank[gnum[a]]) for pair in unsettled for a in pair}:
        sets.setdefault(top(pid), []).append(pid)
    partner = {}
    for members in sets.values():
        big = max(members, key=lambda i: (meas[i], -i))
        for pid in members:
            if pid != big:
                partner[pid] = big
    keep = [p for p in pieces if p.id not in partner]
    # final ids: canonical among the regions kept
    new = canonical_order([p.key for p in keep], [p.measure for p in keep],
                          [p.bbox[0] for p in keep])
    final = np.full(g, -1, dtype=np.int64)
    regions = [None] * len(keep)
    for p, rid in zip(keep, new):
        final[by_id[p.id]] = rid
        regions[rid] = p
    unresolved = []
    for pid in sorted(partner, key=lambda i: -meas[i]):
        row = pieces[pid].as_dict()
        del row["id"]
        row["next_to"] = int(final[by_id[partner[pid]]])
        unresolved.append(row)
    for p, rid in zip(keep, new):
        p.id = int(rid)
    return Regions(_renumber(merged, final), regions, unresolved, info)


def label_regions(m: Map, **budget) -> Regions:
    """Regions of one proved label (basic regions of the workspace, paper II.E),
    with proved joins (module notes).

    Parameters
    ----------
    m : Map
    **budget
        ``levels``, ``max_boxes`` of :func:`joined`.

    Returns
    -------
    Regions

    Examples
    --------
    >>> from octree import build_map
    >>> r = label_regions(build_map("workspace", "y=0.5", depth=8))
    >>> sum(1 for g in r.regions if g.label["reachable"])
    6
    """
    sp = m.region.space
    describe = decoder(m)
    sampled = count_sampled(m)
    out = joined(m, region_key(m.label, m.proven, m.seen, sampled), lambda c: describe(sp, c),
                 label_keys(m, sampled), **budget)
    out.joins["basis"] = "count sampled" if sampled else "proved"
    if sampled:
        # the chains carry a sampled count: joins, not proved ones
        out.joins["joined_by_samples"] = out.joins.pop("proved")
    return out


def decoder(m: Map):
    """``decode(space, code)`` of the map's mechanism (``m.geom.decode``:
    :meth:`certify.geometry.Geometry.decode`, :meth:`octree.design.Design.decode`)."""
    return m.geom.decode


def w_aspects(m: Map, **budget) -> Regions:
    """W-aspects (section II.C): components of the reachable set with one sign
    of det A, with proved joins (:func:`joined`).

    A leaf belongs when reachability and the sign of S_P are proved on it,
    so leaves mixed only in their DKP count (on S_C) still join their aspect.
    """
    if m.region.space != WORKSPACE:
        raise ValueError("W-aspects are regions of the workspace")
    return joined(m, w_aspect_key(m.proven, m.seen[:, 0]),
                  lambda k: {"reachable": True, "sp_sign": 1 if k else -1},
                  w_aspect_keys(m), **budget)


def q_aspects(m: Map, sign: int) -> Components:
    """Q-aspects (section II.C) of one det A sign: per working mode, the joint
    points with at least one DKP solution of that sign.

    The mode is proved on a leaf by intervals; "at least one solution of the
    sign" is read from the labels seen in the leaf (all must agree), since
    it also holds across some curves of the discriminant.
    """
    if m.region.space != JOINT:
        raise ValueError("Q-aspects are regions of the joint space")
    # fields in the int16 of ``seen``: an int64 decoding of every sample made
    # this the peak of region building on 3D joint maps (450 bytes per leaf)
    valid = m.seen >= 0
    cnt = field(JOINT, m.seen, "dkp_pos" if sign > 0 else "dkp_neg")
    has = np.where(valid, cnt > 0, True).all(axis=1) & valid[:, 0]
    del cnt
    mode = mode_index(field(JOINT, m.seen[:, 0], "s2"), field(JOINT, m.seen[:, 0], "s3"))
    ok = ((m.proven & J_MODE) > 0) & has
    key = np.where(ok, mode, -1)

    def describe(k):
        return {"mode": list(MODES[k]), "sp_sign": sign}

    return components(m, key, describe)


def mechanism_summary(m: Map, regions: Regions | None = None) -> dict:
    """What ``udom map --json`` prints for a map of a mechanism (``m.geom`` a
    :class:`octree.design.Design`): its leaves, label regions (``regions``, the
    map's :func:`label_regions` when given), W-aspects (workspace) or Q-aspects
    (joint space)."""
    pipe = pipeline(m.geom.mechanism)
    t0 = time.perf_counter()
    sp = m.region.space
    lr = label_regions(m) if regions is None else regions
    d = pipe.derivation
    out = {"mechanism": pipe.mechanism.name, "space": m.region.space_name,
           "axes": list(m.region.axes), "slice": m.region.slice_text,
           "geometry": pipe.mechanism.geometry_dict(), "depth": m.depth,
           "min_depth": m.min_depth, "leaves": m.n_leaves,
           "boundary_leaves": int(m.boundary.sum()),
           "boundary_measure": float(m.measures()[m.boundary].sum()),
           "seconds": m.seconds, "seconds_map": m.seconds,
           "regions": [r.as_dict() for r in lr.regions],
           "unresolved": lr.unresolved, "joins": lr.joins}
    if sp == WORKSPACE:
        out["mode"] = {"index": m.geom.mode,
                       "signs": list(d.mode_names[m.geom.mode]),
                       "same_in_every_mode": d.mode_independent}
        wa = w_aspects(m)
        out["w_aspects"] = [r.as_dict() for r in wa.regions]
        out["w_aspects_unresolved"] = wa.unresolved
        out["w_aspects_joins"] = wa.joins
    else:
        out["q_aspects"] = []
        seen = np.where(m.seen >= 0, m.seen, 0).astype(np.int64)
        for sign, shift in ((1, 5), (-1, 8)):
            cnt = (seen >> shift) & 7
            has = np.where(m.seen >= 0, cnt > 0, True).all(axis=1) & (m.seen[:, 0] >= 0)
            mode = seen[:, 0] & 0b100000000011
            key = np.where(((m.proven & J_MODE) > 0) & has, mode, -1)
            comps = components(m, key, lambda k, s=sign: {
                "mode": pipe.decode(JOINT, int(k))["mode"], "sp_sign": s})[1]
            out["q_aspects"] += [r.as_dict() for r in comps]
        out["q_aspects"] = numbered(out["q_aspects"])
    out["seconds_regions"] = time.perf_counter() - t0
    return out


def numbered(aspects: list) -> list:
    """Q-aspects of both signs of det A in one list, ids 0, 1, ... through it
    (each sign's components are numbered from 0 on their own: the list read
    0, 1, 0, 1)."""
    return [a | {"id": i} for i, a in enumerate(aspects)]

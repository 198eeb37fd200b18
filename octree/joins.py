"""Proved joins of regions: local refinement between pieces of one label.

A fast map's region is a connected set of leaves whose label the interval
test proved (:func:`octree.regions.components`). Where a region narrows below
the leaf size, next to a cusp projection where S_C touches S_P, or at a neck
of an aspect, leaves that straddle the boundary cut a piece off it: the same
true region then shows as several components of one label, and their number
grows with the depth (10 reachable components of the paper's slice y = 1/2 at
depth 10, 124 at depth 18). Merging small pieces by a measure threshold, as the
"largest ratio" filter of Caro et al. (2014) does, is a guess; here a join is
*proved*:

1. *Connectors.* An unproved leaf is a connector when it lies on a shortest
   path through unproved leaves, :func:`reach` steps at most, between two
   components of one label (:func:`_connectors`: a breadth-first search from
   the components of each label held by two or more; its largest component
   only waits for the others' searches). Nothing else is refined.
2. *Local refinement.* The connectors are split into their 2^n children, which
   the fast map's own box test (:func:`box_test`) classifies and labels; the
   children, with the proved leaves around the connectors (the *rim*), form a
   small leaf set whose components are computed as the map's are
   (:func:`certify.adjacency.label_components`, a partial set's gaps
   separate). A component of it that holds rim leaves of two components is a
   chain of leaves with one proved label between them: **a proved join**
   (closed boxes sharing faces, the label proved constant on each). Children
   that are connectors again are split again, at most ``levels`` levels below
   the map and ``max_boxes`` boxes in all.
3. *Unresolved.* A pair of components of one label that still shares a
   connector when the budget is spent is not settled: the smaller of the two
   goes to the ``unresolved`` list with its measure, never into the regions.
   No separation is proved; two components listed as different regions are
   components of the proved leaves that no connector joins (they may still
   meet at isolated points, such as the tip of two horns at a cusp
   projection, which a chain of boxes cannot cross anyway).

The joins are computed, not stored: the map keeps its leaves and a loaded map
gives the same joins again (the box test is deterministic).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from certify.adjacency import (component_keys, face_table, find_root, label_components,
                               sorted_leaf_keys)
from certify.jit import jit
from certify.labels import W_REACH, W_SP, field
from certify.spaces import WORKSPACE

from .design import Design
from .generic import pipeline
from .subdivision import MAX_DEPTH, children
from .subdivision import box_test as paper_box_test

#: levels of local refinement below a connector (a horn of S_C and S_P
#: narrows quadratically towards its tip, so a piece cut off at the leaf size
#: is joined within a level or two: one on the paper's slice at every depth
#: from 8 to 18, one on its 3D workspace at depths 8 and 9; the budget stops
#: a true point of contact, where the connectors converge on the point and no
#: level joins)
JOIN_LEVELS = 4
#: boxes the local refinement may classify at most (:func:`budget`; the 3D
#: workspace at depth 9 needs 341,344)
JOIN_BOXES = 1_000_000
#: ... and at least
JOIN_BOXES_MIN = 8192
#: steps through unproved leaves within which two components of one label
#: make their leaves connectors (a piece of a horn can lie a few leaves from
#: the rest of it along the horn)
JOIN_HOPS = 8
#: ids an unproved leaf keeps (more are dropped: fewer connectors, never a
#: wrong join)
WIDTH = 6


class Join(NamedTuple):
    """Two components proved to lie in one region.

    Attributes
    ----------
    a, b : int
        The components (numbers of :func:`certify.adjacency.label_components`).
    level : int
        Level of the finest leaf of the local refinement when the chain was
        found.
    """

    a: int
    b: int
    level: int


class Joins(NamedTuple):
    """What :func:`prove_joins` returns.

    Attributes
    ----------
    group : (k,) int64 array
        For each component, the smallest component it is proved joined to
        (itself if none): the components of one region share their group.
    joins : list of Join
    unsettled : list of (int, int)
        Pairs of groups of one label that still share a connector when the
        budget is spent.
    boxes : int
        Boxes classified by the local refinement.
    level : int
        Deepest level it reached (the map's depth if nothing was refined).
    """

    group: np.ndarray
    joins: list
    unsettled: list
    boxes: int
    level: int


def box_test(m):
    """``(classify, label, full)``: the fast map's box test of ``m``'s region
    (:func:`octree.subdivision.box_test`, :meth:`octree.generic.Pipeline.box_test`)."""
    if isinstance(m.geom, Design):
        return pipeline(m.geom.mechanism).box_test(m.region, m.geom.mode)
    return paper_box_test(m.region, m.geom)


@jit
def _encode(table, slot):
    """Table entries in place: the row of an unproved neighbour (>= 0), a proved
    neighbour ``v`` as ``-(v + 2)``, -1 for none."""
    R, F = table.shape
    for r in range(R):
        for f in range(F):
            v = table[r, f]
            if v >= 0:
                table[r, f] = slot[v] if slot[v] >= 0 else -(v + 2)


@jit
def _reverse(adj):
    """CSR (indptr, indices) of the edges between rows in both directions: a
    leaf's table misses its finer neighbours (they find it from their side),
    which only a leaf set with unproved leaves above its finest level has."""
    R, F = adj.shape
    deg = np.zeros(R + 1, dtype=np.int64)
    for r in range(R):
        for f in range(F):
            s = adj[r, f]
            if s >= 0:
                deg[r + 1] += 1
                deg[s + 1] += 1
    indptr = np.cumsum(deg)
    fill = indptr[:-1].copy()
    indices = np.empty(indptr[-1], dtype=np.int64)
    for r in range(R):
        for f in range(F):
            s = adj[r, f]
            if s >= 0:
                indices[fill[r]] = s
                fill[r] += 1
                indices[fill[s]] = r
                fill[s] += 1
    return indptr, indices


@jit
def _trace(r, parent, mark):
    while r >= 0 and not mark[r]:
        mark[r] = True
        r = parent[r]


@jit
def _step(r, s, near, dist, parent, queue, tail, hops, mark, found):
    """Breadth-first step from row ``r`` to row ``s``; returns the new tail."""
    if near[s] < 0:
        if dist[r] < hops:
            near[s] = near[r]
            dist[s] = dist[r] + 1
            parent[s] = r
            queue[tail] = s
            tail += 1
    elif near[s] != near[r] and dist[s] + dist[r] <= hops:
        _trace(r, parent, mark)
        _trace(s, parent, mark)
        found.append((min(near[r], near[s]), max(near[r], near[s])))
    return tail


@jit
def _connectors(adj, indptr, indices, key, cid, keys, passive, hops):
    """Connector marks of the unproved leaves (rows of ``adj``, see
    :func:`_encode`): for each label key, a breadth-first search through
    unproved leaves from the components of that key, each leaf claimed by the
    nearest; where two claims of different components meet within ``hops``
    steps in all, the leaves of both shortest paths are connectors (module
    notes, step 1). The rows' edges are ``adj``'s, or the CSR (indptr,
    indices) when it is not empty. Also returns the pairs of ``cid`` that
    met, as an (M, 2) array.

    ``passive[j]`` (a component of ``keys[j]``, its largest, or -1) claims
    only the leaves next to it and searches no further: every other
    component's search runs on to those leaves, so a path to it is found as
    long as before (``hops`` steps in all), while the search from the largest
    component, which swept the whole boundary layer around it (0.8 of the
    1.1 s of this step on the paper's 3D workspace at depth 9, for one label
    whose 20 other components hold 5 leaves or fewer), is not made."""
    R, F = adj.shape
    csr = indptr.shape[0] > 0
    near = np.full(R, -1, dtype=np.int64)
    dist = np.zeros(R, dtype=np.int32)
    parent = np.full(R, -1, dtype=np.int32)
    mark = np.zeros(R, dtype=np.bool_)
    queue = np.empty(R, dtype=np.int32)
    pairs = np.empty((0, 2), dtype=np.int64)
    found = [(np.int64(0), np.int64(0)) for _ in range(0)]
    for jk in range(keys.shape[0]):
        L = keys[jk]
        head = 0
        tail = 0
        for r in range(R):
            near[r] = -1
            parent[r] = -1
            for f in range(F):
                x = adj[r, f]
                if x > -2:
                    continue
                v = -(x + 2)
                if key[v] == L:
                    if near[r] < 0:
                        near[r] = cid[v]
                        dist[r] = 1
                        if cid[v] != passive[jk]:
                            queue[tail] = r
                            tail += 1
                    elif near[r] != cid[v]:          # touches two: one hop
                        mark[r] = True
                        found.append((min(near[r], cid[v]), max(near[r], cid[v])))
        while head < tail:
            r = queue[head]
            head += 1
            if csr:
                for e in range(indptr[r], indptr[r + 1]):
                    tail = _step(r, indices[e], near, dist, parent, queue, tail, hops, mark,
                                 found)
            else:
                for f in range(F):
                    if adj[r, f] >= 0:
                        tail = _step(r, adj[r, f], near, dist, parent, queue, tail, hops,
                                     mark, found)
    if len(found):
        pairs = np.empty((len(found), 2), dtype=np.int64)
        for i in range(len(found)):
            pairs[i, 0] = found[i][0]
            pairs[i, 1] = found[i][1]
    return mark, pairs


def _connectors_per_key(adj, indptr, indices, key, cid, keys, passive, hops):
    """:func:`_connectors` for each key on its own, the keys on the threads of a
    pool (the kernel releases the GIL), marks joined and pairs in key order.

    Each key's searches mark their own paths in full: with one set of marks
    for all keys, ``_trace`` stopped at a row an earlier key had marked and
    left the rest of a later key's path unmarked (a gap in its connectors:
    a join possibly not proved, never a false one).
    """
    if keys.size <= 1:
        return _connectors(adj, indptr, indices, key, cid, keys, passive, hops)
    from concurrent.futures import ThreadPoolExecutor

    import numba

    def one(j):
        return _connectors(adj, indptr, indices, key, cid, keys[j:j + 1], passive[j:j + 1],
                           hops)
    with ThreadPoolExecutor(max_workers=max(1, numba.get_num_threads())) as pool:
        res = list(pool.map(one, range(keys.size)))
    mark = res[0][0].copy()
    for m, _ in res[1:]:
        mark |= m
    return mark, np.concatenate([p for _, p in res]).astype(np.int64).reshape(-1, 2)


def _marks(level, coords, key, cid, depth, periodic, hops, symmetric, *, index=None,
           faces=None, shared=None):
    """(unproved rows, connector marks, pairs that met) of a leaf set, its
    adjacency from ``faces`` (:meth:`octree.maps.Map.faces`) or searched
    through ``index`` (:func:`certify.adjacency.sorted_leaf_keys`);
    ``shared``: ``(keys, passive)`` of :func:`_shared_keys` if already computed."""
    order = faces[0] if faces is not None else index[1]
    hints = np.flatnonzero(key[order] < 0)       # the unproved leaves in Z-order
    rows = order[hints]
    small = level.shape[0] < 2**31 - 2           # leaf numbers fit in int32
    if faces is not None:
        adj = faces[1][rows]
    else:
        adj = face_table(level, coords, depth, periodic, index, hints)
    del hints
    slot = np.full(level.shape[0], -1, dtype=np.int32 if small else np.int64)
    slot[rows] = np.arange(rows.size)
    _encode(adj, slot)
    del slot
    empty = np.zeros(0, dtype=np.int64)
    indptr, indices = _reverse(adj) if symmetric else (empty, empty)
    keys, passive = _shared_keys(key, cid) if shared is None else shared
    mark, pairs = _connectors_per_key(adj, indptr, indices, key, cid, keys, passive, hops)
    if pairs.shape[0] > 1:                       # a pair meets along many rows
        pairs = np.unique(pairs, axis=0)
    # a connector's unproved neighbours too: a tube around the paths, since
    # the chain of finer leaves need not follow the coarse path
    return rows, adj, _tube(adj, mark), pairs


@jit
def _tube(adj, mark):
    """The marked rows and their unproved neighbours (rows of ``adj``)."""
    tube = mark.copy()
    for r in range(adj.shape[0]):
        if mark[r]:
            for f in range(adj.shape[1]):
                if adj[r, f] >= 0:
                    tube[adj[r, f]] = True
    return tube


def _shared_keys(key, cid):
    """``(keys, passive)``: the keys held by two components or more (only
    their searches can meet: a key of one component marks nothing, so the
    others are not searched) and the largest component of each, by leaves
    (the passive one of :func:`_connectors`)."""
    ckey, size = component_keys(key, np.asarray(cid))
    keys, count = np.unique(ckey[ckey >= 0], return_counts=True)
    keys = keys[count > 1]
    passive = np.array([np.flatnonzero(ckey == k)[np.argmax(size[ckey == k])] for k in keys],
                       dtype=np.int64)
    return keys, passive


@jit
def _join_rim(lc, anchor, kl, group):
    """Joins by a local leaf set: the rim leaves (``anchor >= 0``, the map
    component each is next to) in one local component ``lc`` join their
    components' groups (union-find ``group``, smaller root kept). Returns
    (the group root of each local component, -1 if it holds no rim leaf;
    the (anchor, first anchor of the component) of each union made, in leaf
    order)."""
    first = np.full(kl + 1, -1, dtype=np.int64)
    made = [(np.int64(0), np.int64(0)) for _ in range(0)]
    for leaf in range(anchor.shape[0]):
        if anchor[leaf] < 0:
            continue
        c = lc[leaf]
        a = find_root(group, anchor[leaf])
        if first[c] >= 0:
            b = find_root(group, first[c])
            if a != b:
                group[max(a, b)] = min(a, b)
                made.append((anchor[leaf], first[c]))
        else:
            first[c] = anchor[leaf]
    croot = np.full(kl + 1, -1, dtype=np.int64)
    for c in range(kl + 1):
        if first[c] >= 0:
            croot[c] = find_root(group, first[c])
    return croot, made


def _within(marks, count: int):
    """The first ``count`` marked rows (rows are in Z-order, so the connectors
    kept lie together and a pair's connectors tend to be kept or dropped as
    a whole): what a spent budget still refines."""
    on = np.flatnonzero(marks)
    if on.size <= count:
        return marks
    out = np.zeros_like(marks)
    out[on[:count]] = True
    return out


def reach(depth: int) -> int:
    """Steps a connector may span at a depth: ``max(8, 2**(depth/2) / 4)``.

    A horn between S_P and S_C of width ``c s**2`` at distance ``s`` from its
    tip holds a leaf of side ``h`` from ``s ~ sqrt(h / c)`` on, and isolated
    leaves fit a little nearer the tip: the gap between a piece and the rest
    of its horn is of order ``sqrt(h / c)``, that is ``1 / sqrt(h c)`` leaves,
    which grows as ``2**(depth/2)`` (7 steps were measured at depth 14 on the
    paper's slice, 4 times below this reach). In units of the domain the
    reach shrinks as the depth grows, so two regions of one label at a fixed
    distance are never connectors at a fine enough depth.
    """
    return max(8, int(2.0 ** (depth / 2) / 4))


def budget(m) -> int:
    """Boxes the local refinement of a map may classify: half its leaves,
    within [:data:`JOIN_BOXES_MIN`, :data:`JOIN_BOXES`], so that joining costs
    at most about half the map (a generic mechanism's box test can cost a
    millisecond; the paper's slices need under 4,000 boxes at depth 18). When
    it is spent, the connectors first in Z-order are refined and the rest of
    the pairs stay unresolved."""
    return int(min(JOIN_BOXES, max(JOIN_BOXES_MIN, m.n_leaves // 2)))


def region_key(label, proven, seen, sampled: bool) -> np.ndarray:
    """The key of leaves for label regions: the proved label, -1 for a leaf
    whose label is not proved; with ``sampled`` (:func:`count_sampled`), also
    the label of a leaf whose reachability and det A sign are proved and
    whose samples agree on the rest."""
    key = np.asarray(label).astype(np.int64)
    if not sampled:
        return key
    valid = seen >= 0
    agree = np.where(valid, seen == seen[:, :1], True).all(axis=1)
    both = (np.asarray(proven) & (W_REACH | W_SP)) == (W_REACH | W_SP)
    return np.where(key >= 0, key, np.where(both & agree, seen[:, 0], -1)).astype(np.int64)


def w_aspect_key(proven, centre) -> np.ndarray:
    """The W-aspect key of leaves: 1 (det A > 0) or 0 (det A < 0) where
    reachability and the sign of S_P are proved, else -1."""
    c = np.asarray(centre)                 # the codes' own int16: no int64 copies
    ok = ((np.asarray(proven) & (W_REACH | W_SP)) == (W_REACH | W_SP)) & field(WORKSPACE, c,
                                                                              "reachable")
    return np.where(ok, (field(WORKSPACE, c, "sp_sign") > 0).astype(np.int64), -1)


def label_keys(m, sampled: bool = False):
    """``keys(boxes, level)``: the key of :func:`region_key` of
    boxes (the label code of each box the fast map's test proves uniform, -1
    for the others; with ``sampled``, see there)."""
    classify, label, full = box_test(m)
    k_seen = 2 ** m.region.ndim + 1

    def keys(boxes, level):
        bits = classify(boxes, level)
        lab, seen = label(boxes, level, bits == full, k_seen)
        return region_key(lab, bits, seen, sampled)
    return keys


def w_aspect_keys(m):
    """``keys(boxes, level)``: the W-aspect key of each box
    (:func:`w_aspect_key` of its proven bits and centre label)."""
    classify, label, full = box_test(m)
    k_seen = 2 ** m.region.ndim + 1

    def keys(boxes, level):
        bits = classify(boxes, level)
        _, seen = label(boxes, level, bits == full, k_seen)
        return w_aspect_key(bits, seen[:, 0])
    return keys


def prove_joins(m, key, comp, k, child_key, *, levels: int = JOIN_LEVELS,
                max_boxes: int = JOIN_BOXES, hops: int | None = None) -> Joins:
    """Join components of one label by local refinement (module notes).

    Parameters
    ----------
    m : octree.maps.Map
    key : (L,) int array
        The label of each proved leaf, -1 for the others.
    comp : (L,) int array
        Component of each leaf with ``key >= 0`` (``0 .. k-1``), as
        :func:`certify.adjacency.label_components` gives it.
    k : int
        Number of components.
    child_key : callable
        ``child_key(boxes, level) -> keys`` of boxes (integer coordinates at
        ``level``) from the fast map's own test, such as :func:`label_keys`.
    levels, max_boxes : int
        The budget: levels below the map's depth (capped by the deepest level
        a map may have) and boxes classified.
    hops : int, optional
        Reach of the connectors in steps (default :func:`reach` of the depth).

    Returns
    -------
    Joins
    """

    r = m.region
    n = r.ndim
    periodic = np.asarray(r.periodic, dtype=np.bool_)
    key = np.asarray(key, dtype=np.int64)
    group = np.arange(k, dtype=np.int64)

    def root(a):
        return find_root(group, a)

    hops = reach(m.depth) if hops is None else hops
    joins = []
    shared = _shared_keys(key, comp)
    if shared[0].size == 0:                     # nothing to join (the W-aspects, often)
        return Joins(group, joins, [], 0, m.depth)
    # the map's adjacency, kept on the map (:meth:`octree.maps.Map.faces`)
    rows, table, marks, met = _marks(m.level, m.coords, key, comp, m.depth, periodic, hops,
                                     bool(np.any(m.level[key < 0] < m.depth)), faces=m.faces(),
                                     shared=shared)
    if not marks.any():
        return Joins(group, joins, [], 0, m.depth)
    if m.depth >= MAX_DEPTH[n] or max_boxes < 2 ** n:
        return Joins(group, joins, sorted({tuple(p) for p in met.tolist()}), 0, m.depth)
    all_met = met.tolist()
    cap = max_boxes // 2 ** n
    last = int(marks.sum()) > cap            # the budget is spent by the first split
    marks = _within(marks, cap)
    # the local leaf set: the rim (proved leaves next to a connector, anchored
    # to their component) and the connectors' children
    near = table[marks]
    rim = np.unique(-(near[near <= -2].astype(np.int64) + 2))     # proved neighbours
    anchor_rim = comp[rim].astype(np.int64)
    split = rows[marks]
    lv = m.level[rim].astype(np.int64)
    co = m.coords[rim].astype(np.int64)
    lk = key[rim]
    anchor = anchor_rim
    top = min(m.depth + levels, MAX_DEPTH[n])
    boxes = 0
    deepest = m.depth
    par_lv, par_co = m.level[split].astype(np.int64), m.coords[split].astype(np.int64)
    while True:
        # split the parents into children, labelled by the fast map's test
        new_co = children(par_co)
        new_lv = np.repeat(par_lv + 1, 2 ** n)
        new_key = np.full(new_lv.size, -1, dtype=np.int64)
        for L in np.unique(new_lv):
            at = np.flatnonzero(new_lv == L)
            new_key[at] = child_key(new_co[at], int(L))
        boxes += new_lv.size
        deepest = max(deepest, int(new_lv.max()))
        lv = np.concatenate([lv, new_lv])
        co = np.concatenate([co, new_co])
        lk = np.concatenate([lk, new_key])
        anchor = np.concatenate([anchor, np.full(new_lv.size, -1, dtype=np.int64)])
        idx = sorted_leaf_keys(lv, co, deepest)
        lc, kl = label_components(lv, co, lk, deepest, periodic, idx)
        # a local component holding rim leaves of two groups joins them
        croot, made = _join_rim(lc, anchor, kl, group)
        joins += [Join(int(a), int(b), deepest) for a, b in made]
        cid = np.where(lk >= 0, croot[np.where(lk >= 0, lc, kl)], -1)
        # a piece of children that holds no rim leaf is passable, as unproved
        # leaves are: a chain may run through it; it is never split
        det_key = np.where(cid >= 0, lk, -1)
        # the reach in steps of the map's own depth: in units of the domain it
        # halves with each level, so the connectors close in on a point of
        # contact instead of spreading along the boundary
        rows_l, table_l, marks_l, met = _marks(lv, co, det_key, cid, deepest, periodic, hops,
                                               True, index=idx)
        all_met += met.tolist()
        todo = marks_l & (lv[rows_l] < top) & (lk[rows_l] < 0)
        room = (max_boxes - boxes) // 2 ** n
        if not todo.any() or room <= 0 or last:
            # every pair that met at any level or on the map (a pair can drop out
            # of the search further down, or be left out by the budget) and is
            # still apart
            pairs = met.tolist() + all_met
            unsettled = sorted({(min(root(a), root(b)), max(root(a), root(b)))
                                for a, b in pairs if root(a) != root(b)})
            break
        last = int(todo.sum()) > room
        todo = _within(todo, room)
        # the split parents leave the set; their children join it
        keep = np.ones(lv.size, dtype=bool)
        keep[rows_l[todo]] = False
        par_lv, par_co = lv[rows_l[todo]], co[rows_l[todo]]
        lv, co, lk, anchor = lv[keep], co[keep], lk[keep], anchor[keep]
    for a in range(k):
        group[a] = root(a)
    return Joins(group, joins, unsettled, boxes, deepest)

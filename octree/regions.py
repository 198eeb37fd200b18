"""Connected regions of a map's leaves: label regions, W-aspects, Q-aspects.

Two leaves are adjacent when their boxes share a face of positive measure,
whatever their levels, across periodic axes too (a region crossing
phi = +-pi is one region): :func:`certify.adjacency.leaf_graph`, the graph the
certifier uses too, from Morton keys in ``O(L log L)`` for L leaves, with no
rasterisation to the finest grid; components come from
:func:`scipy.sparse.csgraph.connected_components`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from certify.adjacency import leaf_graph, morton_keys
from certify.boxes import JOINT, WORKSPACE
from certify.labels import J_MODE, W_REACH, W_SP, decode, fields

from .labels import mode_index
from .maps import Map
from .model import MODES


def locate(m: Map, P) -> np.ndarray:
    """Index of the leaf holding each point (N, 3) of full coordinates, -1 outside.

    Uses the same Morton keys as :func:`leaf_graph`: the holding leaf is the
    one with the largest leaf key not above the point's finest-cell key.
    Angles on periodic axes are wrapped into the domain first.
    """
    r = m.region
    P = np.atleast_2d(np.asarray(P, dtype=np.float64))
    V = P[:, r.axis_index].copy()
    top = np.int64(1) << m.depth
    for d in range(r.ndim):
        if r.periodic[d]:
            span = r.hi[d] - r.lo[d]
            V[:, d] = r.lo[d] + np.mod(V[:, d] - r.lo[d], span)
    u = (V - r.lo) / (r.hi - r.lo)
    inside = np.all((u >= 0) & (u <= 1), axis=1) & np.all(np.isfinite(u), axis=1)
    cells = np.clip(np.floor(np.nan_to_num(u) * top).astype(np.int64), 0, top - 1)
    shift = (m.depth - m.level.astype(np.int64))
    keys = morton_keys(m.coords << shift[:, None], m.depth)
    order = np.argsort(keys, kind="stable")
    pos = np.searchsorted(keys[order], morton_keys(cells, m.depth), side="right") - 1
    return np.where(inside & (pos >= 0), order[np.maximum(pos, 0)], -1)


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


def components(m: Map, key: np.ndarray, describe, graph=None) -> Components:
    """Connected components of the leaves with equal ``key >= 0``.

    Parameters
    ----------
    m : Map
    key : (L,) int array
        Leaves with ``key < 0`` take no part.
    describe : callable
        ``describe(key) -> dict``, the label reported for a component.
    graph : optional
        A cached :func:`leaf_graph`.

    Returns
    -------
    Components
        ``(component, regions)``: the component of each leaf (-1 outside)
        and the components as :class:`Component`, by decreasing measure.
    """
    src, nb = graph if graph is not None else leaf_graph(m)
    key = np.asarray(key, dtype=np.int64)
    same = (key[src] >= 0) & (key[src] == key[nb])
    L = m.n_leaves
    adj = coo_matrix((np.ones(int(same.sum()), dtype=np.int8), (src[same], nb[same])),
                     shape=(L, L))
    _, raw = connected_components(adj, directed=False)
    raw = np.where(key >= 0, raw, -1)
    inside = raw >= 0
    uniq, comp_in = np.unique(raw[inside], return_inverse=True)
    meas = m.measures()
    lo, hi = m.box_bounds()
    k = len(uniq)
    total = np.bincount(comp_in, weights=meas[inside], minlength=k)
    count = np.bincount(comp_in, minlength=k)
    rank = np.argsort(-total, kind="stable")
    new_id = np.empty(k, dtype=np.int64)
    new_id[rank] = np.arange(k)
    comp = np.full(L, -1, dtype=np.int64)
    comp[inside] = new_id[comp_in]
    idx = np.flatnonzero(inside)
    # leaves sorted by component, largest leaf first: the first of each run is
    # the component's interior point (centre of its largest leaf), and the
    # runs give the bounding boxes in one reduceat, O(L log L) for any number
    # of components (a loop over components would be O(k L))
    order = idx[np.lexsort((-meas[idx], comp[idx]))]
    first = np.flatnonzero(np.r_[True, np.diff(comp[order]) != 0]) if k else \
        np.zeros(0, dtype=np.int64)
    best = order[first]                     # component r = comp[best[r]] = r
    bb_lo = np.minimum.reduceat(lo[order], first, axis=0) if k else lo[:0]
    bb_hi = np.maximum.reduceat(hi[order], first, axis=0) if k else hi[:0]
    regions = []
    for r in range(k):
        b = best[r]
        regions.append(Component(
            id=r, key=int(key[b]), label=describe(int(key[b])),
            measure=float(total[rank[r]]), leaves=int(count[rank[r]]),
            point=[float(v) for v in 0.5 * (lo[b] + hi[b])],
            bbox=[[float(v) for v in bb_lo[r]], [float(v) for v in bb_hi[r]]]))
    return Components(comp, regions)


def sampled_label(m: Map) -> np.ndarray:
    """The label of each leaf for region building.

    A uniform leaf keeps its proved label. A boundary leaf whose sampled
    labels (centre and corners) all agree takes that label: the zero set of a
    discriminant also has curves along which the label does not change (two
    complex root pairs meeting in the joint space, where dkp stays 0), and
    the interval test can never accept boxes on them; without this rule such
    curves would cut one region into several. Leaves with mixed samples stay
    out (-1).
    """
    seen = m.seen
    valid = seen >= 0
    agree = np.where(valid, seen == seen[:, :1], True).all(axis=1)
    return np.where(m.label >= 0, m.label, np.where(agree, seen[:, 0], -1)).astype(np.int64)


def label_regions(m: Map, graph=None) -> Components:
    """Components of leaves with one label (see :func:`sampled_label`).

    Returns
    -------
    Components
        ``(component, regions)``, see :func:`components`.
    """
    sp = m.region.space
    return components(m, sampled_label(m), lambda c: decode(sp, c), graph)


def w_aspects(m: Map, graph=None) -> Components:
    """W-aspects (section II.C): components of the reachable set with one sign of det A.

    A leaf belongs when reachability and the sign of S_P are proved on it,
    so leaves mixed only in their DKP count (on S_C) still join their aspect.
    """
    if m.region.space != WORKSPACE:
        raise ValueError("W-aspects are regions of the workspace")
    f = fields(WORKSPACE, m.seen[:, 0])
    ok = ((m.proven & (W_REACH | W_SP)) == (W_REACH | W_SP)) & f["reachable"]
    key = np.where(ok, (f["sp_sign"] > 0).astype(np.int64), -1)
    return components(m, key, lambda k: {"reachable": True, "sp_sign": 1 if k else -1},
                      graph)


def q_aspects(m: Map, sign: int, graph=None) -> Components:
    """Q-aspects (section II.C) of one det A sign: per working mode, the joint
    points with at least one DKP solution of that sign.

    The mode is proved on a leaf by intervals; "at least one solution of the
    sign" is read from the labels seen in the leaf (all must agree), since
    it also holds across some curves of the discriminant.
    """
    if m.region.space != JOINT:
        raise ValueError("Q-aspects are regions of the joint space")
    f = fields(JOINT, np.where(m.seen >= 0, m.seen, 0))
    cnt = f["dkp_pos"] if sign > 0 else f["dkp_neg"]
    has = np.where(m.seen >= 0, cnt > 0, True).all(axis=1) & (m.seen[:, 0] >= 0)
    mode = mode_index(f["s2"][:, 0], f["s3"][:, 0])
    ok = ((m.proven & J_MODE) > 0) & has
    key = np.where(ok, mode, -1)

    def describe(k):
        return {"mode": list(MODES[k]), "sp_sign": sign}

    return components(m, key, describe, graph)

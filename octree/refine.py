"""Refinement of a certified map, and certified components per region (``--refine``).

:func:`refine` splits the leaves that the certifier (:func:`certify.maps.certify_map`)
leaves undecided, and the boundary leaves, into their 2^n children, labels
them as the fast map does (:mod:`octree.subdivision` for the RPR-2PRR,
:mod:`octree.generic` for any mechanism) and certifies the result;
:func:`region_report` counts the certified components inside each region of
the fast map.

Which leaves stay open is decided by the certifier's own leaf proofs
(:func:`certify.maps.prover_for`), computed once per leaf and handed to the
final certificate. A boundary leaf of the fast map whose proofs show every
field constant (the certifier's tests are stronger than the fast map's:
:mod:`certify.generic_maps` proves on sub-boxes) takes the label of its
centre before any split; the certificate then proves or refutes it.
"""
from __future__ import annotations

import time
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from certify.errors import InputError
from certify.maps import CERTIFIED, certify_map, prover_for

from .joins import box_test
from .regions import decoder, components, label_regions
from .subdivision import (CHUNK, MAX_DEPTH, Steps, estimated_boxes, available_memory,
                          check_depth, children, progress)


def _labeller(m):
    """``label(boxes, level, uniform, k_seen) -> (label, seen)`` as the fast map
    labels its leaves (the ``label`` of :func:`octree.joins.box_test`)."""
    return box_test(m)[1]


def _split(m, targets, prover=None, label=None):
    """Children (level, coords, label, proven, seen, proofs) of the leaves ``targets``."""
    r = m.region
    prover = prover_for(m) if prover is None else prover
    label = _labeller(m) if label is None else label
    lev = np.repeat(m.level[targets].astype(np.int64) + 1, 2 ** r.ndim)
    coords = children(m.coords[targets])
    signs = prover.signs(lev, coords)
    uni = prover.uniform(signs)
    lab = np.empty(lev.size, dtype=np.int16)
    seen = np.empty((lev.size, m.seen.shape[1]), dtype=np.int16)
    for L in np.unique(lev):
        at = np.flatnonzero(lev == L)
        lab[at], seen[at] = label(coords[at], int(L), uni[at], seen.shape[1])
    return lev.astype(np.int8), coords, lab, prover.proven_bits(signs), seen, signs


class Refined(NamedTuple):
    """What :func:`refine` returns; a named tuple, so ``out, cert, origin =
    refine(m)`` unpacks as before.

    Attributes
    ----------
    map : octree.maps.Map
        The refined map, ``status`` set from the certificate.
    certificate : certify.maps.Certificate
        Its certificate.
    origin : (L,) int64 array
        For each leaf of ``map``, the index of the leaf of the input map it
        lies in.
    """

    map: object
    certificate: object
    origin: np.ndarray


#: bytes a leaf of a refined map holds at the peak of ``certify --refine``:
#: the map's arrays, the signs, the certificate and its adjacency graph (an
#: edge list). Measured (peak resident set over leaves made): 535 for the paper's
#: 3D workspace refined from depth 7 by 2 levels (3.49 GB, 6.52 M leaves), 493 by
#: 3 levels (12.5 GB, 25.3 M), 509 for its joint space by 3 (11.3 GB, 22.2 M)
REFINE_BYTES_PER_LEAF = 640


def projected_leaves(m, levels: int) -> int:
    """Leaves of ``m`` refined by ``levels`` levels, projected: the open leaves
    are about the boundary leaves, on hypersurfaces, so each level splits
    about ``2**(n - 1)`` times the leaves of the one before, each into
    ``2**n``. On the paper's 3D workspace from depth 7: 1,680,708 and
    6,694,052 projected for 1 and 2 levels, 1,680,708 and 6,517,148 made.

    Examples
    --------
    >>> from octree import build_map
    >>> m = build_map("workspace", "y=0.5", depth=8)
    >>> projected_leaves(m, 0) == m.n_leaves
    True
    """
    n = m.region.ndim
    split = int(m.boundary.sum())
    return int(m.n_leaves + split * (2 ** n - 1) * sum(2 ** ((n - 1) * k) for k in range(levels)))


def refine(m, *, levels: int = 4, budget_s: float | None = None,
           quiet: bool = True) -> Refined:
    """Split undecided and boundary leaves until they are certified.

    Parameters
    ----------
    m : octree.maps.Map
    levels : int
        At most this many levels below the map's depth (the minimum width is
        the domain's width over ``2**(depth + levels)``).
    budget_s : float, optional
        Stop splitting when this many seconds have passed (checked between
        levels); what was done is kept. A Ctrl-C during the splitting also
        keeps it (``extra["refine_interrupted"]``): the leaves as they stand
        are certified and returned.
    quiet : bool
        No progress bar.

    Returns
    -------
    Refined
        ``(map, certificate, origin)``: the refined map (``status`` set), its
        certificate and, for each of its leaves, the index of the leaf of
        ``m`` it lies in.
    """
    if levels < 0:
        raise InputError("--levels must be >= 0")
    if budget_s is not None and not budget_s > 0:
        raise InputError(f"--budget must be a number of seconds > 0, got {budget_s}")
    n = m.region.ndim
    top = m.depth + levels
    if top > MAX_DEPTH[n]:
        raise InputError(f"refining to depth {top} exceeds the limit {MAX_DEPTH[n]} for "
                         f"{n}D maps; use fewer levels")
    check_depth(n, top, m.min_depth, memory=False)
    leaves = projected_leaves(m, levels)
    need, have = leaves * REFINE_BYTES_PER_LEAF, available_memory()
    if need > have:
        raise InputError(f"refining by {levels} levels would make about {leaves:,} leaves and "
                         f"need about {need / 2**30:.1f} GiB; {have / 2**30:.1f} GiB is "
                         "available: use fewer --levels")
    t0 = time.perf_counter()
    cur, origin = m, np.arange(m.n_leaves)
    prover = prover_for(m)
    label = _labeller(m)
    signs = prover.signs()
    # boundary leaves the certifier's proofs find uniform take their centre's label
    relabel = (m.label < 0) & prover.uniform(signs)
    if relabel.any():
        cur = replace(m, label=np.where(relabel, m.seen[:, 0], m.label).astype(m.label.dtype),
                      proven=np.where(relabel, prover.proven_bits(signs), m.proven)
                      .astype(m.proven.dtype), status=None)
    interrupted = False
    # the bar counts leaves split (the work: each is proved on its 2^n children);
    # the total is projected as in octree.subdivision (the open leaves lie on
    # hypersurfaces, so each level splits about 2^(n-1) times the one before)
    bar = None
    done = 0
    try:
        for k in range(levels):
            # split what the signs leave open; labelled uniform leaves wait for
            # the final certificate (their count is proved per component there)
            open_ = (cur.label < 0) | ~prover.uniform(signs)
            targets = np.flatnonzero(open_ & (cur.level < top))
            if targets.size == 0 or (budget_s is not None
                                     and time.perf_counter() - t0 > budget_s):
                break
            if bar is None:
                bar = progress(1, quiet, "refine", unit="leaf")
            if bar is not None:
                bar.total = estimated_boxes(done, targets.size, levels - k, n)
                bar.set_postfix(level=k + 1, leaves=cur.n_leaves, refresh=False)
                bar.refresh()
            parts = []
            step = max(1, CHUNK >> n) if bar is not None else max(targets.size, 1)
            for a in range(0, targets.size, step):
                parts.append(_split(cur, targets[a:a + step], prover, label))
                if bar is not None:
                    bar.update(min(step, targets.size - a))
            done += targets.size
            lev, coords, lab, proven, seen, csigns = (np.concatenate(v) for v in zip(*parts))
            keep = np.ones(cur.n_leaves, dtype=bool)
            keep[targets] = False
            new_origin = np.concatenate([origin[keep], np.repeat(origin[targets], 2 ** n)])
            new_signs = np.concatenate([signs[keep], csigns])
            new = replace(cur, depth=max(cur.depth, int(lev.max())),
                          level=np.concatenate([cur.level[keep], lev]),
                          coords=np.concatenate([cur.coords[keep], coords]),
                          label=np.concatenate([cur.label[keep], lab]),
                          proven=np.concatenate([cur.proven[keep], proven]),
                          seen=np.concatenate([cur.seen[keep], seen]), status=None)
            # one statement, so that a Ctrl-C leaves the three consistent
            origin, signs, cur = new_origin, new_signs, new
    except KeyboardInterrupt:
        # keep what is done: the map as it stands is certified below and returned
        interrupted = True
    finally:
        if bar is not None:
            bar.close()
    with Steps(1, quiet, "refine") as stage:
        stage("certificate of the refined map")
        cert = certify_map(cur, signs=signs, prover=prover_for(cur))
    cert.seconds = time.perf_counter() - t0
    out = replace(cur, status=cert.status,
                  extra=dict(cur.extra, refined_from_depth=m.depth, refine_levels=levels,
                             refine_interrupted=interrupted))
    return Refined(out, cert, origin)


def region_report(m, cert, base=None, origin=None) -> list[dict]:
    """Certified components inside each region of the fast map.

    Adjacent leaves certified with one label lie in one true region (their
    closed boxes share a face and the label is proved on both), so each
    certified component is a proved subset of a region (Caro et al. 2014).

    Parameters
    ----------
    m, cert : the (refined) map and its certificate
    base, origin : the fast map whose regions are reported and, for each leaf
        of ``m``, the index of the ``base`` leaf holding it (default: ``m``).
    """
    base = m if base is None else base
    origin = np.arange(m.n_leaves) if origin is None else origin
    lr = label_regions(base)
    comp_base, regions = lr.component, lr.regions
    key = np.where(cert.status == CERTIFIED, m.label, -1).astype(np.int64)
    describe = decoder(m)
    comp, certs = components(m, key, lambda c: describe(m.region.space, c))
    meas = m.measures()
    # a refined leaf counts in the fast region of its parent leaf only when
    # it carries that region's label (a parent boundary leaf can hold several)
    region_key = np.array([r.key for r in regions] + [-9], dtype=np.int64)
    region_of_leaf = comp_base[origin]
    region_of_leaf = np.where(region_key[region_of_leaf] == m.label, region_of_leaf, -1)
    out = []
    per = {r.id: {"region": r.id, "label": describe(m.region.space, r.key),
                  "measure": r.measure,
                  "certified_components": 0, "certified_measure": 0.0} for r in regions}
    spanning = []
    # a certified component inside the fast map's unproved leaves (a piece of
    # a horn narrower than the map's leaves) lies in no region of the map
    outside = 0
    for c in certs:
        members = comp == c.id
        rs = np.unique(region_of_leaf[members])
        rs = rs[rs >= 0]
        outside += rs.size == 0
        if rs.size > 1:
            spanning.append([int(v) for v in rs])
        for rid in rs:
            sel = members & (region_of_leaf == rid)
            per[int(rid)]["certified_components"] += 1
            per[int(rid)]["certified_measure"] += float(meas[sel].sum())
    out = list(per.values())
    for row in out:
        row["certified_fraction"] = row["certified_measure"] / row["measure"] if row["measure"] else 0.0
    out.append({"certified_components_total": len(certs),
                "certified_components_outside_regions": int(outside),
                "regions_joined_by_a_certified_component": spanning})
    return out

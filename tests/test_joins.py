"""Resolution-stable regions: components without an edge list, proved joins,
canonical ids, unresolved pieces."""
import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from certify.adjacency import face_table, label_components, leaf_graph, sorted_leaf_keys
from octree import build_map, label_regions, w_aspects
from octree.joins import prove_joins, label_keys, reach
from octree.regions import canonical_order, locate


def _scipy_components(m, key):
    """Reference: scipy's components of the edge-list graph, as a partition."""
    src, nb = leaf_graph(m)
    same = (key[src] >= 0) & (key[src] == key[nb])
    L = m.n_leaves
    g = coo_matrix((np.ones(int(same.sum())), (src[same], nb[same])), shape=(L, L))
    _, lab = connected_components(g, directed=False)
    return np.where(key >= 0, lab, -1)


def _same_partition(a, b):
    on = a >= 0
    assert np.array_equal(on, b >= 0)
    pairs = set(zip(a[on].tolist(), b[on].tolist()))
    assert len(pairs) == len(set(a[on].tolist())) == len(set(b[on].tolist()))


@pytest.mark.parametrize("space,sl,depth", [("workspace", "y=0.5", 8),
                                            ("joint", "alpha2=asin(1/6)", 8),
                                            ("workspace", None, 4)])
def test_union_find_components_match_the_edge_list_graph(space, sl, depth, rng):
    m = build_map(space, sl, depth=depth, min_depth=2)
    for key in (m.label.astype(np.int64),
                rng.integers(-1, 3, m.n_leaves)):          # random keys: many small sets
        comp, k = label_components(m.level, m.coords, key, m.depth, m.region.periodic)
        _same_partition(comp, _scipy_components(m, key))
        assert k == len(set(comp[comp >= 0].tolist()))


@pytest.mark.parametrize("space,sl,depth", [("workspace", "y=0.5", 9),
                                            ("joint", "alpha2=asin(1/6)", 8),
                                            ("workspace", None, 5),
                                            ("joint", None, 5)])
def test_the_whole_face_table_is_the_table_searched_face_by_face(space, sl, depth, rng):
    """``face_table`` of every leaf fills most low faces from the high faces of
    their neighbours (:func:`certify.adjacency._all_faces`); it must equal the
    table searched face by face, on whole maps (periodic phi included) and on
    partial leaf sets, where gaps give -1."""
    m = build_map(space, sl, depth=depth, min_depth=2)
    for keep in (np.ones(m.n_leaves, dtype=bool), rng.random(m.n_leaves) > 0.3):
        lv, co = m.level[keep], m.coords[keep]
        idx = sorted_leaf_keys(lv, co, m.depth)
        whole = face_table(lv, co, m.depth, m.region.periodic, idx)
        searched = face_table(lv, co, m.depth, m.region.periodic, idx, np.arange(lv.size))
        assert np.array_equal(whole[idx[1]], searched)
        assert (whole >= -1).all()                 # no slot left open


def test_components_from_the_kept_table_are_those_searched_in_chunks(rng):
    m = build_map("workspace", None, depth=5, min_depth=2)
    order, table = m.faces()
    assert m.faces()[1] is table                    # kept, not recomputed
    for key in (m.label.astype(np.int64), rng.integers(-1, 3, m.n_leaves)):
        a, ka = label_components(m.level, m.coords, key, m.depth, m.region.periodic,
                                 table=table)
        b, kb = label_components(m.level, m.coords, key, m.depth, m.region.periodic)
        assert ka == kb and np.array_equal(a, b)
    m.coords = m.coords.copy()                      # replaced leaves: a new table
    assert m.faces()[1] is not table


def test_a_partial_leaf_set_is_cut_at_its_gaps():
    # three leaves in a row of a 4x1 grid at level 2, the second missing:
    # the first and the third do not touch; the fourth touches the third
    lev = np.array([2, 2, 2])
    xy = np.array([[0, 0], [2, 0], [3, 0]])
    comp, k = label_components(lev, xy, np.array([1, 1, 1]), 2, (False, False))
    assert k == 2 and comp[1] == comp[2] != comp[0]
    # periodic in x: the fourth cell touches the first across the seam
    comp, k = label_components(lev, xy, np.array([1, 1, 1]), 2, (True, False))
    assert k == 1


def test_joins_are_chains_in_the_finer_map(slice_map):
    """A join found at level d + 1 is a connection of proved leaves in the
    map built to depth d + 1: the pieces' interior points lie in one of its
    components (no joins there)."""
    m = slice_map
    key = m.label.astype(np.int64)
    comp, k = label_components(m.level, m.coords, key, m.depth, m.region.periodic)
    j = prove_joins(m, key, comp, k, label_keys(m), levels=1)
    assert j.joins, "the slice at depth 9 has pieces cut off at the cusp projections"
    fine = build_map("workspace", "y=0.5", depth=m.depth + 1)
    fine_comp = label_regions(fine, levels=0).component
    centres = m.centres()
    P = np.tile(m.region.fixed, (m.n_leaves, 1))
    P[:, m.region.axis_index] = centres
    for a, b, level in j.joins:
        assert level == m.depth + 1
        ia = np.flatnonzero(comp == a)[0]
        ib = np.flatnonzero(comp == b)[0]
        assert key[ia] == key[ib]
        la, lb = locate(fine, P[[ia, ib]])
        assert fine_comp[la] >= 0 and fine_comp[la] == fine_comp[lb]


def test_region_counts_and_ids_do_not_depend_on_the_depth():
    seen = []
    for depth in (8, 11, 13):
        r = label_regions(build_map("workspace", "y=0.5", depth=depth))
        assert not r.unresolved
        seen.append([(g.id, g.key) for g in r.regions])
        # pieces were cut off and joined, at every depth but the coarsest perhaps
        assert r.joins["pieces"] >= len(r.regions)
    assert seen[0] == seen[1] == seen[2]


def test_ids_are_canonical(slice_map):
    r = label_regions(slice_map)
    assert [g.id for g in r.regions] == list(range(len(r.regions)))
    for a, b in zip(r.regions, r.regions[1:]):
        assert a.key < b.key or (a.key == b.key and a.measure >= b.measure * (1 - 0.01))
    # the order rule itself: label first, then measure, then (for measures
    # within 1 %) position
    rank = canonical_order([3, 1, 3, 1], [1.0, 2.0, 5.0, 2.0], [[0, 1], [0, 5], [0, 0], [0, 2]])
    assert rank.tolist() == [3, 1, 2, 0]
    rank = canonical_order([1, 1, 1], [2.0, 1.995, 3.0], [[0, 5], [0, 1], [0, 9]])
    assert rank.tolist() == [2, 1, 0]


def test_an_exhausted_budget_leaves_pieces_unresolved_not_regions(slice_map):
    m = slice_map
    full = label_regions(m)
    none = label_regions(m, levels=0)
    starved = label_regions(m, max_boxes=1)          # splits nothing: every pair unsettled
    assert len(none.regions) > len(full.regions)
    assert starved.joins["proved"] == 0
    assert len(starved.unresolved) == full.joins["proved"]
    assert len(starved.regions) + len(starved.unresolved) == len(none.regions)
    names = {g.id: g for g in starved.regions}
    for u in starved.unresolved:
        assert names[u["next_to"]].label == u["label"]
        assert u["measure"] < names[u["next_to"]].measure
    # no leaf of an unresolved piece is in a region
    in_region = starved.component >= 0
    assert in_region.sum() == sum(g.leaves for g in starved.regions)
    assert in_region.sum() + sum(u["leaves"] for u in starved.unresolved) == \
        int((m.label >= 0).sum())


def test_w_aspects_are_joined_too():
    counts = []
    for depth in (8, 11):
        wa = w_aspects(build_map("workspace", "y=0.5", depth=depth))
        counts.append((len(wa.regions), len(wa.unresolved)))
    assert counts[0] == counts[1]


def test_reach_grows_with_the_depth_but_shrinks_in_units_of_the_domain():
    assert reach(10) >= 8 and reach(18) > reach(14) > reach(10)
    assert reach(18) / 2 ** 18 < reach(14) / 2 ** 14


def test_a_set_of_unsettled_pieces_keeps_only_its_largest_as_a_region():
    # at depth 12 several small pieces sit next to each other near a cusp
    # projection; starved of boxes, none of them may stay a region beside the
    # large one (each unsettled pair used to move only its smaller side out)
    m = build_map("workspace", "y=0.5", depth=12)
    full = label_regions(m)
    starved = label_regions(m, max_boxes=1)
    assert [g.key for g in starved.regions] == [g.key for g in full.regions]
    ids = {g.id: g for g in starved.regions}
    for u in starved.unresolved:
        assert ids[u["next_to"]].label == u["label"]


def test_a_map_without_any_proved_leaf_has_no_region():
    m = build_map("workspace", "y=0.5", depth=2, min_depth=2)
    m.label[:] = -1                       # as if nothing were proved
    m.proven[:] = 0
    for r in (label_regions(m), w_aspects(m)):
        assert r.regions == [] and r.unresolved == [] and (r.component == -1).all()


@pytest.mark.parametrize("hops,met", [(8, True), (5, True), (4, False)])
def test_a_passive_component_is_reached_as_far_as_an_active_one(hops, met):
    """The connector search leaves the largest component of a label passive
    (it claims the leaves next to it only): the other's search must still
    find it within the same number of steps, and mark the same path."""
    from octree.joins import _connectors
    # five unproved leaves in a row, rows 0..4; row 0 touches proved leaf 10
    # (component 0), row 4 touches proved leaf 11 (component 1), both key 7
    adj = np.array([[-12, 1], [0, 2], [1, 3], [2, 4], [3, -13]], dtype=np.int32)
    key = np.full(12, -1, dtype=np.int64)
    key[10] = key[11] = 7
    cid = np.full(12, -1, dtype=np.int64)
    cid[10], cid[11] = 0, 1
    e = np.zeros(0, dtype=np.int64)
    runs = [_connectors(adj, e, e, key, cid, np.array([7]), np.array([p]), hops)
            for p in (-1, 0, 1)]
    for mark, pairs in runs:
        assert ({tuple(p) for p in pairs.tolist()} == {(0, 1)}) == met
        assert mark.all() == met and (mark.any() == met)

"""Subdivision, regions and files of the map engine."""
from dataclasses import replace

import numpy as np
import pytest
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from certify.labels import J_FULL, W_FULL, fields
from octree import InputError, Map, build_map, label_regions, q_aspects, w_aspects
from octree.labels import point_labels
from certify.adjacency import leaf_graph


def _dense_regions(code, periodic_axis1=True):
    """Brute-force regions of a dense label grid: scipy.ndimage.label per label,
    then components merged across the periodic seam of axis 1."""
    comp = np.full(code.shape, -1, dtype=np.int64)
    nxt = 0
    for c in np.unique(code):
        lab, n = ndimage.label(code == c)
        comp[lab > 0] = lab[lab > 0] - 1 + nxt
        nxt += n
    a, b = comp[:, 0], comp[:, -1]
    same = (code[:, 0] == code[:, -1])
    g = coo_matrix((np.ones(same.sum()), (a[same], b[same])), shape=(nxt, nxt))
    _, merged = connected_components(g, directed=False)
    return merged[comp]


def _grid_codes(space, region, n, geom=None):
    lo, hi = region.lo, region.hi
    u = lo[0] + (np.arange(n) + 0.5) * (hi[0] - lo[0]) / n
    v = lo[1] + (np.arange(n) + 0.5) * (hi[1] - lo[1]) / n
    U, V = np.meshgrid(u, v, indexing="ij")
    P = np.tile(region.fixed, (n * n, 1))
    P[:, region.axis_index[0]] = U.ravel()
    P[:, region.axis_index[1]] = V.ravel()
    return point_labels(space, P, geom=geom).reshape(n, n)


def test_regions_match_a_dense_grid(slice_map):
    m = slice_map
    n = 2 ** m.depth
    code = _grid_codes(m.region.space_name, m.region, n)
    dense = _dense_regions(code)
    cell = np.prod(m.region.hi - m.region.lo) / n ** 2
    regs = label_regions(m).regions
    bmeasure = m.measures()[m.boundary].sum()
    total = np.prod(m.region.hi - m.region.lo)
    small = 1e-3 * total
    ref = []
    for r in np.unique(dense):
        sel = dense == r
        meas = sel.sum() * cell
        if meas > small:
            ref.append((int(code[sel][0]), meas))
    ours = [(r.key, r.measure) for r in regs if r.measure > small]
    assert sorted(k for k, _ in ours) == sorted(k for k, _ in ref)
    # match regions of equal label by measure; they agree within the
    # boundary leaves' measure
    for key in set(k for k, _ in ref):
        a = sorted(mm for k, mm in ours if k == key)
        b = sorted(mm for k, mm in ref if k == key)
        for x, y in zip(a, b):
            assert abs(x - y) <= bmeasure


def test_joint_label_measures_match_a_dense_grid(joint_map):
    # Region by region the joint slice differs from a dense grid by design:
    # near rho1 = 0, wedges of dkp = 2 (the small circle of centre (K, y)
    # within rho1 of the ellipse) narrow below any grid cell, and the grid
    # joins the dkp = 0 pieces that they separate. Measures per label agree.
    m = joint_map
    n = 2 ** m.depth
    code = _grid_codes("joint", m.region, n)
    cell = np.prod(m.region.hi - m.region.lo) / n ** 2
    bmeasure = m.measures()[m.boundary].sum()
    meas = m.measures()
    for c in np.unique(code):
        ours = meas[m.label == c].sum()
        assert abs(ours - (code == c).sum() * cell) <= bmeasure


def test_region_across_phi_pi_is_one_region(slice_map):
    comp, regs = label_regions(slice_map)[:2]
    lo, hi = slice_map.box_bounds()
    top = comp[(hi[:, 1] >= slice_map.region.hi[1] - 1e-12) & (comp >= 0)]
    bottom = comp[(lo[:, 1] <= slice_map.region.lo[1] + 1e-12) & (comp >= 0)]
    crossing = set(top.tolist()) & set(bottom.tolist())
    assert crossing  # some regions touch both ends of phi...
    # ...and each such region is one component although it touches both seams
    for r in crossing:
        assert regs[r].bbox[0][1] == pytest.approx(slice_map.region.lo[1])
        assert regs[r].bbox[1][1] == pytest.approx(slice_map.region.hi[1])
    # cutting the seam would give more components
    cut = replace(slice_map, region=replace(slice_map.region, periodic=(False, False)))
    assert len(label_regions(cut).regions) > len(regs)


@pytest.mark.parametrize("space,sl", [("workspace", "y=0.5"), ("joint", "alpha2=0.2")])
def test_leaf_graph_matches_brute_force_adjacency(space, sl):
    m = build_map(space, sl, depth=6, min_depth=2)
    lo, hi = m.box_bounds()
    span = m.region.hi - m.region.lo
    src, nb = leaf_graph(m)
    found = {(min(i, j), max(i, j)) for i, j in zip(src.tolist(), nb.tolist())}
    touch = np.zeros((m.n_leaves, m.n_leaves), dtype=int)
    overlap = np.zeros_like(touch)
    for d in range(2):
        shifts = [0.0, span[d], -span[d]] if m.region.periodic[d] else [0.0]
        t = np.zeros_like(touch, dtype=bool)
        o = np.zeros_like(t)
        for sh in shifts:
            L1, H1 = lo[:, None, d], hi[:, None, d]
            L2, H2 = lo[None, :, d] + sh, hi[None, :, d] + sh
            t |= np.isclose(H1, L2, rtol=0, atol=1e-9) | np.isclose(L1, H2, rtol=0, atol=1e-9)
            o |= (np.minimum(H1, H2) - np.maximum(L1, L2)) > 1e-9
        touch += t & ~o
        overlap += o
    i, j = np.nonzero((touch == 1) & (overlap == 1))
    ref = {(a, b) for a, b in zip(i.tolist(), j.tolist()) if a < b}
    assert found == ref


@pytest.mark.parametrize("which", ["slice_map", "joint_map"])
def test_uniform_leaves_hold_their_label(request, which, rng):
    # soundness, sampled: random points inside uniform leaves have the leaf's label
    m = request.getfixturevalue(which)
    idx = np.flatnonzero(m.label >= 0)
    pick = rng.choice(idx, 3000, replace=False)
    lo, hi = m.box_bounds()
    u = lo[pick] + rng.uniform(0.01, 0.99, (len(pick), 2)) * (hi[pick] - lo[pick])
    P = np.tile(m.region.fixed, (len(pick), 1))
    P[:, m.region.axis_index] = u
    assert np.array_equal(point_labels(m.region.space_name, P), m.label[pick])
    full = W_FULL if m.region.space == 0 else J_FULL
    assert (m.proven[m.label >= 0] == full).all()


def test_root_box_samples_miss_sc_negative_area(paper):
    # the motivating case of the box test: the corners and centre of the root box
    # of y = 1/2 all have the same dkp, yet another dkp exists on a tenth of the area
    m = build_map("workspace", "y=0.5", depth=0, min_depth=0)
    root = {int(c) for c in m.seen[0] if c >= 0}
    assert len({fields(0, [c])["dkp"][0] for c in root if c & 1}) == 1
    assert m.label[0] == -1  # yet the root is not accepted: intervals see S_C straddle
    assert m.proven[0] != W_FULL


def test_aspects_of_the_paper_slices(slice_map, joint_map):
    wa = w_aspects(slice_map).regions
    assert len(wa) >= 2
    assert {a.label["sp_sign"] for a in wa} == {1, -1}
    _, qa = q_aspects(joint_map, 1)
    assert all(a.label["mode"][0] == 1 for a in qa)  # cos(asin(1/6)) > 0


def test_save_load_round_trip(tmp_path, slice_map):
    path = tmp_path / "m.npz"
    slice_map.save(path)
    back = Map.load(path)
    assert back.equals(slice_map)
    assert not list(tmp_path.glob(".udom-*"))  # no temporary file left


def test_corrupt_and_foreign_files(tmp_path, slice_map):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(InputError, match="cannot read"):
        Map.load(bad)
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, a=np.arange(3))
    with pytest.raises(InputError, match="not a udom map"):
        Map.load(foreign)
    good = tmp_path / "good.npz"
    slice_map.save(good)
    trunc = tmp_path / "trunc.npz"
    trunc.write_bytes(good.read_bytes()[:200])
    with pytest.raises(InputError):
        Map.load(trunc)
    with pytest.raises(InputError, match="no such file"):
        Map.load(tmp_path / "missing.npz")


def test_interrupted_save_leaves_no_file(tmp_path, slice_map, monkeypatch):
    path = tmp_path / "m.npz"

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez_compressed", boom)
    with pytest.raises(KeyboardInterrupt):
        slice_map.save(path)
    assert list(tmp_path.iterdir()) == []


def test_3d_workspace_map_runs_and_has_two_aspects():
    m = build_map("workspace", None, depth=5, min_depth=3)
    assert m.region.ndim == 3
    wa = w_aspects(m).regions
    big = [a for a in wa if a.measure > 1.0]
    assert {a.label["sp_sign"] for a in big} == {1, -1}


@pytest.mark.parametrize("space,sl,msg", [("table", None, "unknown space"),
                                          ("workspace", "y=7", "outside the domain"),
                                          ("workspace", "z=1", "cannot slice"),
                                          ("workspace", "y=nan", "only numbers"),
                                          ("joint", "alpha2=__import__('os')", "only numbers"),
                                          ("workspace", "y", "NAME=VALUE")])
def test_bad_regions_are_refused(space, sl, msg):
    with pytest.raises(InputError, match=msg):
        build_map(space, sl, depth=2)


def test_depth_that_would_not_fit_is_refused():
    with pytest.raises(InputError, match="GiB|too deep"):
        build_map("workspace", None, depth=19)
    with pytest.raises(InputError, match="too deep"):
        build_map("workspace", "y=0.5", depth=40)


def test_saved_map_has_the_usual_file_mode(tmp_path, slice_map):
    import os
    import stat
    p = tmp_path / "m.npz"
    slice_map.save(p)
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~mask


@pytest.mark.parametrize("n", [2, 3])
def test_children_of_the_kept_boxes_box_by_box(rng, n):
    # octree.subdivision.children: child c of box i adds bit d of c on axis d, the
    # children of the kept boxes in their order; against a plain NumPy construction
    from octree.subdivision import children
    coords = rng.integers(0, 1 << 20, (500, n))
    keep = rng.random(500) < 0.4
    out = children(coords, keep)
    ref = np.array([[2 * coords[i, d] + ((c >> d) & 1) for d in range(n)]
                    for i in np.flatnonzero(keep) for c in range(2 ** n)]).reshape(-1, n)
    assert out.dtype == np.int64 and np.array_equal(out, ref)
    assert np.array_equal(children(coords), children(coords, np.ones(500, bool)))
    assert children(coords, np.zeros(500, bool)).shape == (0, n)

"""Uniqueness domains, trajectories and loop lifts, checked by brute force."""
import numpy as np
import pytest

from certify.labels import fields
from octree import MODES, build_map, det_a, dkp, ik
from octree.domains import analyze_map, preimages_in
from octree.labels import point_labels
from octree.loop import lift_loop
from octree.regions import locate
from octree.trajectory import FIG10_PATH, analyze_trajectory, parse_path, sample_path


@pytest.fixture(scope="module")
def analysis(slice_map):
    return analyze_map(slice_map)


def _points_in(an, regions, n, rng):
    m = an.map
    idx = np.flatnonzero(np.isin(an.region_of_leaf, list(regions)) & (m.label >= 0))
    pick = rng.choice(idx, n)
    lo, hi = m.box_bounds()
    P = np.tile(m.region.fixed, (n, 1))
    P[:, m.region.axis_index] = rng.uniform(lo[pick], hi[pick])
    return P


def test_basic_regions_have_one_label(analysis, rng):
    for r in analysis.regions:
        P = _points_in(analysis, [r.id], 50, rng)
        f = fields(0, point_labels("workspace", P))
        assert np.all(f["sp_sign"] == r.aspect) and np.all(f["dkp"] == r.dkp)
        assert np.all(f["dkp_in_aspect"] == r.dkp_in_aspect)


def test_domain_images_have_one_preimage_in_the_domain(analysis, rng):
    assert analysis.domains
    for d in analysis.domains:
        P = _points_in(analysis, d["basic_regions"], 150, rng)
        for mode in MODES:
            q, ok = ik(P, mode=mode)
            inside, unknown = preimages_in(analysis, d["id"], q[ok], mode)
            known = unknown == 0
            assert known.mean() > 0.8
            assert np.all(inside[known] == 1)


def test_adding_a_neighbour_breaks_uniqueness(analysis):
    an = analysis
    checked = 0
    for d in an.domains:
        members = set(d["basic_regions"])
        nbrs = {j for i, j in an.adjacency if i in members} | \
               {i for i, j in an.adjacency if j in members}
        for r in nbrs - members:
            union = members | {r}
            ev = [e for e in an.overlaps if e["region"] in union and e["partner"] in union]
            assert ev, (d, r)
            q = np.array([ev[0]["joint_point"]])
            count, poses = dkp(q)
            rid = an.region_of_leaf[locate(an.map, poses[0, :count[0]])]
            assert sum(int(v) in union for v in rid) >= 2
            checked += 1
    assert checked > 0


def test_fig10_path_analysis_is_consistent(analysis):
    res = analyze_trajectory(FIG10_PATH, "y=0.5", analysis=analysis)
    pts = parse_path(FIG10_PATH)
    S, _ = sample_path(pts, 2000)
    X = np.column_stack([S[:, 0], np.full(len(S), 0.5), S[:, 1]])
    f = fields(0, point_labels("workspace", X))
    # certified crossings = changes of the DKP count along a dense float sampling
    assert len(res["sc_crossings"]) == int((np.diff(f["dkp"]) != 0).sum())
    assert (len(res["sp_crossings"]) == 0) == (len(set(np.sign(det_a(X)))) == 1)
    # the verdict follows from the domains of the two ends
    start, end = res["domains"][0], res["domains"][-1]
    separate = not set(start["uniqueness_domains"]) & set(end["uniqueness_domains"])
    assert res["joins_uniqueness_domains"] == (separate and not res["sp_crossings"]
                                               and start["aspect"] == end["aspect"])
    # swept angles: the two images with cos(alpha2) > 0 are mirror images
    sw = {(tuple(s["mode"]), s["cusp"]["index"]): s["degrees"] for s in res["swept_angles"]}
    for (mode, k), deg in sw.items():
        if mode == (1, 1):
            mirror = [v for (m2, k2), v in sw.items() if m2 == (1, -1)]
            assert any(np.isclose(-deg, v) for v in mirror)


@pytest.fixture(scope="module")
def paper_loop():
    return lift_loop("alpha2=asin(1/6)")


def test_loop_around_a_cusp_changes_assembly_mode(paper_loop):
    out = paper_loop
    assert out["certified"] and out["assembly_mode_changed"] and out["encircled_cusps"]
    q0 = np.array([out["joint_start"]])
    s3 = int(np.sign(q0[0, 2]))
    for pose in (out["start_pose"], out["end_pose"]):
        q, ok = ik(np.array([pose]), mode=(1, s3))
        assert ok[0] and np.allclose(q[0], q0[0], atol=1e-9)
    assert abs(out["start_pose"][2] - out["end_pose"][2]) > 1e-3
    p = out["path"]
    X = np.column_stack([p["x"], np.full(len(p["x"]), out["start_pose"][1]), p["phi"]])
    assert set(np.sign(det_a(X))) == {out["det_a_sign"]}


def test_loop_figure_draws_without_a_warning(paper_loop, tmp_path):
    """The 2 x 2 loop figure: no Matplotlib warning ("Tight layout not applied"
    came from serial lines drawn unclipped far outside a zoom), and its
    suptitle sits on the axes (no blank band under it)."""
    import warnings

    from octree.plot import plot_loop, save
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)     # Matplotlib's warnings
        fig = plot_loop(paper_loop, None, depth=6)
        save(fig, tmp_path / "loop.png")      # the layout is made here
    # laid out: the axes reach up to the suptitle (matplotlib's default, where
    # the layout gave up, stops them at 0.88 of the height)
    assert max(ax.get_position().y1 for ax in fig.axes) > 0.92


def test_loop_around_no_cusp_returns():
    out = lift_loop("alpha2=asin(1/6)", centre=(3.0, 0.6), radius=0.1)
    assert out["certified"] and not out["encircled_cusps"]
    assert out["returns_to_start"] and not out["assembly_mode_changed"]
    assert np.allclose(out["start_pose"], out["end_pose"], atol=1e-9)


def test_3d_uniqueness_domains_run():
    an = analyze_map(build_map("workspace", None, depth=5))
    assert an.w_aspects >= 1 and an.regions
    for d in an.domains:
        ids = set(d["basic_regions"])
        assert all((i, j) not in {(e["region"], e["partner"]) for e in an.overlaps}
                   for i in ids for j in ids)


def test_basic_components_confirm_the_overlaps_from_the_joint_side(analysis):
    from octree.domains import basic_components
    for mode in ((1, 1), (1, -1)):
        comps = basic_components(analysis, mode, depth=8)
        assert len(comps) == len(analysis.regions)
        for c in comps:
            # the images that meet, read from a joint map, are the partners read
            # from the workspace DKP
            assert c["images_meet"] == analysis.partners[c["basic_region"]]
            assert c["image_measure"] > 0 and c["image_pieces"] >= 1

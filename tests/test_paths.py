"""Path certificate against float evaluations and planted cases."""
import numpy as np
import pytest

from certify.errors import InputError
from certify.paths import certify_path, sign_at
from octree import det_a

FIG10 = [(-1, 1), (0, 0.5), (1, -1), (0.5, -2)]


def _pose(seg, s, pts):
    (xa, pa), (xb, pb) = pts[seg], pts[seg + 1]
    return (1 - s) * xa + s * xb, (1 - s) * pa + s * pb


def _sc_float(x, phi, y=0.5):
    c, s = np.cos(phi), np.sin(phi)
    return (4 * y**4 + 36 * s * y**3 + (32 * x**2 + 35 * c**2 + 108 + 184 * x * c) * y**2
            - 6 * s * (c**2 - 18 + 14 * x * c + 40 * x**2) * y
            + (c + 4 * x + 3) * (c + 4 * x - 3) * (c - 2 * x) ** 2)


def test_fig10_path_meets_no_parallel_singularity():
    r = certify_path(FIG10)
    assert r["certified"] and r["reachable"]
    assert r["sp_crossings"] == []
    signs = {p["sign"] for p in r["sp_pieces"]}
    assert len(signs) == 1
    # det A along the path, in floats, never changes sign either
    s = np.linspace(0, 1, 200)
    X = np.array([(*_pose(i, t, FIG10),) for i in range(3) for t in s])
    d = det_a(np.column_stack([X[:, 0], np.full(len(X), 0.5), X[:, 1]]))
    assert np.all(np.sign(d) == next(iter(signs)))


def test_sc_crossings_are_sign_changes():
    r = certify_path(FIG10)
    assert r["sc_crossings"]
    for c in r["sc_crossings"]:
        lo, hi = c["s"]
        assert hi - lo < 1e-11
        before = _sc_float(*_pose(c["segment"], lo - 1e-6, FIG10))
        after = _sc_float(*_pose(c["segment"], hi + 1e-6, FIG10))
        assert np.sign(before) == c["from"] and np.sign(after) == c["to"]
        x = 0.5 * sum(c["x"])
        phi = 0.5 * sum(c["phi"])
        assert abs(_sc_float(x, phi)) < 1e-8


def test_a_path_across_sp_has_its_crossing_enclosed():
    a, b = (0.0, 0.0), (0.0, 3.0)      # S_P = cos(phi)(1/2 + sin(phi)) changes sign at pi/2
    assert sign_at(0, *a) != sign_at(0, *b)
    r = certify_path([a, b])
    assert r["certified"]
    (c,) = r["sp_crossings"]
    assert c["phi"][0] <= np.pi / 2 <= c["phi"][1] + 1e-12
    assert c["from"] == sign_at(0, *a) and c["to"] == sign_at(0, *b)


def test_a_path_starting_on_sp_is_not_certified():
    r = certify_path([(0.0, np.pi / 2), (0.0, 2.5)])
    assert not r["certified"] and r["undecided"]


def test_bad_paths_are_refused():
    for pts in ([(0, 0)], [(0, 0, 0), (1, 1, 1)], [(0, np.nan), (1, 1)]):
        with pytest.raises(InputError):
            certify_path(pts)
    with pytest.raises(InputError):
        certify_path(FIG10, "phi=0")


def test_a_path_lying_on_sp_ends_within_its_budget():
    # y = 0, phi = 0: S_P vanishes on the whole segment; without a budget the
    # bisection would go down to min_width everywhere
    r = certify_path([(-1.0, 0.0), (1.0, 0.0)], "y=0", max_pieces=300)
    assert not r["certified"] and r["budget_exhausted"]
    sp = [u for u in r["undecided"] if u["polynomial"] == "sp"]
    # what was left is reported, merged into pieces that cover the segment
    assert sp and sp[0]["s"][0] == 0.0 and sp[-1]["s"][1] == 1.0
    assert not r["sp_crossings"] and not r["sp_pieces"]


def test_a_budget_large_enough_changes_nothing():
    a = certify_path(FIG10)
    b = certify_path(FIG10, max_pieces=50)
    assert not a["budget_exhausted"] and not b["budget_exhausted"]
    assert a["sc_crossings"] == b["sc_crossings"] and a["certified"] and b["certified"]


# --- any mechanism -----------------------------------------------------------------
def test_fivebar_path_crossings_agree_with_float_labels():
    from certify.mechanism import load
    from certify.paths import certify_path_mechanism
    from octree.generic import pipeline
    m = load("fivebar")
    pipe = pipeline(m)
    rng = np.random.default_rng(0)
    checked = crossed = 0
    for _ in range(200):
        mode = int(rng.integers(4))
        path = rng.uniform([-1.5, -1.8], [1.5, 1.8], (2, 2))
        out = certify_path_mechanism(m, path, None, mode)
        if not (out["reachable"] and out["certified"]):
            continue
        S = np.linspace(0, 1, 801)
        pts = (1 - S)[:, None] * path[0] + S[:, None] * path[1]
        dec = [pipe.decode(0, c) for c in pipe.point_labels("workspace", pts, mode)]
        assert all(d.get("reachable") for d in dec)
        # independent float labels: the sign of det A changes as often as proved
        sp = [d["sp_sign"] for d in dec]
        changes = sum(1 for a, b in zip(sp, sp[1:]) if a != b)
        assert changes == len(out["sp_crossings"])
        assert out["meets_no_singularity"] == (changes == 0)
        checked += 1
        crossed += changes > 0
        if checked >= 5 and crossed >= 2:
            break
    assert checked >= 5 and crossed >= 2


def test_3rpr_path_in_a_constant_orientation_slice():
    from certify.mechanism import load
    from certify.paths import certify_path_mechanism
    m = load("3rpr")
    out = certify_path_mechanism(m, [(5, 5), (10, 10)], "phi=0.5")
    assert out["certified"] and out["reachable"]
    assert all(p["sign"] == out["sp_pieces"][0]["sign"] for p in out["sp_pieces"])
    for bad in ((None, [(5, 5), (10, 10)]), ("rho1=3", [(5, 5), (10, 10)]),
                ("phi=0.5", [(5, 5)]), ("phi=0.5", [(5, 5), (99, 10)])):
        with pytest.raises(InputError):
            certify_path_mechanism(m, bad[1], bad[0])

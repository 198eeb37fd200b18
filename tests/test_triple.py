"""Cusps of any mechanism (certify.triple), checked against independent computations."""
import math

import numpy as np
import pytest

from certify.cusps import find_cusps as paper_cusps
from certify.errors import InputError
from certify.mechanism import load
from certify.triple import find_cusps
from octree.generic import pipeline
from test_mechanisms import brute_dkp_angles


def _mid(iv):
    return 0.5 * (iv[0] + iv[1])


def test_rpr2prr_cusps_from_the_equations_are_the_dedicated_ones():
    gen = find_cusps(load("rpr2prr"), "alpha2=asin(1/6)")
    ded = paper_cusps("alpha2=asin(1/6)")
    assert gen["excluded_elsewhere"] and ded["excluded_elsewhere"]
    assert len(gen["cusps"]) == len(ded["cusps"]) > 0
    for c in gen["cusps"]:
        # the same zero: the boxes of the two searches overlap in every variable
        assert any(all(c[k][0] <= d[k][1] and d[k][0] <= c[k][1]
                       for k in ("rho1", "alpha3", "phi", "x", "y")) for d in ded["cusps"])
        assert c["triple_root"]


@pytest.fixture(scope="module")
def rpr3_cusps():
    return find_cusps(load("3rpr"), "rho1=17")


def test_3rpr_cusps_of_the_slice_rho1_17_are_proved_and_complete(rpr3_cusps):
    out = rpr3_cusps
    assert out["excluded_elsewhere"] and not out["undecided"]
    assert len(out["cusps"]) >= 2
    for c in out["cusps"]:
        assert c["rho1"] == [17.0, 17.0]
        for k in ("x", "y", "phi", "rho2", "rho3"):
            assert c[k][1] - c[k][0] < 1e-7
        assert 0 < c["rho2"][0] and c["rho3"][1] < 40
    # p3y is irrational (sqrt of the triangle's data): the result names the
    # rational the proof used instead
    m = load("3rpr")
    assert "p3y" in m.rationalised
    assert any("p3y" in n and str(m.rationalised["p3y"][0]) in n for n in out["notes"])


def test_three_solutions_meet_at_each_3rpr_cusp(rpr3_cusps):
    # near a cusp, two fold curves bound a thin wedge of joint points with two
    # more DKP solutions. The fast labels locate the wedge in a small disc; a
    # phi scan of the constraint equations (not the derivation) then finds three
    # solutions near the cusp's angle inside the wedge and one outside
    m = load("3rpr")
    pipe = pipeline(m)
    g = np.linspace(-0.01, 0.01, 61)
    for c in rpr3_cusps["cusps"]:
        r2, r3, pc = _mid(c["rho2"]), _mid(c["rho3"]), _mid(c["phi"])
        P = np.array([[17.0, r2 + a, r3 + b] for a in g for b in g if a * a + b * b <= 1e-4])
        n = np.array([pipe.decode(1, k)["dkp"] for k in pipe.point_labels("joint", P)])
        dist = np.hypot(P[:, 1] - r2, P[:, 2] - r3)
        top = n.max()
        assert (n == top - 2).any(), (c, set(n))
        found = []
        for k in (top, top - 2):
            # the nearest such point, but not the cusp itself (where the scan
            # sees the triple root's flat sign pattern)
            ok = (n == k) & (dist > 1e-3)
            pick = np.flatnonzero(ok)[np.argmin(dist[ok])]
            q = dict(zip(("rho1", "rho2", "rho3"), P[pick]))
            found.append(len(brute_dkp_angles(m, q, 200000, window=(pc - 0.1, pc + 0.1))))
        assert found == [3, 1], (c, found)


def test_the_pose_of_each_3rpr_cusp_solves_the_equations(rpr3_cusps):
    m = load("3rpr")
    p = {k: float(v) for k, v in m.param_values.items()}
    for c in rpr3_cusps["cusps"]:
        x, y, phi = (_mid(c[k]) for k in ("x", "y", "phi"))
        q = {k: _mid(c[k]) for k in ("rho1", "rho2", "rho3")}
        # leg 1 from the origin, leg 2 from (A2x, 0) (certify/mechanisms/3rpr.toml)
        assert abs(math.hypot(x, y) - q["rho1"]) < 1e-6
        assert abs(math.hypot(x + p["d1"] * math.cos(phi) - p["A2x"],
                              y + p["d1"] * math.sin(phi)) - q["rho2"]) < 1e-6


def test_the_fivebar_has_no_cusp_and_says_where_its_elimination_degenerates():
    m = load("fivebar")
    out = find_cusps(m)
    assert out["cusps"] == [] and out["excluded_elsewhere"]
    assert out["notes"] == []          # no derived parameter stands for an irrational
    p = m.param_values
    d, l1 = float(p["d"]), float(p["l1"])
    assert out["degenerate"]
    for dp in out["degenerate"]:
        t1, t2 = _mid(dp["joints"]["theta1"]), _mid(dp["joints"]["theta2"])
        # independent: at such a point the two elbows coincide
        C1 = np.array([-d + l1 * math.cos(t1), l1 * math.sin(t1)])
        C2 = np.array([d + l1 * math.cos(t2), l1 * math.sin(t2)])
        assert np.linalg.norm(C1 - C2) < 1e-9


def test_a_search_past_its_budget_is_not_claimed_complete():
    out = find_cusps(load("rpr2prr"), "alpha2=asin(1/6)", max_boxes=200)
    assert not out["excluded_elsewhere"]
    assert any(u["reason"] == "box budget" for u in out["undecided"])


@pytest.mark.parametrize("mech, slice_text", [("3rpr", None), ("3rpr", "x=1"),
                                              ("3rpr", "rho1=99"), ("fivebar", "theta1=0")])
def test_bad_slices_are_refused(mech, slice_text):
    with pytest.raises(InputError):
        find_cusps(load(mech), slice_text)


def test_cli_cusps_of_another_mechanism():
    import json
    import subprocess
    import sys
    r = subprocess.run([sys.executable, "-m", "octree", "cusps", "--mechanism", "fivebar",
                        "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["cusps"] == [] and out["excluded_elsewhere"] is True
    r = subprocess.run([sys.executable, "-m", "octree", "cusps", "--mechanism", "3rpr"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1


# --- loops about cusps (certify.continuation) -----------------------------------------
def _residual(m, pose, joints):
    """Largest |F_i| of the constraint equations at a pose and joint point (floats)."""
    R = m.ring
    vals = {"x": pose["x"], "y": pose["y"], "cos_phi": math.cos(pose["phi"]),
            "sin_phi": math.sin(pose["phi"]), **joints}
    out = 0.0
    for f in m.polynomials:
        tot = 0.0
        for mon, cf in f.terms():
            t = float(cf)
            for nm, e in zip(R.names(), mon):
                t *= vals[nm] ** int(e)
            tot += t
        out = max(out, abs(tot))
    return out


def test_a_3rpr_loop_about_a_cusp_changes_assembly_mode(rpr3_cusps):
    from octree.loop import lift_loop_mechanism
    m = load("3rpr")
    out = lift_loop_mechanism(m, "rho1=17", cusps=rpr3_cusps)
    assert out["certified"] and out["assembly_mode_changed"] and not out["returns_to_start"]
    assert out["encircled_cusps"] == [0]
    assert out["joint_start"] == out["joint_end"]
    assert any("p3y" in n for n in out["notes"])
    q = out["joint_start"]
    # independent: both poses solve the equations at the same joints, and differ
    for pose in (out["start_pose"], out["end_pose"]):
        assert _residual(m, pose, q) < 1e-8
    s, e = out["start_enclosure"], out["end_enclosure"]
    assert any(s[k][1] < e[k][0] or e[k][1] < s[k][0] for k in ("x", "y", "phi"))


def test_a_3rpr_loop_about_no_cusp_returns_to_its_start(rpr3_cusps):
    from octree.loop import lift_loop_mechanism
    out = lift_loop_mechanism(load("3rpr"), "rho1=17", centre=(25.0, 20.0), radius=1.0,
                              cusps=rpr3_cusps)
    assert out["encircled_cusps"] == []
    assert out["certified"] and out["returns_to_start"] and not out["assembly_mode_changed"]


def test_a_lift_that_jumps_branches_is_not_certified(rpr3_cusps):
    # a planted proposal: the first half on one DKP solution, the second half on
    # another one of the same joint points; the certificate must refuse to chain
    from certify.continuation import certify_lift
    from certify.triple import parse_slice
    from octree.loop import _continue, _dkp_poses, _circle
    from certify.continuation import lift_problem
    m = load("3rpr")
    fixed = parse_slice(m, "rho1=17")
    P = lift_problem(m, fixed)
    centre, r, th0 = (25.0, 20.0), 1.0, 0.3
    ts = np.linspace(0, 1, 401)
    sols = _dkp_poses(m, fixed, _circle(0.0, centre[0], centre[1], r, th0, 1.0))
    a = _continue(P, sols[0], ts, centre, r, th0, 1.0)
    b = _continue(P, sols[1], ts, centre, r, th0, 1.0)
    assert a is not None and b is not None
    good = certify_lift(m, fixed, a, ts, centre, r, th0, 1.0)
    assert good["certified"]
    bad = np.concatenate([a[:200], b[200:]])
    out = certify_lift(m, fixed, bad, ts, centre, r, th0, 1.0)
    assert not out["certified"]

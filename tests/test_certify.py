"""The map certificate: proofs checked against exact values.

Every proved sign is compared with the exact value of the polynomial at a
rational point of the box (python-flint, no floats); every proved DKP count
with the float model at many points; planted mistakes must be caught.
"""
from dataclasses import replace
from fractions import Fraction

import flint
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from certify import exact
from certify.errors import InputError
from certify.algebra import joint_discriminant, workspace_polynomials
from certify.maps import CERTIFIED, CONTRADICTED, FIBRE, STRADDLE, certify_map, leaf_signs
from octree import Geometry, dkp
from octree.labels import point_labels
from octree.maps import Map
from octree.refine import refine, region_report


def _fq(v: Fraction):
    return flint.fmpq(v.numerator, v.denominator)


def exact_value(poly, point):
    """A flint polynomial's exact value at a rational point (Fractions)."""
    total = Fraction(0)
    for mon, cf in poly.terms():
        t = Fraction(int(cf.p), int(cf.q))
        for v, e in zip(point, mon):
            t *= v ** int(e)
        total += t
    return total


def _sgn(q):
    return (q > 0) - (q < 0)


@pytest.fixture(scope="module")
def certs(slice_map, joint_map):
    return certify_map(slice_map), certify_map(joint_map)


def test_paper_slices_have_no_contradicted_leaf(slice_map, joint_map, certs):
    for m, c in zip((slice_map, joint_map), certs):
        assert (c.status == CONTRADICTED).sum() == 0, c.reasons[:5]
        s = c.summary(m)
        assert s["certified"] + s["straddle"] + s["undecided"] == m.n_leaves
        # a boundary leaf is never certified, only proved to straddle
        assert not np.any((m.label < 0) & (c.status == CERTIFIED))
        assert not np.any((m.label >= 0) & (c.status == STRADDLE))
        assert s["certified_measure_fraction"] > 0.95
        assert c.counted == c.components > 0


def test_proved_counts_match_the_model_at_random_points(slice_map, joint_map, certs, rng):
    for m, c in zip((slice_map, joint_map), certs):
        idx = rng.choice(np.flatnonzero(c.status == CERTIFIED), 400)
        lo, hi = m.box_bounds()
        P = np.tile(m.region.fixed, (idx.size, 1))
        P[:, m.region.axis_index] = rng.uniform(lo[idx], hi[idx])
        codes = point_labels(m.region.space_name, P)
        assert np.array_equal(codes, m.label[idx])


def test_planted_mistakes_are_caught(slice_map, certs):
    c = certs[0]
    cert = np.flatnonzero((c.status == CERTIFIED) & (slice_map.label > 0))
    label = slice_map.label.copy()
    i, j = cert[0], cert[len(cert) // 2]
    label[i] ^= 2            # flip the S_P sign bit
    label[j] ^= (6 << 2)     # change the DKP count (2 <-> 4, or 4 -> 2)
    bad = certify_map(replace(slice_map, label=label))
    assert bad.status[i] == CONTRADICTED and bad.status[j] == CONTRADICTED
    why = dict(bad.reasons)
    assert "S_P" in why[i] and "DKP" in why[j]
    assert (bad.status == CONTRADICTED).sum() == 2


def test_a_box_straddling_sp_is_never_certified(slice_map, certs):
    c = certs[0]
    strad = np.flatnonzero(c.status == STRADDLE)
    # give the straddling leaves the label of their centre, as a careless map would
    label = slice_map.label.copy()
    label[strad] = slice_map.seen[strad, 0]
    c2 = certify_map(replace(slice_map, label=label))
    assert not np.any(c2.status[strad] == CERTIFIED)


@settings(max_examples=60, deadline=None)
@given(st.floats(-3.9, 3.9), st.floats(-2.9, 2.9), st.floats(-3.1, 3.1),
       st.integers(2, 14), st.floats(0, 1), st.floats(0, 1), st.floats(0, 1))
def test_workspace_signs_agree_with_exact_values(x, y, phi, lev, u, v, w):
    """A proved sign of S_P or S_C is the sign of the exact value at a rational point."""
    m = _one_box_map("workspace", None)
    h = 2.0 ** -lev
    lo = np.array([x, y, phi])
    hi = lo + h * np.array([8.0, 6.0, 6.28])
    blo, bhi = lo.copy(), hi.copy()
    s = _box_signs(m, blo, bhi)
    T = exact.angle_point(blo[2], min(bhi[2], np.pi))
    if T is None:
        return
    xq = Fraction(blo[0] + u * (bhi[0] - blo[0]))
    yq = Fraction(blo[1] + v * (bhi[1] - blo[1]))
    if not (blo[0] <= xq <= bhi[0] and blo[1] <= yq <= bhi[1]):
        return
    wp = workspace_polynomials(Geometry())
    c_, s_ = (1 - T * T) / (1 + T * T), 2 * T / (1 + T * T)
    pt = (xq, yq, c_, s_)
    if s[0] == 1:
        assert abs(yq) < 3 and abs(xq + c_) < 3
        if s[1] != 0:
            assert _sgn(exact_value(wp.sp, pt)) == s[1]
        if s[2] != 0:
            assert _sgn(exact_value(wp.sc, pt)) == s[2]
    elif s[0] == -1:
        assert abs(yq) >= 3 or abs(xq + c_) >= 3


@settings(max_examples=60, deadline=None)
@given(st.floats(0, 6.3), st.floats(-3.1, 3.1), st.floats(-3.1, 3.1), st.integers(2, 14))
def test_joint_signs_agree_with_exact_values(r, a2, a3, lev):
    m = _one_box_map("joint", None)
    h = 2.0 ** -lev
    blo = np.array([r, a2, a3])
    bhi = blo + h * np.array([6.4, 6.28, 6.28])
    s = _box_signs(m, blo, bhi)
    T2 = exact.angle_point(blo[1], min(bhi[1], np.pi))
    T3 = exact.angle_point(blo[2], min(bhi[2], np.pi))
    if T2 is None or T3 is None or s[2] == 0:
        return
    rq = Fraction(0.5 * blo[0] + 0.5 * bhi[0])
    y = 3 * 2 * T2 / (1 + T2 * T2)
    K = 3 * (1 - T3 * T3) / (1 + T3 * T3)
    if s[2] == FIBRE:
        # the fibre test proved the count constant: the same exact count at the
        # box's rational point and at its lower corner in rho1
        n0 = exact.projective_real_roots(exact.quartic(y, K, rq * rq, Fraction(1),
                                                       Fraction(1)))
        r0 = Fraction(blo[0])
        assert exact.projective_real_roots(exact.quartic(y, K, r0 * r0, Fraction(1),
                                                         Fraction(1))) == n0
        return
    jd, _ = joint_discriminant(Geometry())
    assert _sgn(exact_value(jd, (rq, y, K))) == s[2]
    # and the DKP count at that point agrees with the discriminant's sign:
    # disc < 0 <=> exactly two real solutions
    n = exact.projective_real_roots(exact.quartic(y, K, rq * rq, Fraction(1), Fraction(1)))
    assert (n == 2) == (s[2] < 0)


def _one_box_map(space, slice_text):
    from octree.spaces import make_region
    region = make_region(space, slice_text, Geometry())
    n = region.ndim
    return Map(region=region, geom=Geometry(), depth=0, min_depth=0,
               level=np.zeros(1, np.int8), coords=np.zeros((1, n), np.int64),
               label=np.zeros(1, np.int16), proven=np.zeros(1, np.uint8),
               seen=np.zeros((1, 1), np.int16))


def _box_signs(m, blo, bhi):
    """Signs over an arbitrary box, through the certifier's kernel."""
    r = m.region
    m2 = replace(m, region=replace(r, lo=blo, hi=bhi))
    return leaf_signs(m2)[0]


def test_exact_count_handles_a_root_at_phi_pi():
    a = b = Fraction(1)
    y, K = Fraction(1, 2), Fraction(1, 3)
    r2 = (K + a + b) ** 2 + y * y          # f(pi) = 0: the quartic loses its t^4 term
    p = exact.quartic(y, K, r2, a, b)
    assert p.degree() == 3
    n = exact.projective_real_roots(p)
    rho1 = float(r2) ** 0.5
    count, _ = dkp(np.array([[rho1, np.arcsin(1 / 6), np.arccos(1 / 9)]]))
    assert n == count[0]
    # a double root is refused, not counted
    sq = flint.fmpq_poly([1, -2, 1]) * flint.fmpq_poly([1, 0, 1])
    assert exact.projective_real_roots(sq) is None


def test_refine_certifies_more_and_round_trips(tmp_path):
    from octree import build_map
    m = build_map("workspace", "y=0.5", depth=7)
    c0 = certify_map(m).summary(m)
    r, c, origin = refine(m, levels=2)
    s = c.summary(r)
    assert s["contradicted"] == 0
    assert s["certified_measure_fraction"] > c0["certified_measure_fraction"]
    assert r.depth == 9 and origin.shape == (r.n_leaves,)
    assert np.isclose(r.measures().sum(), m.measures().sum())
    rep = region_report(r, c, m, origin)
    assert sum(row["certified_components"] for row in rep[:-1]) + rep[-1][
        "certified_components_outside_regions"] >= rep[-1]["certified_components_total"]
    p = tmp_path / "c.npz"
    r.save(p)
    back = Map.load(p)
    assert back.equals(r) and np.array_equal(back.status, c.status)


def test_refine_projects_its_leaves_and_refuses_what_would_not_fit(monkeypatch):
    import octree.refine as orf
    from octree import build_map
    m = build_map("workspace", "y=0.5", depth=7)
    r, _, _ = refine(m, levels=2)
    # the projection that guards memory is of the right size
    assert 0.5 * r.n_leaves < orf.projected_leaves(m, 2) < 2 * r.n_leaves
    called = []
    monkeypatch.setattr(orf, "prover_for", lambda *a, **k: called.append(1))
    monkeypatch.setattr(orf, "available_memory", lambda: 1 << 20)
    with pytest.raises(InputError, match="fewer --levels"):
        refine(m, levels=2)
    assert not called                      # refused before any proof started


def test_exact_slice_enclosure_holds_the_slice_value():
    lo, hi = exact.slice_enclosure("asin(1/6)", True)
    ball = flint.arb(1) / 6
    assert lo < ball.asin() and ball.asin() < hi
    assert exact.slice_enclosure("0.5", False) == (0.5, 0.5)
    lo, hi = exact.slice_enclosure("0.1", False)
    assert Fraction(lo) < Fraction(1, 10) < Fraction(hi)
    # digits beyond a float's are kept: the value is not the float 0.5
    for text in ("0.50000000000000000001", "-1.2999999999999999999e-1", "2_0.25"):
        lo, hi = exact.slice_enclosure(text, False)
        v = Fraction(text.replace("_", ""))
        assert Fraction(lo) <= v <= Fraction(hi), text


@settings(max_examples=80, deadline=None)
@given(st.lists(st.floats(-4, 4), min_size=4, max_size=4),
       st.lists(st.floats(0, 2), min_size=4, max_size=4),
       st.lists(st.floats(0, 1), min_size=4, max_size=4), st.booleans())
def test_bank_enclosures_hold_exact_values(lo, width, frac, joint):
    """Each derived polynomial (value and gradient rows) encloses its exact value."""
    from certify import intervals as ia
    from certify.algebra import JOINT_VARS, TRIG_VARS, joint_form, workspace_form
    from certify.algebra import kernel_polynomials
    g = Geometry(3, 3, 1, 1)
    wp = workspace_polynomials(g)
    jd, _ = joint_discriminant(g)
    polys = joint_form(jd) if joint else workspace_form(wp.sp) + workspace_form(wp.sc)
    bank = kernel_polynomials(g)[1 if joint else 0]
    nv = len(JOINT_VARS if joint else TRIG_VARS)
    vlo = np.array(lo[:nv])
    vhi = vlo + np.array(width[:nv])
    pt = [Fraction(float(a + f * (b - a))) for a, b, f in zip(vlo, vhi, frac)]
    pt = [min(max(p, Fraction(a)), Fraction(b)) for p, a, b in zip(pt, vlo, vhi)]
    for k, poly in enumerate(polys):
        rows = slice(bank.offsets[k], bank.offsets[k + 1])
        e_lo, e_hi = ia.poly_enclose(bank.exps[rows], bank.clo[rows], bank.chi[rows], vlo, vhi)
        v = exact_value(poly, pt)
        assert Fraction(e_lo) <= v <= Fraction(e_hi)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-4, 4), min_size=4, max_size=4),
       st.lists(st.floats(0, 2), min_size=4, max_size=4),
       st.lists(st.floats(0, 1), min_size=4, max_size=4), st.booleans())
def test_slice_banks_enclose_the_exact_slice(lo, width, frac, joint):
    """The banks with the slice's y substituted (y = 1/2 exactly in both paper slices:
    3 sin(asin(1/6)) = 1/2) enclose the full polynomials' exact values."""
    from certify import intervals as ia
    from certify.algebra import joint_form, slice_bank, workspace_form
    g = Geometry()
    if joint:
        polys = joint_form(joint_discriminant(g)[0])
        bank = slice_bank(1, "alpha2=asin(1/6)", g)
    else:
        wp = workspace_polynomials(g)
        polys = workspace_form(wp.sp) + workspace_form(wp.sc)
        bank = slice_bank(0, "y=0.5", g)
    nv = 3 if joint else 4
    vlo = np.array(lo[:nv])
    vhi = vlo + np.array(width[:nv])
    vlo[1] = vhi[1] = 0.5
    pt = [min(max(Fraction(float(a + f * (b - a))), Fraction(a)), Fraction(b))
          for a, b, f in zip(vlo, vhi, frac)]
    pt[1] = Fraction(1, 2)
    for k, poly in enumerate(polys):
        rows = slice(bank.offsets[k], bank.offsets[k + 1])
        e_lo, e_hi = ia.poly_enclose(bank.exps[rows], bank.clo[rows], bank.chi[rows], vlo, vhi)
        assert Fraction(e_lo) <= exact_value(poly, pt) <= Fraction(e_hi)


def test_refine_interrupted_keeps_what_is_done(monkeypatch):
    import octree.refine as orf
    from octree import build_map
    m = build_map("workspace", "y=0.5", depth=6)
    calls = {"n": 0}
    real = orf._split

    def split_then_stop(*a, **k):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return real(*a, **k)
    monkeypatch.setattr(orf, "_split", split_then_stop)
    r, c, origin = refine(m, levels=3)
    assert r.extra["refine_interrupted"] and r.depth == 7
    assert origin.shape == (r.n_leaves,) and c.status.shape == (r.n_leaves,)
    assert np.isclose(r.measures().sum(), m.measures().sum())
    assert (c.status == CONTRADICTED).sum() == 0


def test_expected_codes_use_the_label_layout():
    # the certifier's codes (certify.labels.expected_codes) and the fast map's
    # (ws_code, jt_code) are two writings of one bit layout: every proved
    # combination must give the same code, and decode back to its fields
    from certify.boxes import JOINT, WORKSPACE
    from certify.labels import decode, expected_codes, jt_code, ws_code
    for n in (0, 2, 4):
        for sp in (-1, 1):
            signs = np.array([[1, sp, 1]], dtype=np.int8)
            got = expected_codes(WORKSPACE, signs, np.array([n], dtype=np.int8))[0]
            assert got == ws_code((1, sp, n, n // 2))
            assert decode(WORKSPACE, got) == {"reachable": True, "sp_sign": sp, "dkp": n,
                                              "dkp_in_aspect": n // 2}
        for s2 in (-1, 1):
            for s3 in (-1, 1):
                signs = np.array([[s2, s3, 1]], dtype=np.int8)
                got = expected_codes(JOINT, signs, np.array([n], dtype=np.int8))[0]
                assert got == jt_code((s2, s3, n, n // 2, n // 2))
                assert decode(JOINT, got)["mode"] == [s2, s3]
    unreachable = np.array([[-1, 0, 0]], dtype=np.int8)
    assert expected_codes(WORKSPACE, unreachable, np.array([-1], dtype=np.int8))[0] \
        == ws_code((0, 0, 0, 0)) == 0


@pytest.mark.parametrize("space", [0, 1])
def test_a_block_of_boxes_gets_each_box_own_signs(space, rng):
    # the box tests pack the boxes still open to the left between their passes
    # (certify.boxes.ws_signs_block / jt_signs_block): a box's signs must not
    # depend on its neighbours in the block. Boxes of every kind side by side:
    # unreachable, partly reachable, straddling, thin, one refused (NaN).
    from certify.algebra import kernel_polynomials
    from certify.boxes import (BLOCK, box_kernels, jt_signs, jt_signs_block, scratch,
                               ws_signs, ws_signs_block)
    g = Geometry()
    kb = box_kernels(kernel_polynomials(g)[space], space)
    sc = scratch(4 if space == 0 else 3)
    n = BLOCK
    if space == 0:
        c = np.column_stack([rng.uniform(-4, 4, n), rng.uniform(-1.4, 1.4, n),
                             rng.uniform(-np.pi, np.pi, n)])
    else:
        c = np.column_stack([rng.uniform(0, 4, n), rng.uniform(-np.pi, np.pi, n),
                             rng.uniform(-np.pi, np.pi, n)])
    w = 2.0 ** -rng.integers(0, 12, (n, 3)) * (rng.random((n, 3)) > 0.1)
    # runs of boxes sharing an angle's interval (as a parent's children do), which
    # the box tests enclose once per run: the reuse must give each box its own signs
    for ax in ((2,) if space == 0 else (1, 2)):
        for i in np.flatnonzero(rng.random(n) < 0.6)[1:]:
            c[i, ax], w[i, ax] = c[i - 1, ax], w[i - 1, ax]
            if rng.random() < 0.3:       # the same lower end only (boxes of two levels)
                d = 0.5 * w[i, ax] + 2.0 ** -8
                c[i, ax], w[i, ax] = c[i, ax] + d, w[i, ax] + d
    BL, BH = np.ascontiguousarray((c - w).T), np.ascontiguousarray((c + w).T)
    BL[:, 7] = np.nan
    BM = np.ascontiguousarray(c.T)
    out = np.full((n, 3), 9, dtype=np.int64)
    (ws_signs_block if space == 0 else jt_signs_block)(BL, BH, BM, n, g.as_array(), kb, sc, out)
    one = ws_signs if space == 0 else jt_signs
    kinds = set()
    for i in range(n):
        s = one(BL[:, i].copy(), BH[:, i].copy(), BM[:, i].copy(), g.as_array(), kb, sc)
        assert tuple(out[i]) == tuple(s), i
        kinds.add(tuple(s))
    assert len(kinds) >= 5        # the block held boxes of many outcomes
    assert out[7, 2] == 0         # the refused box decides nothing

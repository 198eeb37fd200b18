"""Cusp points of the joint slice, checked independently."""
import numpy as np
import pytest

from certify import intervals as ia
from certify.algebra import kernel_polynomials
from certify.angles import wrap_angle
from certify.cusps import find_cusps
from octree import Geometry, dkp


def _float_cusp_roots(y, a, c, l3):
    roots = []
    for K0 in np.linspace(-l3, l3, 25):
        for p0 in np.linspace(-np.pi, np.pi, 25, endpoint=False):
            K, p = K0, p0
            for _ in range(60):
                C, S = np.cos(p), np.sin(p)
                g1 = (K - c * C) * c * S - (y - a * S) * a * C
                g2 = c * c * S * S + (K - c * C) * c * C + a * a * C * C + (y - a * S) * a * S
                g3 = 4 * (c * c - a * a) * S * C - c * K * S + a * y * C
                J = np.array([[c * S, g2], [c * C, g3]])
                if abs(np.linalg.det(J)) < 1e-14:
                    break
                dK, dp = np.linalg.solve(J, [g1, g2])
                K, p = K - dK, p - dp
                if abs(dK) + abs(dp) < 1e-14:
                    break
            C, S = np.cos(p), np.sin(p)
            res = abs((K - c * C) * c * S - (y - a * S) * a * C) + abs(
                c * c * S * S + (K - c * C) * c * C + a * a * C * C + (y - a * S) * a * S)
            p = wrap_angle(p)
            if res < 1e-10 and abs(K) < l3 and not any(
                    abs(K - k) < 1e-7 and abs(p - q) < 1e-7 for k, q in roots):
                roots.append((K, p))
    return roots


@pytest.fixture(scope="module")
def paper_cusps():
    return find_cusps("alpha2=asin(1/6)")


def test_cusps_are_certified_and_narrow(paper_cusps):
    cs = paper_cusps["cusps"]
    assert paper_cusps["excluded_elsewhere"] and not paper_cusps["undecided"]
    # an independent float count: Newton on f' = f'' = 0 in (K, phi) from a grid of
    # starts, distinct roots with |K| < l3, two cusps (alpha3 = +-acos(K/l3)) each
    assert len(cs) == 2 * len(_float_cusp_roots(0.5, 1.0, 2.0, 3.0))
    for c in cs:
        for k in ("rho1", "alpha3", "phi"):
            lo, hi = c[k]
            assert lo <= hi and hi - lo < 1e-9
        assert c["triple_root"]
    # the slice is symmetric under alpha3 -> -alpha3
    a3 = sorted(c["alpha3"][0] for c in cs)
    assert np.allclose(a3, sorted(-c["alpha3"][1] for c in cs))


def test_three_dkp_solutions_meet_at_each_cusp(paper_cusps):
    g = Geometry()
    a2 = np.arcsin(1 / 6)
    for c in paper_cusps["cusps"]:
        rho1, a3, phi = (0.5 * (c[k][0] + c[k][1]) for k in ("rho1", "alpha3", "phi"))
        y, K = 3 * np.sin(a2), 3 * np.cos(a3)

        def f(p, d=0):
            h = 1e-4
            vals = [(K - 2 * np.cos(p + j * h)) ** 2 + (y - np.sin(p + j * h)) ** 2 - rho1 ** 2
                    for j in (-1, 0, 1)]
            return [vals[1], (vals[2] - vals[0]) / (2 * h),
                    (vals[2] - 2 * vals[1] + vals[0]) / h ** 2][d]
        assert abs(f(phi)) < 1e-9 and abs(f(phi, 1)) < 1e-6 and abs(f(phi, 2)) < 1e-4
        # around the cusp the DKP count takes both values 2 and 4
        t = np.linspace(0, 2 * np.pi, 64, endpoint=False)
        Q = np.column_stack([rho1 + 0.02 * np.cos(t), np.full(t.size, a2),
                             a3 + 0.02 * np.sin(t)])
        counts, _ = dkp(Q, geom=g)
        assert {2, 4} <= set(counts.tolist())


def test_cusps_project_onto_sp_and_sc(paper_cusps):
    """Paper IV.E: the cusps' projections lie where S_P = 0 meets S_C = 0."""
    bank, _ = kernel_polynomials(Geometry())
    for c in paper_cusps["cusps"]:
        P = tuple(c["phi"])
        X = ia.sub(tuple(c["K"]), ia.cos(P))          # x = K - b cos phi
        C, S = ia.cos(P), ia.sin(P)
        vlo = np.array([X[0], 0.5, C[0], S[0]])
        vhi = np.array([X[1], 0.5, C[1], S[1]])
        for f in (0, 1):
            rows = slice(bank.offsets[4 * f], bank.offsets[4 * f + 1])
            lo, hi = ia.poly_enclose(bank.exps[rows], bank.clo[rows], bank.chi[rows], vlo, vhi)
            assert lo <= 0.0 <= hi


def test_a_degenerate_slice_is_not_claimed_excluded():
    # y = 0: sin(phi) divides g1, the system has a degenerate zero on phi = 0;
    # the search must say it could not exclude, not report a certificate
    out = find_cusps("alpha2=0")
    assert out["excluded_elsewhere"] is False and out["undecided"]


def test_other_geometry_and_bad_slice():
    out = find_cusps("alpha2=1.2", Geometry(3, 3, 0.5, 1.5))
    assert out["excluded_elsewhere"] and len(out["cusps"]) % 2 == 0
    from certify.errors import InputError
    with pytest.raises(InputError):
        find_cusps("y=0.5")


def test_cusps_name_every_joint_and_pose_variable():
    """Each cusp gives [lo, hi] for rho1, alpha2, alpha3 and x, y, phi; y = l2 sin alpha2
    = 1/2 exactly in the paper's slice, x = K - b cos phi at the cusp."""
    import math
    from fractions import Fraction
    out = find_cusps("alpha2=asin(1/6)")
    for c in out["cusps"]:
        assert {"rho1", "alpha2", "alpha3", "x", "y", "phi"} <= set(c)
        assert Fraction(c["y"][0]) <= Fraction(1, 2) <= Fraction(c["y"][1])
        assert c["alpha2"][0] <= math.asin(1 / 6) <= c["alpha2"][1]
        k = 0.5 * (c["K"][0] + c["K"][1])
        p = 0.5 * (c["phi"][0] + c["phi"][1])
        assert c["x"][0] - 1e-9 <= k - math.cos(p) <= c["x"][1] + 1e-9


# --- non-dyadic geometries: every derived constant enclosed ------------------------
NON_DYADIC = [Geometry(3, 3, 0.1, 0.2), Geometry(2.9, 3.1, 0.7, 1.3), Geometry(3, 3, 1.1, 0.9)]


@pytest.mark.parametrize("geom", NON_DYADIC + [Geometry()], ids=str)
def test_derived_constants_enclose_their_exact_values(geom):
    from fractions import Fraction
    l2, l3, a, b = geom.as_fractions()
    c = a + b
    exact = dict(l2=l2, l3=l3, a=a, b=b, c=c, a2=a * a, c2=c * c, c2_a2=c * c - a * a)
    k = geom.enclosed
    for name, q in exact.items():
        lo, hi = getattr(k, name)
        assert Fraction(lo) <= q <= Fraction(hi), name
        # a float value is kept thin; any other is enclosed by nearby floats
        if Fraction(float(q)) == q:
            assert lo == hi == float(q), name
        else:
            assert lo < hi and hi - lo <= 4 * np.spacing(abs(float(q))), name


@pytest.mark.parametrize("geom", NON_DYADIC, ids=str)
def test_cusps_of_non_dyadic_geometries_hold_an_exact_zero(geom):
    # the exact system (a, b the geometry's rationals, y = l2 sin alpha2 as a ball)
    # evaluated with arb over each reported box must contain 0, and the float
    # Newton search must find exactly the cusps the certifier reports
    import flint
    out = find_cusps("alpha2=asin(1/6)", geom)
    assert out["excluded_elsewhere"] and out["cusps"]
    _, _, a, b = (flint.arb(flint.fmpq(q.numerator, q.denominator)) for q in geom.as_fractions())
    c = a + b
    y = flint.arb(geom.l2) * flint.arb(flint.fmpq(1, 6))
    for cusp in out["cusps"]:
        K = flint.arb.union(flint.arb(cusp["K"][0]), flint.arb(cusp["K"][1]))
        p = flint.arb.union(flint.arb(cusp["phi"][0]), flint.arb(cusp["phi"][1]))
        C, S = p.cos(), p.sin()
        g1 = (K - c * C) * c * S - (y - a * S) * a * C
        g2 = c * c * S * S + (K - c * C) * c * C + a * a * C * C + (y - a * S) * a * S
        assert g1.contains(0) and g2.contains(0)
        assert cusp["triple_root"]
    found = _float_cusp_roots(geom.l2 / 6, geom.a, geom.a + geom.b, geom.l3)
    assert 2 * len(found) == len(out["cusps"])


def test_a_loop_of_a_non_dyadic_geometry_changes_assembly_mode():
    from octree.loop import lift_loop
    out = lift_loop("alpha2=asin(1/6)", NON_DYADIC[1], steps=1500)
    assert out["certified"] and out["encircled_cusps"]
    assert out["assembly_mode_changed"] and not out["returns_to_start"]


def test_a_search_past_its_budget_says_what_it_left():
    out = find_cusps("alpha2=asin(1/6)", max_boxes=50)
    assert out["excluded_elsewhere"] is False
    assert any(u["reason"] == "box budget" and u["boxes"] > 0 for u in out["undecided"])

"""Claims files (certify.claims): the shipped ones hold, mutated ones fail with
evidence, malformed ones are refused in one line before any computation.

The literature's statements live in the claims files; these tests check the
package's verdicts on them and on mutations built here, and re-check every
witness point with plain Fraction arithmetic (not the package's evaluation).
"""
import json
import tomllib
from fractions import Fraction

import numpy as np
import pytest

from certify import claims as cl
from certify.errors import InputError
from certify.mechanism import load

SHIPPED = ("rpr2prr", "3rpr", "fivebar")
#: the 3-RPR's certified cusps of the slice rho1 = 17 take about 30 s: a slow test
SLOW_3RPR = {"cusps_rho1_17"}
#: the 3-RPR's claims on maps (a 3D map, a joint slice at depth 6): 15 s, slow too
SLOW_3RPR_MAPS = {"w_aspects", "two_solution_area_rho1_17"}
#: the map builders of the claims on maps, one per mechanism for the whole module
#: (they keep their maps: tests asking for one map share it)
_MAPPERS = {}


def mapper(name):
    from octree.claims import claim_mapper
    if name not in _MAPPERS:
        _MAPPERS[name] = claim_mapper(load(name))
    return _MAPPERS[name]


def shipped_text(name):
    return cl.shipped(name).read_text()


def write(tmp_path, text, name="c.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def by_id(results):
    return {r.id: r for r in results}


# --- Fraction evaluation, independent of flint's --------------------------------
def frac(q):
    return Fraction(int(q.p), int(q.q))


def value(poly, point):
    """A python-flint polynomial at ``{name: "p/q"}``, term by term in Fractions."""
    names = poly.context().names()
    pt = {n: Fraction(v) for n, v in point.items()}
    total = Fraction(0)
    for mon, cf in poly.terms():
        t = frac(cf)
        for n, e in zip(names, mon):
            if e:
                t *= pt.get(n, Fraction(0)) ** int(e)
        total += t
    return total


def on_line(poly, line, var):
    """A polynomial restricted to a rational line: Fraction coefficients in ``var``."""
    names = poly.context().names()
    pt = {n: Fraction(v) for n, v in line.items()}
    out = {}
    for mon, cf in poly.terms():
        t, k = frac(cf), 0
        for n, e in zip(names, mon):
            if n == var:
                k = int(e)
            elif e:
                t *= pt[n] ** int(e)
        out[k] = out.get(k, Fraction(0)) + t
    c = [out.get(i, Fraction(0)) for i in range(max(out) + 1)]
    while len(c) > 1 and c[-1] == 0:
        c.pop()
    return c                                 # lowest power first


def _ev(c, x):
    v = Fraction(0)
    for a in reversed(c):
        v = v * x + a
    return v


def _rem(a, b):
    a = list(a)
    while len(a) >= len(b) and any(a):
        k = a[-1] / b[-1]
        for i in range(len(b)):
            a[len(a) - len(b) + i] -= k * b[i]
        a.pop()
    while len(a) > 1 and a[-1] == 0:
        a.pop()
    return a or [Fraction(0)]


def sturm_roots(c, a, b):
    """Distinct real roots of ``c`` in ``(a, b]`` (Sturm's theorem, exact)."""
    assert any(c)
    seq = [c, [i * c[i] for i in range(1, len(c))] or [Fraction(0)]]
    while any(seq[-1]) and len(seq[-1]) > 1 or (len(seq[-1]) == 1 and seq[-1][0] != 0
                                                   and len(seq) < 2):
        r = _rem(seq[-2], seq[-1])
        if not any(r):
            break
        seq.append([-x for x in r])
    if len(seq[-1]) == 1 and seq[-1][0] == 0:
        seq.pop()

    def changes(x):
        vals = [v for v in (_ev(p, x) for p in seq) if v != 0]
        return sum(1 for u, v in zip(vals, vals[1:]) if (u > 0) != (v > 0))
    return changes(a) - changes(b)


def test_sturm_counter():
    # (x - 1)(x - 2)(x^2 + 1): two real roots, one in (0, 3/2]
    c = [Fraction(2), Fraction(-3), Fraction(3), Fraction(-3), Fraction(1)]
    assert sturm_roots(c, Fraction(0), Fraction(3)) == 2
    assert sturm_roots(c, Fraction(0), Fraction(3, 2)) == 1
    assert sturm_roots(c, Fraction(5, 2), Fraction(9)) == 0


# --- the shipped files -----------------------------------------------------------
@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_claims_are_true(name):
    doc = tomllib.loads(shipped_text(name))
    ids = [c["id"] for c in doc["claim"]
           if c["id"] not in (SLOW_3RPR | SLOW_3RPR_MAPS if name == "3rpr" else set())]
    res = cl.verify_claims(name, name, select=ids, mapper=mapper(name))
    assert [r.id for r in res] == ids
    bad = [r.line() for r in res if r.verdict is not True]
    assert not bad, bad
    for r in res:
        assert r.status == "true" and "\n" not in r.line()
        json.dumps(r.as_json())          # JSON-able evidence
    # every claim names its source
    assert all(c["source"].strip() for c in doc["claim"])


@pytest.mark.slow
def test_3rpr_claims_on_maps_are_true():
    res = by_id(cl.verify_claims("3rpr", "3rpr", select=SLOW_3RPR_MAPS,
                                 mapper=mapper("3rpr")))
    assert all(r.verdict is True for r in res.values()), [r.line() for r in res.values()]
    assert res["w_aspects"].evidence["proved_at_least"] >= 2
    enc = res["two_solution_area_rho1_17"].evidence["enclosure"]
    assert enc["lower"] <= enc["fast_map_measure_not_proved"] <= enc["upper"]


@pytest.mark.slow
def test_3rpr_cusp_claim_is_true():
    (r,) = cl.verify_claims("3rpr", "3rpr", select=SLOW_3RPR)
    assert r.verdict is True, r.line()
    assert r.evidence["excluded_elsewhere"] and r.evidence["cusps"] == 6


def test_claims_of_another_geometry_are_not_applicable_never_true():
    m = load("rpr2prr").with_params({"l2": "5/2", "a": "1/2"})
    res = by_id(cl.verify_claims(m, "rpr2prr", select=["eq11", "S_C", "S_P", "pi_W_S_s"]))
    for k in ("eq11", "S_C", "pi_W_S_s"):
        assert res[k].verdict is None and res[k].status == "not applicable"
        assert res[k].line().startswith("N/A")
    assert res["S_P"].verdict is True        # symbolic in a, b: holds for every geometry


def test_an_unproved_upper_bound_is_undecided(tmp_path):
    old = 'relation = "equal"\nscope = "finite"\nvalue = 4\npoint'
    assert old in shipped_text("rpr2prr")
    text = shipped_text("rpr2prr").replace(
        old, 'relation = "at_most"\nscope = "finite"\nvalue = 3\npoint', 1)
    # with the point: 4 certified solutions refute "at most 3"
    r = by_id(cl.verify_claims("rpr2prr", write(tmp_path, text),
                               select=["max_assembly_modes"]))["max_assembly_modes"]
    assert r.verdict is False and r.evidence["solutions_at_point"] == 4
    # without one, the degree bound 4 neither proves nor refutes it
    text = text.replace('point = { rho1 = "17/10", alpha2 = { tan_half = "-1/10" }, '
                        'alpha3 = { tan_half = "-9/10" } }\n', "", 1)
    r = by_id(cl.verify_claims("rpr2prr", write(tmp_path, text),
                               select=["max_assembly_modes"]))["max_assembly_modes"]
    assert r.verdict is None and r.status == "undecided" and r.evidence["bound"] == 4


def test_the_degree_bound_is_never_true_for_every_joint_point(tmp_path):
    """At most N is proved where the solutions are finitely many (scope
    "finite"), not at every joint point: the five-bar at B1 = B2 has a circle
    of solutions, so a TRUE for scope "every" would be wrong."""
    text = shipped_text("fivebar")
    old = 'relation = "equal"\nscope = "finite"\nvalue = 2'
    assert old in text
    for rel in ("equal", "at_most"):
        t = text.replace(old, f'relation = "{rel}"\nscope = "every"\nvalue = 2', 1)
        r = by_id(cl.verify_claims("fivebar", write(tmp_path, t),
                                   select=["max_assembly_modes"]))["max_assembly_modes"]
        assert r.verdict is None and r.status == "undecided", r.line()
        assert r.evidence["bound"] == 2 and "not proved for every joint point" in r.detail
        # the default scope is "every"
        t = text.replace(old, f'relation = "{rel}"\nvalue = 2', 1)
        r = by_id(cl.verify_claims("fivebar", write(tmp_path, t),
                                   select=["max_assembly_modes"]))["max_assembly_modes"]
        assert r.verdict is None and r.evidence["scope"] == "every"
    # scope "finite", at most: TRUE from the bound, without a point
    t = text.replace(old, 'relation = "at_most"\nscope = "finite"\nvalue = 2', 1)
    r = by_id(cl.verify_claims("fivebar", write(tmp_path, t),
                               select=["max_assembly_modes"]))["max_assembly_modes"]
    assert r.verdict is True and "where they are finitely many" in r.detail
    # the joint point B1 = B2 = (0, 3/5): cos theta1 = 4/5, sin = 3/5, cos theta2 = -4/5,
    # sin = 3/5; three distinct exact solutions (of infinitely many), in Fractions
    m = load("fivebar")
    pv = m.param_values
    d, l1, l2 = pv["d"], pv["l1"], pv["l2"]
    c1, s1, c2, s2 = Fraction(4, 5), Fraction(3, 5), Fraction(-4, 5), Fraction(3, 5)
    b1 = (-d + l1 * c1, l1 * s1)
    b2 = (d + l1 * c2, l1 * s2)
    assert b1 == b2
    sols = [(b1[0] + l2 * cu, b1[1] + l2 * su) for cu, su in
            ((1, 0), (0, 1), (Fraction(3, 5), Fraction(4, 5)))]
    for x, y in sols:
        assert (x + d - l1 * c1) ** 2 + (y - l1 * s1) ** 2 - l2 ** 2 == 0
        assert (x - d - l1 * c2) ** 2 + (y - l1 * s2) ** 2 - l2 ** 2 == 0
    assert len(set(sols)) == 3 > 2
    # the package does not certify a count there (not finitely many)
    text2 = text.replace('point = { theta1 = { tan_half = "13/10" }, theta2 = { tan_half = '
                         '"-17/10" } }', 'point = { theta1 = { cos = "4/5", sin = "3/5" }, '
                         'theta2 = { cos = "-4/5", sin = "3/5" } }', 1)
    assert text2 != text
    r = by_id(cl.verify_claims("fivebar", write(tmp_path, text2),
                               select=["dkp_count_2"]))["dkp_count_2"]
    assert r.verdict is not True


def test_an_incomplete_count_is_never_true(tmp_path, monkeypatch):
    """Where the reduced polynomial's joint content vanishes, the certified
    solutions are a lower bound: equal to the claim is UNDECIDED, above it FALSE."""
    monkeypatch.setattr(cl, "_content_nonzero", lambda der, point: False)
    res = by_id(cl.verify_claims("rpr2prr", "rpr2prr", select=["dkp_count_2",
                                                                "max_assembly_modes"]))
    assert res["dkp_count_2"].verdict is None and "content" in res["dkp_count_2"].detail
    assert res["max_assembly_modes"].verdict is None
    r = mutated(tmp_path, "rpr2prr", 'kind = "dkp_count"\nvalue = 2', 'kind = "dkp_count"\nvalue = 1',
                "dkp_count_2")
    assert r.verdict is False and r.evidence["solutions"] == 2
    # the shipped points do have complete counts
    monkeypatch.undo()
    m = load("rpr2prr")
    der = cl.Derived(m, cl.Algebra(m, {}, "t"))
    c, _, _ = cl._joint_point(m, {"rho1": "3", "alpha2": {"tan_half": "1/10"},
                                  "alpha3": {"tan_half": "2/5"}}, "t")
    assert cl._content_nonzero(der, c) is True


def test_same_zero_set_without_a_real_witness_is_undecided(tmp_path):
    """det A times x^2 + y^2 + 1 has the same real zero set as det A, another
    complex one: no real witness exists, so the verdict is UNDECIDED, not FALSE."""
    text = HEAD + GOOD.replace('relation = "equal"', 'relation = "same_zero_set"').replace(
        '"y*c - 2*x*sin(phi) + sin(phi)*c"', '"(y*c - 2*x*sin(phi) + sin(phi)*c)*(x^2 + y^2 + 1)"')
    r = by_id(cl.verify_claims("rpr2prr", write(tmp_path, text)))["ok"]
    assert r.verdict is None and r.status == "undecided", r.line()
    assert "witness" not in r.evidence
    # and the factor alone: TRUE (same squarefree part)
    text = HEAD + GOOD.replace('relation = "equal"', 'relation = "same_zero_set"')
    assert by_id(cl.verify_claims("rpr2prr", write(tmp_path, text)))["ok"].verdict is True


# --- mutations: each false, with evidence --------------------------------------
def mutated(tmp_path, name, old, new, cid):
    text = shipped_text(name)
    assert old in text, old
    res = by_id(cl.verify_claims(name, write(tmp_path, text.replace(old, new, 1)),
                                 select=[cid]))
    return res[cid]


def check_ratio_witness(r):
    """The witness points separate claimed and derived: p(a) q(b) != p(b) q(a)."""
    w = r.evidence["witness"]
    a, b = w["points"]
    p, q = r.claimed, r.derived
    assert value(p, a) * value(q, b) != value(p, b) * value(q, a)
    assert [str(value(p, a)), str(value(p, b))] == [str(Fraction(v)) for v in w["claimed"]]


@pytest.mark.parametrize("old,new", [
    ("- 7168", "+ 7168"),                                    # a sign flipped
    ("558*C3**2*C2**2", "559*C3**2*C2**2"),                  # a coefficient off by 1
    ("(36*C2**2 - 32 - 9*C3**2)**2", "(36*C2**2 - 32 - 9*C3**2)**3"),   # an exponent
])
def test_a_mutated_eq11_is_false_with_witness_points(tmp_path, old, new):
    r = mutated(tmp_path, "rpr2prr", old, new, "eq11")
    assert r.verdict is False and r.status == "false"
    assert r.evidence["remainder_terms"] > 0
    check_ratio_witness(r)


def test_a_mutated_s_c_is_false_with_witness_points(tmp_path):
    r = mutated(tmp_path, "rpr2prr", "184*x*c", "185*x*c", "S_C")
    assert r.verdict is False
    check_ratio_witness(r)


def test_a_wrong_constant_is_false(tmp_path):
    r = mutated(tmp_path, "rpr2prr", 'constant = "1"', 'constant = "2"',
                "det_A_is_minus_df_dphi")
    assert r.verdict is False and r.evidence["constant"] == "1"
    w = r.evidence["witness"]
    (a,) = w["points"]
    assert value(r.claimed, a) != 2 * value(r.derived, a)


def test_a_factor_that_does_not_divide_leaves_a_remainder(tmp_path):
    r = mutated(tmp_path, "rpr2prr", "a*b*s*c)^2", "a*b*s*c)^3", "S_P_squared_divides")
    assert r.verdict is False and r.evidence["remainder_terms"] > 0
    # S_P^2 does divide it: the same claim as shipped
    r = by_id(cl.verify_claims("rpr2prr", "rpr2prr",
                               select=["S_P_squared_divides"]))["S_P_squared_divides"]
    assert r.verdict is True


def test_a_wrong_factorisation_is_false(tmp_path):
    r = mutated(tmp_path, "rpr2prr", '["y*c - 2*x*s + s*c", 2]', '["y*c - 2*x*s + s*c", 1]',
                "fact3_factorisation")
    assert r.verdict is False
    check_ratio_witness(r)


def test_a_wrong_set_is_false(tmp_path):
    r = mutated(tmp_path, "rpr2prr", '"y + 3", ', '"y + 4", ', "pi_W_S_s")
    assert r.verdict is False and r.evidence["claimed_without_partner"] == [2]


@pytest.mark.parametrize("name,old,new,cid", [
    ("rpr2prr", "value = 4\npoint", "value = 5\npoint", "max_assembly_modes"),
    ("rpr2prr", 'kind = "dkp_count"\nvalue = 2', 'kind = "dkp_count"\nvalue = 4', "dkp_count_2"),
    ("rpr2prr", "det_a_positive = 1", "det_a_positive = 2", "dkp_count_2"),
    ("rpr2prr", 'kind = "working_modes"\nvalue = 4', 'kind = "working_modes"\nvalue = 2',
     "working_modes"),
    ("rpr2prr", 'slice = "alpha2=asin(1/6)"\nvalue = 4', 'slice = "alpha2=asin(1/6)"\nvalue = 3',
     "cusps_fig7"),
    ("rpr2prr", 'variable = "t"\nvalue = 4', 'variable = "t"\nvalue = 5', "dkp_degree"),
    ("3rpr", 'value = 4\npoint = { rho1 = "17", rho2 = "20"',
     'value = 6\npoint = { rho1 = "17", rho2 = "20"', "dkp_count_4"),
    ("3rpr", 'variables = ["rho1", "rho2", "rho3"]', 'variables = ["rho1", "x"]',
     "parallel_singularities_pose_only"),
    ("fivebar", 'relation = "equal"\nscope = "finite"\nvalue = 2',
     'relation = "at_most"\nscope = "finite"\nvalue = 1', "max_assembly_modes"),
    ("3rpr", 'scope = "finite"\nvalue = 6', 'scope = "finite"\nvalue = 7', "max_assembly_modes"),
    ("fivebar", 'kind = "cusps"\nvalue = 0', 'kind = "cusps"\nvalue = 1', "no_cusp"),
])
def test_a_wrong_count_is_false(tmp_path, name, old, new, cid):
    r = mutated(tmp_path, name, old, new, cid)
    assert r.verdict is False and r.status == "false", r.line()
    assert r.line().startswith("FALSE") and r.evidence


def test_same_zero_set_and_its_line_witness(tmp_path):
    text = shipped_text("rpr2prr") + '''
[[claim]]
id = "eq11_squared"
source = "test"
kind = "dkp_discriminant"
relation = "same_zero_set"
polynomial = "(PLACEHOLDER)^2"
'''
    eq11 = tomllib.loads(shipped_text("rpr2prr"))
    e11 = {c["id"]: c for c in eq11["claim"]}["eq11"]["polynomial"]
    good = text.replace("PLACEHOLDER", " ".join(e11.split()))
    r = by_id(cl.verify_claims("rpr2prr", write(tmp_path, good),
                               select=["eq11_squared"]))["eq11_squared"]
    assert r.verdict is True                 # a square has the same zero set
    assert by_id(cl.verify_claims("rpr2prr", write(tmp_path, good.replace(
        'relation = "same_zero_set"\npolynomial = "(', 'relation = "equal"\npolynomial = "(')),
        select=["eq11_squared"]))["eq11_squared"].verdict is False
    bad = text.replace("PLACEHOLDER", " ".join(e11.replace("- 7168", "- 7000").split()))
    r = by_id(cl.verify_claims("rpr2prr", write(tmp_path, bad),
                               select=["eq11_squared"]))["eq11_squared"]
    assert r.verdict is False
    w = r.evidence["witness"]
    f = cl.Algebra(load("rpr2prr"), {}, "t")     # to rebuild the factor's ring only
    # the factor (claimed or derived) changes sign on the interval of the line;
    # the other polynomial keeps one non-zero sign at both ends
    of = r.evidence["factor"]["of"]
    side, other = (r.claimed, r.derived) if of == "claimed" else (r.derived, r.claimed)
    fac = r.factor
    lo, hi = (dict(w["line"], **{w["variable"]: x}) for x in w["interval"])
    assert value(fac, lo) * value(fac, hi) < 0
    assert value(other, lo) * value(other, hi) > 0
    # and the other has no root at all in [lo, hi] (Sturm, in Fractions)
    a, b = (Fraction(x) for x in w["interval"])
    assert sturm_roots(on_line(other, w["line"], w["variable"]), a, b) == 0
    # the factor is a factor of its side (exact division), and not of the other
    assert divmod(side, fac)[1].is_zero() and not divmod(other, fac)[1].is_zero()
    assert f.C.names() == fac.context().names()


# --- malformed files: one line, before any computation --------------------------
HEAD = 'mechanism = "rpr2prr"\n[variables]\nc = "cos(phi)"\n'
GOOD = '[[claim]]\nid = "ok"\nsource = "IV.B"\nkind = "det_a"\nrelation = "equal"\n' \
       'polynomial = "y*c - 2*x*sin(phi) + sin(phi)*c"\n'


def _refused_in_one_line(tmp_path, monkeypatch, claim, words):
    """The claim after a good one: refused in one line naming the file and
    ``words``, before anything is computed (the whole file is validated first)."""
    monkeypatch.setattr(cl, "check", lambda *a: pytest.fail("computed before validation"))
    p = write(tmp_path, HEAD + GOOD + claim)
    with pytest.raises(InputError) as e:
        cl.verify_claims("rpr2prr", p)
    msg = str(e.value)
    assert "\n" not in msg and str(p) in msg
    for w in words:
        assert w in msg, msg


@pytest.mark.parametrize("claim,words", [
    ('[[claim]]\nid = "k"\nsource = "s"\nkind = "dkp_polynomial"\n', ["'k'", "unknown kind"]),
    ('[[claim]]\nid = "k"\nsource = "s"\nkind = "det_a"\nrelation = "equal"\n'
     'polynomial = "x +* y"\n', ["'k'", "cannot read"]),
    ('[[claim]]\nid = "k"\nsource = "s"\nkind = "det_a"\nrelation = "equal"\n'
     'polynomial = "x + z"\n', ["'k'", "unknown name 'z'"]),
    ('[[claim]]\nid = "k"\nsource = "s"\nkind = "det_a"\nrelation = "equal"\n'
     'polynomial = """\nx +\n  phi\n"""\n', ["'k'", "angle 'phi'"]),
    ('[[claim]]\nid = "k"\nkind = "det_a"\nrelation = "equal"\npolynomial = "x"\n',
     ["'k'", "missing field 'source'"]),
    ('[[claim]]\nid = "k"\nsource = "s"\nkind = "det_a"\nrelation = "equal"\n',
     ["'k'", "missing field 'polynomial'"]),
    ('[[claim]]\nid = "k"\nsource = "s"\nkind = "det_a"\nrelation = "equal"\n'
     'polynomal = "x"\n', ["'k'", "unknown field(s) polynomal"]),
    ('[[claim]]\nid = "k"\nsource = "s"\nkind = "det_a"\nrelation = "is"\npolynomial = "x"\n',
     ["'k'", "relation"]),
    ('[[claim]]\nid = "k"\nsource = "s"\nkind = "dkp_count"\nvalue = 2\n'
     'point = { rho1 = "1", alpha2 = { tan_half = "0" } }\n', ["'k'", "every joint"]),
    ('[[claim]]\nid = "k"\nsource = "s"\nkind = "dkp_count"\nvalue = 2\n'
     'point = { rho1 = "1", alpha2 = { cos = "1/2", sin = "1/2" }, '
     'alpha3 = { tan_half = "0" } }\n', ["'k'", "cos^2 + sin^2"]),
    ('[[claim]]\nid = "k"\nsource = "s"\nkind = "dkp_count"\nvalue = -1\n'
     'point = { rho1 = "1", alpha2 = { tan_half = "0" }, alpha3 = { tan_half = "0" } }\n',
     ["'k'", "whole number"]),
    ('[[claim]]\nid = "k"\nsource = "s"\nkind = "cusps"\nvalue = 1\nslice = "y=1"\n',
     ["'k'", "slice"]),
    ('[[claim]]\nid = "k"\nsource = "s"\nkind = "det_a"\nrelation = "equal"\n'
     'polynomial = "x"\nstated_for = { l9 = "3" }\n', ["'k'", "l9"]),
    ('[[claim]]\nid = "k"\nsource = "s"\nkind = "dkp"\nrelation = "equal"\n'
     'form = "tan-half"\npolynomial = "c*rho1"\n', ["'k'", "tan-half"]),
    ('[[claim]]\nid = "ok"\nsource = "s"\nkind = "working_modes"\nvalue = 4\n',
     ["'ok'", "twice"]),
    ('[[claim]]\nid = "k"\nsource = "s"\nkind = "max_assembly_modes"\nvalue = 4\n'
     'scope = "generic"\n', ["'k'", "scope"]),
])
def test_a_malformed_claim_is_one_line_naming_it(tmp_path, monkeypatch, claim, words):
    _refused_in_one_line(tmp_path, monkeypatch, claim, words)


@pytest.mark.parametrize("text,words", [
    ('mechanism = "3rpr"\n' + GOOD, ["'3rpr'"]),
    ("[[claim]\n", ["not valid TOML"]),
    ('mechanism = "rpr2prr"\n', ["no claims"]),
    ('[variables]\nx = "cos(phi)"\n' + GOOD, ["x"]),
    ('[variables]\nT = "tan(rho1/2)"\n' + GOOD, ["not an angle"]),
    ('claims = 1\n' + GOOD, ["unknown key"]),
])
def test_a_malformed_file_is_one_line(tmp_path, text, words):
    with pytest.raises(InputError) as e:
        cl.verify_claims("rpr2prr", write(tmp_path, text))
    assert "\n" not in str(e.value)
    for w in words:
        assert w in str(e.value)


def test_a_missing_file_or_mechanism_is_input_error(tmp_path):
    with pytest.raises(InputError):
        cl.verify_claims("rpr2prr", tmp_path / "none.toml")
    with pytest.raises(InputError):
        cl.verify_claims("no_such_mechanism", "rpr2prr")


# --- the canonical form -----------------------------------------------------------
def test_trig_and_tan_half_forms_agree():
    alg = cl.Algebra(load("rpr2prr"), {"t": "tan(phi/2)"}, "test")
    trig = alg.canon(alg.parse("x*cos(phi) + sin(phi)^2 + cos(phi)^2", "p"))
    tan = alg.canon(alg.parse("x*(1 - t^2) + (1 + t^2)", "p"))
    assert trig == tan                      # cos^2 + sin^2 = 1 is understood
    # and a sign is kept: at t = 1/2, cos = 3/5, sin = 4/5
    assert value(trig, {"x": "1", "t_phi": "1/2"}) * Fraction(4, 5) ** 0 > 0


# --- udom verify: the command's exit statuses -------------------------------------
def test_udom_verify_exit_statuses(tmp_path, capsys):
    from octree.cli import main
    assert main(["verify", "--mechanism", "fivebar", "--claims", "fivebar", "--quiet"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[-1].endswith(f"of {len(out) - 1}") and all(
        line.startswith("TRUE") for line in out[:-1])
    # a wrong count: exit 1, the claim FALSE with what was found
    wrong = shipped_text("fivebar").replace("value = 4", "value = 3", 1)
    assert wrong != shipped_text("fivebar")
    p = write(tmp_path, wrong)
    assert main(["verify", "--mechanism", "fivebar", "--claims", str(p), "--json",
                 "--quiet"]) == 1
    doc = json.loads(capsys.readouterr().out)
    bad = [c for c in doc["claims"] if c["verdict"] is False]
    assert not doc["passed"] and [c["id"] for c in bad] == ["working_modes"]
    # a malformed file: one line on stderr, exit 2, before any computation
    p = write(tmp_path, "[[claim]]\nid = 'x'\nsource = 's'\nkind = 'no_such_kind'\n", "m.toml")
    assert main(["verify", "--mechanism", "fivebar", "--claims", str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "x" in err[0]


# --- claims on maps: W-aspects, uniqueness domains, a label's measure ----------------
MAPS_HEAD = 'mechanism = "rpr2prr"\n'
WA = ('[[claim]]\nid = "wa"\nsource = "IV.D"\nkind = "w_aspects"\nrelation = "at_least"\n'
      'value = 2\nslice = "y=0.5"\ndepth = 8\n')
AREA = ('[[claim]]\nid = "area"\nsource = "ours"\nkind = "region_measure"\n'
        'space = "workspace"\nslice = "y=0.5"\nlabel = { reachable = true, sp_sign = 1 }\n'
        'value = "6*pi"\ntolerance = 0.2\ndepth = 10\n')
POINTS = ('point = [{ rho1 = "17/10", alpha2 = { tan_half = "-1/10" }, '
          'alpha3 = { tan_half = "-9/10" } },\n'
          '  { rho1 = "17/10", alpha2 = { tan_half = "-10" }, alpha3 = { tan_half = "-9/10" } },\n'
          '  { rho1 = "17/10", alpha2 = { tan_half = "-1/10" }, alpha3 = { tan_half = "9/10" } },\n'
          '  { rho1 = "17/10", alpha2 = { tan_half = "-10" }, alpha3 = { tan_half = "9/10" } }]\n')
UD = ('[[claim]]\nid = "ud"\nsource = "Fig. 9"\nkind = "uniqueness_domains"\n'
      'relation = "at_least"\nvalue = 4\n' + POINTS)


def run_maps(tmp_path, text, name="rpr2prr", with_mapper=True):
    return by_id(cl.verify_claims(name, write(tmp_path, text),
                                  mapper=mapper(name) if with_mapper else None))


def test_each_kind_on_maps_is_true_on_the_shipped_claims():
    res = by_id(cl.verify_claims("rpr2prr", "rpr2prr", mapper=mapper("rpr2prr"),
                                 select=["w_aspects", "uniqueness_domains", "region_measure"]))
    assert {r.kind for r in res.values()} == {"w_aspects", "uniqueness_domains",
                                              "region_measure"}
    assert all(r.verdict is True for r in res.values()), [r.line() for r in res.values()]
    wa = res["w_aspects_y05"].evidence
    assert wa["proved_at_least"] == 2 and "one map" in wa["modes_note"]
    (row,) = wa["per_mode"]
    assert row["by_sign"] == {"1": 1, "-1": 1}
    # two methods agree: the fast map's aspects (joined pieces) and the proved bound
    assert row["fast_map_not_proved"]["w_aspects"] == wa["proved_at_least"]
    ud = res["uniqueness_domains_fig9"].evidence
    # the certified solutions of each mode at one joint point (one bound per mode) and
    # the fast map's uniqueness domains (basic regions with disjoint images) agree
    (bound,) = set(ud["proved_at_least"].values())
    assert ud["fast_map_not_proved"] == {"every mode": bound}
    enc = res["aspect_area_y05"].evidence["enclosure"]
    assert enc["lower"] <= 6 * 3.141592653589793 <= enc["upper"]
    assert enc["upper"] - enc["lower"] < 0.4
    for r in res.values():
        json.dumps(r.as_json())
        assert "\n" not in r.line()


@pytest.mark.parametrize("old,new,verdict", [
    # at least 3: the bound 2 neither proves nor refutes it
    ("value = 2\nslice", "value = 3\nslice", None),
    # exactly 2: no upper bound is proved
    ('relation = "at_least"\nvalue = 2', 'relation = "equal"\nvalue = 2', None),
    # exactly 1: two are proved
    ('relation = "at_least"\nvalue = 2', 'relation = "equal"\nvalue = 1', False),
])
def test_a_mutated_w_aspects_claim(tmp_path, old, new, verdict):
    assert old in WA
    r = run_maps(tmp_path, MAPS_HEAD + WA.replace(old, new))["wa"]
    assert r.verdict is verdict, r.line()
    assert r.evidence["proved_at_least"] == 2
    if verdict is None and "equal" in new:
        assert "no upper bound is proved" in r.detail


@pytest.mark.parametrize("old,new,verdict", [
    ("value = 4", "value = 5", None),                        # at least 5: not proved
    ('relation = "at_least"\nvalue = 4', 'relation = "equal"\nvalue = 4', None),
    ('relation = "at_least"\nvalue = 4', 'relation = "equal"\nvalue = 3', False),
    # one working mode named: its point alone proves it
    ("value = 4\n", "value = 4\nmode = [1, 1]\n", True),
])
def test_a_mutated_uniqueness_domains_claim(tmp_path, old, new, verdict):
    r = run_maps(tmp_path, MAPS_HEAD + UD.replace(old, new, 1), with_mapper=False)["ud"]
    assert r.verdict is verdict, r.line()


def test_uniqueness_domains_per_mode_need_a_point_in_every_mode(tmp_path):
    # the first point alone: four solutions of the mode [1, -1], none of the others
    one = UD.split("point = [")[0] + POINTS.split(",\n")[0].replace("point = [", "point = ") \
        + "\n"
    r = run_maps(tmp_path, MAPS_HEAD + one, with_mapper=False)["ud"]
    assert r.verdict is None and r.evidence["proved_at_least"] == {
        "[1, -1]": 4, "[1, 1]": 0, "[-1, -1]": 0, "[-1, 1]": 0}
    r = run_maps(tmp_path, MAPS_HEAD + one.replace("value = 4\n", "value = 4\nmode = [1, -1]\n"),
                 with_mapper=False)["ud"]
    assert r.verdict is True


def test_the_solutions_modes_are_the_joint_points_modes():
    """Two readings of a working mode agree: each exact solution's (its legs'
    dF/dq) and the joint point's (exact, where the mode is a function of the joints)."""
    from certify.generic_exact import exact_mechanism
    m = load("rpr2prr")
    der = cl.Derived(m, cl.Algebra(m, {}, "t"))
    em = exact_mechanism(m)
    for spec in tomllib.loads("point = [" + POINTS.split("point = [", 1)[1])["point"]:
        ring, _, _ = cl._joint_point(m, spec, "t")
        sols = em.solutions(ring)
        assert len(sols) == 4
        assert {cl._solution_mode(der.d, s) for s in sols} == {em.joint_modes(ring)}


@pytest.mark.parametrize("old,new,verdict", [
    ('value = "6*pi"', 'value = "6*pi + 1"', False),         # the value off
    ("tolerance = 0.2", "tolerance = 0.01", None),           # a tolerance too tight
    ("sp_sign = 1 }", "sp_sign = 1, dkp = 4 }", False),      # a wrong label
])
def test_a_mutated_region_measure_claim(tmp_path, old, new, verdict):
    assert old in AREA
    r = run_maps(tmp_path, MAPS_HEAD + AREA.replace(old, new))["area"]
    assert r.verdict is verdict, r.line()
    enc = r.evidence["enclosure"]
    assert enc["lower"] < enc["upper"] and "[" in r.detail


def test_refinement_levels_narrow_a_measure(tmp_path):
    coarse = AREA.replace("depth = 10", "depth = 8").replace("tolerance = 0.2", "tolerance = 0.3")
    fine = coarse.replace('id = "area"', 'id = "fine"').replace("depth = 8", "depth = 8\nlevels = 2")
    res = run_maps(tmp_path, MAPS_HEAD + coarse + fine)
    a, b = res["area"].evidence["enclosure"], res["fine"].evidence["enclosure"]
    assert res["area"].verdict is None and res["fine"].verdict is True
    assert a["lower"] <= b["lower"] <= b["upper"] <= a["upper"]
    assert "refined 2 level(s)" in res["fine"].detail


def test_claims_on_maps_without_a_mapper_are_undecided(tmp_path):
    res = run_maps(tmp_path, MAPS_HEAD + WA + AREA, with_mapper=False)
    for r in res.values():
        assert r.verdict is None and r.status == "undecided"
        assert "no map builder was given" in r.detail and "\n" not in r.line()


def test_the_measure_enclosure_holds_the_fast_maps_region_measure():
    """Two methods: octree's label regions (and unresolved pieces) of a label,
    summed, lie in certify's proved enclosure of the label's measure."""
    from certify.bounds import matches, measure_enclosure
    from certify.maps import certify_map
    from octree.regions import label_regions
    for name, space, sl, depth, label in (
            ("rpr2prr", "workspace", "y=0.5", 8, {"sp_sign": 1, "dkp": 4}),
            ("rpr2prr", "workspace", "y=0.5", 8, {"dkp": 2}),
            ("fivebar", "joint", None, 7, {"dkp": 2})):
        m, _ = mapper(name)(space, sl, depth)
        lr = label_regions(m)
        fast = sum(r.measure for r in lr.regions if matches(r.label, True, label)[0]) \
            + sum(u["measure"] for u in lr.unresolved if matches(u["label"], True, label)[0])
        enc = measure_enclosure(m, certify_map(m), label)
        assert enc.lower <= fast <= enc.upper, (name, label, enc, fast)
        assert fast == pytest.approx(enc.fast)
        assert enc.upper - enc.lower < 0.1 * enc.domain


# a synthetic map and certificate: the W-aspect bound's pieces
class _Region:
    def __init__(self, periodic):
        self.space, self.ndim, self.periodic = 0, 2, periodic
        self.lo, self.hi = np.zeros(2), np.ones(2)


class _Map:
    def __init__(self, signs_grid, periodic=(False, False)):
        n = signs_grid.shape[0]
        self.region = _Region(periodic)
        cells = [(i, j) for i in range(n) for j in range(n)]
        self.coords = np.array(cells, dtype=np.int64)
        self.level = np.full(len(cells), int(np.log2(n)), dtype=np.int8)
        self.label = np.full(len(cells), -1, dtype=np.int16)
        self.n_leaves = len(cells)
        # (reach, sign of det A): 2 = proved +, -2 proved -, -1 unreachable, 0 open
        g = [signs_grid[i, j] for i, j in cells]
        self.signs = np.array([(1, 1) if v == 2 else (1, -1) if v == -2 else
                               (-1, 0) if v == -1 else (0, 0) for v in g], dtype=np.int8)


class _Cert:
    def __init__(self, m):
        self.signs = m.signs
        self.status = np.zeros(m.n_leaves, dtype=np.int8)


@pytest.mark.parametrize("grid,periodic,want", [
    # two + pieces apart: a column of proved - between them, and the edges
    ([[2, -2, 2], [2, -2, 2], [2, -2, 2]], (False, False), {1: 2, -1: 1}),
    # the column between them not proved: one piece (they may join there)
    ([[2, 0, 2], [2, -2, 2], [2, -2, 2]], (False, False), {1: 1, -1: 1}),
    # glued across a periodic axis (axis 1): the two + columns meet at the cut
    ([[2, -2, 2], [2, -2, 2], [2, -2, 2]], (False, True), {1: 1, -1: 1}),
    # two + leaves touching at a corner only, the other two open: one piece
    ([[2, 0, -1], [0, 2, -1], [-1, -1, -1]], (False, False), {1: 1, -1: 0}),
    # ... and with the other two proved -: still one (closed boxes share the corner)
    ([[2, -2, -1], [-2, 2, -1], [-1, -1, -1]], (False, False), {1: 1, -1: 1}),
])
def test_w_aspect_pieces_apart_on_a_synthetic_map(grid, periodic, want):
    from certify.bounds import w_aspect_bound
    g = np.array(grid)
    n = 4                                       # the leaves tile a 4 x 4 grid
    full = np.full((n, n), -1)
    full[:3, :3] = g
    if periodic[1]:
        full = np.full((n, n), -1)
        full[:3, :3] = g
        full[3, :] = -1
        full[:, 3] = full[:, 2]                  # the column at the cut, + again
    m = _Map(full, periodic)
    b = w_aspect_bound(m, _Cert(m), m.signs)
    assert b.by_sign == want and b.lower == sum(want.values()) and b.signs_present == \
        sum(v > 0 for v in want.values())


def test_a_w_aspect_bound_without_the_seam_counts_signs_only():
    from certify.bounds import w_aspect_bound
    m = _Map(np.array([[2, -2, 2, -1], [2, -2, 2, -1], [2, -2, 2, -1], [-1, -1, -1, -1]]),
             (False, True))
    b = w_aspect_bound(m, _Cert(m))
    assert b.method == "signs present" and b.lower == 2


# malformed claims on maps: one line naming the claim, exit 2 from the CLI
@pytest.mark.parametrize("claim,words", [
    (AREA.replace('space = "workspace"', 'space = "pose"'), ["'area'", "space"]),
    (AREA.replace("sp_sign = 1 }", "sp_sgn = 1 }"), ["'area'", "sp_sgn", "not a field"]),
    (AREA.replace("sp_sign = 1 }", "sp_sign = 2 }"), ["'area'", "sp_sign", "1 or -1"]),
    (AREA.replace("reachable = true, sp_sign = 1", "reachable = false, sp_sign = 1"),
     ["'area'", "unreachable"]),
    (AREA.replace("tolerance = 0.2", "tolerance = -1"), ["'area'", "tolerance"]),
    (AREA.replace("tolerance = 0.2\n", ""), ["'area'", "missing field 'tolerance'"]),
    (AREA.replace('value = "6*pi"', 'value = "6*tau"'), ["'area'", "value"]),
    (AREA.replace("depth = 10", "depth = 40"), ["'area'", "depth"]),
    (AREA.replace('slice = "y=0.5"', 'slice = "rho1=1"'), ["'area'", "cannot slice"]),
    (AREA.replace('space = "workspace"', 'space = "joint"').replace(
        'slice = "y=0.5"', 'slice = "rho1=1"').replace(
        "reachable = true, sp_sign = 1", "mode = [1]"), ["'area'", "mode", "2 signs"]),
    (WA.replace("depth = 8", "depth = 8\nlevels = 9"), ["'wa'", "levels"]),
    (WA.replace("depth = 8", "depth = 8\nmode = [1, 1, 1]"), ["'wa'", "not a working mode"]),
    (WA.replace("depth = 8", "depth = 8\nspace = \"joint\""), ["'wa'", "unknown field"]),
    (UD.replace('alpha2 = { tan_half = "-1/10" }, ', "", 1), ["'ud'", "point 1"]),
    (UD.replace('relation = "at_least"', 'relation = "at_most"'), ["'ud'", "relation"]),
])
def test_a_malformed_claim_on_maps_is_one_line(tmp_path, monkeypatch, claim, words):
    _refused_in_one_line(tmp_path, monkeypatch, claim, words)


def test_the_five_bar_workspace_needs_a_mode(tmp_path):
    text = shipped_text("fivebar")
    old = 'space = "workspace"\nmode = [1, -1]\n'
    assert old in text
    with pytest.raises(InputError) as e:
        cl.verify_claims("fivebar", write(tmp_path, text.replace(old, 'space = "workspace"\n')))
    assert "'workspace_area'" in str(e.value) and "depend on the working mode" in str(e.value)


def test_udom_verify_builds_the_maps_and_refuses_a_malformed_one(tmp_path, capsys):
    from octree.cli import main
    p = write(tmp_path, MAPS_HEAD + WA + AREA)
    assert main(["verify", "--mechanism", "rpr2prr", "--claims", str(p), "--quiet"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[-1] == "2 true of 2" and all(line.startswith("TRUE") for line in out[:-1])
    bad = write(tmp_path, MAPS_HEAD + AREA.replace("sp_sign = 1 }", "dkp_pos = 1 }"), "b.toml")
    assert main(["verify", "--mechanism", "rpr2prr", "--claims", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'area'" in err[0] and "dkp_pos" in err[0]


def test_the_dedicated_kernels_map_only_a_float_geometry():
    # the dedicated kernels take l2, l3, a, b as floats: a claim about a = 1/3
    # must not be decided on the neighbouring float robot, so it is mapped by
    # the generic pipeline, which encloses 1/3 (a = 1/2 is a float: dedicated)
    from octree.claims import claim_mapper, dedicated_exactly
    m = load("rpr2prr")
    assert dedicated_exactly(m) and dedicated_exactly(m.with_params({"a": "1/2"}))
    assert not dedicated_exactly(m.with_params({"a": "1/3"}))
    assert not dedicated_exactly(load("3rpr"))
    mp, _ = claim_mapper(m.with_params({"a": "1/3"}))("workspace", "y=0.5", 3)
    assert mp.extra.get("mechanism") == "rpr2prr"      # a map of the generic pipeline

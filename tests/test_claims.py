"""Claims files (certify.claims): the shipped ones hold, mutated ones fail with
evidence, malformed ones are refused in one line before any computation.

The literature's statements live in the claims files; these tests check the
package's verdicts on them and on mutations built here, and re-check every
witness point with plain Fraction arithmetic (not the package's evaluation).
"""
import json
import tomllib
from fractions import Fraction

import pytest

from certify import claims as cl
from certify.errors import InputError
from certify.mechanism import load

SHIPPED = ("rpr2prr", "3rpr", "fivebar")
#: the 3-RPR's certified cusps of the slice rho1 = 17 take about 30 s: a slow test
SLOW_3RPR = {"cusps_rho1_17"}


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
    ids = [c["id"] for c in doc["claim"] if c["id"] not in SLOW_3RPR]
    res = cl.verify_claims(name, name, select=ids)
    assert [r.id for r in res] == ids
    bad = [r.line() for r in res if r.verdict is not True]
    assert not bad, bad
    for r in res:
        assert r.status == "true" and "\n" not in r.line()
        json.dumps(r.as_json())          # JSON-able evidence
    # every claim names its source
    assert all(c["source"].strip() for c in doc["claim"])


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
    # the good claim comes first: nothing may be computed before the whole
    # file is validated
    monkeypatch.setattr(cl, "check", lambda *a: pytest.fail("computed before validation"))
    p = write(tmp_path, HEAD + GOOD + claim)
    with pytest.raises(InputError) as e:
        cl.verify_claims("rpr2prr", p)
    msg = str(e.value)
    assert "\n" not in msg and str(p) in msg
    for w in words:
        assert w in msg, msg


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

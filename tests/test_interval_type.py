"""certify.Interval: IEEE 1788 bare-interval semantics, checked exactly.

Each result is compared with exact values (``fractions.Fraction``) or with
python-flint ``arb`` balls at 200 bits; "contains" is decided exactly.
"""
import math
from fractions import Fraction

import flint
import pytest
from hypothesis import given, settings, strategies as st

import certify
from certify import Interval

BIG = 1.7976931348623157e308
TINY = 5e-324
SPECIAL = [0.0, -0.0, TINY, -TINY, 2.2250738585072014e-308, 1.0, -1.0, 0.1, 3.0,
           BIG, -BIG]
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
special = st.sampled_from(SPECIAL)
anyf = st.one_of(finite, special)


def iv(a, b):
    a, b = sorted((a, b))
    return Interval(a, b)


def points(x: Interval):
    return [Fraction(x.lo), Fraction(x.mid()), Fraction(x.hi)]


def holds(x: Interval, q: Fraction) -> bool:
    return q in x


@settings(max_examples=300, deadline=None)
@given(anyf, anyf, anyf, anyf, st.sampled_from("+-*/"))
def test_operations_enclose_exact_results(a1, a2, b1, b2, op):
    X, Y = iv(a1, a2), iv(b1, b2)
    R = {"+": X + Y, "-": X - Y, "*": X * Y, "/": X / Y}[op]
    for p in points(X):
        for q in points(Y):
            if op == "/" and q == 0:
                continue
            exact = {"+": p + q, "-": p - q, "*": p * q, "/": p / q if q else None}[op]
            assert holds(R, exact), (X, Y, op, R)


@settings(max_examples=200, deadline=None)
@given(anyf, anyf, st.integers(-6, 6))
def test_pown_encloses_exact_powers(a1, a2, n):
    X = iv(a1, a2)
    R = certify.pown(X, n)
    for p in points(X):
        if n < 0 and p == 0:
            continue
        assert holds(R, p ** n)
    if n % 2 == 0 and n > 0:
        assert R.lo >= 0.0


def arb_inside(R: Interval, fn, p: Fraction) -> bool:
    """Is fn(p) in R? Decided with arb, raising the precision until the ball
    is narrow enough (cos of a subnormal is 1 - 1e-647: 2200 bits)."""
    old = flint.ctx.prec
    try:
        for prec in (200, 800, 2400, 4400):
            flint.ctx.prec = prec
            b = fn(flint.arb(p.numerator) / p.denominator)
            if R.lo <= b.lower() and b.upper() <= R.hi:
                return True
            if b.upper() < R.lo or b.lower() > R.hi:
                return False
        return False
    finally:
        flint.ctx.prec = old


@settings(max_examples=200, deadline=None)
@given(st.one_of(st.floats(-1e6, 1e6), special.filter(lambda v: abs(v) < 1e6)),
       st.one_of(st.floats(0, 50), st.just(0.0)))
def test_sin_cos_sqrt_enclose_arb(a, w):
    X = Interval(a, a + w)
    for p in points(X):
        assert arb_inside(certify.sin(X), flint.arb.sin, p)
        assert arb_inside(certify.cos(X), flint.arb.cos, p)
        if p >= 0:
            assert arb_inside(certify.sqrt(X), flint.arb.sqrt, p)


def test_known_cases_bound_for_bound():
    inf = math.inf
    assert Interval(1, 2) + Interval(3, 4) == Interval(4, 6) or \
        Interval(4, 6).subset(Interval(1, 2) + Interval(3, 4))
    # division by intervals holding zero (IEEE 1788 Table 9.1 cases)
    assert (Interval(1, 2) / Interval(0, 0)).is_empty()
    assert (Interval(0, 0) / Interval(0, 0)).is_empty()
    assert (Interval(-1, 1) / Interval(0, 0)).is_empty()
    assert (Interval(-1, 1) / Interval(-2, 3)).is_entire()
    assert (Interval(1, 2) / Interval(-1, 1)).is_entire()
    r = Interval(1, 2) / Interval(0, 4)
    assert r.hi == inf and 0.25 in r and r.lo <= 0.25
    r = Interval(1, 2) / Interval(-4, 0)
    assert r.lo == -inf and -0.25 in r and r.hi >= -0.25
    r = Interval(-2, -1) / Interval(0, 4)
    assert r.lo == -inf and r.hi >= -0.25
    assert (Interval(0, 0) / Interval(1, 2)) == Interval(0, 0)
    # 0 * unbounded is 0 in set semantics
    assert Interval(0, 0) * Interval.entire() == Interval(0, 0)
    assert (Interval.entire() * Interval(-0.0, 0.0)) == Interval(0)
    # powers and square roots
    assert certify.sqr(Interval(-2, 3)) .lo == 0.0
    assert certify.pown(Interval(0, 0), -1).is_empty()
    assert certify.pown(Interval(-1, 1), -2).hi == inf
    assert certify.pown(Interval(-1, 1), -1).is_entire()
    assert certify.pown(Interval(2, 3), 0) == Interval(1)
    assert certify.sqrt(Interval(-4, -1)).is_empty()
    assert certify.sqrt(Interval(-1, 4)).lo == 0.0 and 2.0 in certify.sqrt(Interval(-1, 4))
    assert certify.sqrt(Interval(0, inf)).hi == inf
    # trigonometry over whole periods and across extrema
    assert certify.sin(Interval(0, 7)) == Interval(-1, 1)
    assert certify.cos(Interval(-0.5, 0.5)).hi == 1.0
    assert certify.sin(Interval.entire()) == Interval(-1, 1)
    # overflow goes to the right side
    r = Interval(BIG) + Interval(BIG)
    assert r.hi == inf and r.lo <= BIG * 1.0 and r.lo > 0
    r = Interval(BIG) * Interval(-BIG)
    assert r.lo == -inf


def test_empty_and_entire_propagate():
    E, R = Interval.empty(), Interval.entire()
    for f in (lambda x: x + Interval(1), lambda x: x * Interval(2), lambda x: -x,
              lambda x: Interval(1) / x, certify.sqr, certify.sqrt, certify.sin,
              certify.cos, lambda x: certify.pown(x, 3)):
        assert f(E).is_empty()
    assert (R + Interval(1)).is_entire()
    assert (R - R).is_entire()
    assert E.subset(Interval(0)) and not Interval(0).subset(E)
    assert E == Interval.empty() and E != Interval(0)
    assert 0.0 not in E and math.inf not in R and 0 in R


def test_signed_zero_and_accessors():
    z = Interval(-0.0, 0.0)
    assert z == Interval(0.0, -0.0 + 0.0) == Interval(0)
    assert math.copysign(1, z.inf) == -1 and math.copysign(1, z.sup) == 1
    assert Interval.empty().inf == math.inf and Interval.empty().sup == -math.inf
    assert Interval(-0.0, 1).lo == 0.0


def test_comparisons_answer_only_what_is_certain():
    a, b, c = Interval(0, 1), Interval(2, 3), Interval(0.5, 2.5)
    assert a < b and b > a and a <= b
    # overlapping intervals: "possibly less" is never True
    assert not (a < c) and not (c < b) and not (a > c) and not (c > a)
    assert certify.possibly_lt(a, c) and certify.possibly_lt(c, a)
    assert not certify.possibly_lt(b, a)
    assert not (Interval.empty() < a) and not (a < Interval.empty())
    assert Interval(1, 1) <= Interval(1, 2) and not (Interval(1, 1) < Interval(1, 2))
    assert a.sign() == 0 and b.sign() == 1 and (-b).sign() == -1


def test_construction_refuses_bad_ends():
    for args in ((2, 1), (math.nan, 1), (math.inf, math.inf), (-math.inf, -math.inf)):
        with pytest.raises(ValueError):
            Interval(*args)
    third = Interval(Fraction(1, 3))
    assert Fraction(1, 3) in third and third.lo < third.hi
    assert Interval(Fraction(1, 2)) == Interval(0.5)
    with pytest.raises(TypeError):
        Interval("1")


def test_hull_intersection_mid():
    assert Interval.hull(1, Interval(3, 4), -2) == Interval(-2, 4)
    assert Interval.hull().is_empty()
    assert Interval(0, 2).intersection(Interval(1, 3)) == Interval(1, 2)
    assert Interval(0, 1).isdisjoint(Interval(2, 3))
    assert Interval.entire().mid() == 0.0
    assert Interval(BIG, math.inf).mid() in Interval(BIG, math.inf)
    assert Interval(-BIG, BIG).mid() == 0.0

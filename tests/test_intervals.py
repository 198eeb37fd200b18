"""Interval kernels of certify.intervals: enclosures checked exactly.

References are exact: ``fractions.Fraction`` for + - * / and powers, and
python-flint ``arb`` balls at 200 bits for sqrt, sin, cos.
"""
import ast
import math
import pathlib
import platform
import subprocess
import sys
from fractions import Fraction

import flint
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from certify import intervals as ia

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
SPECIAL = [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1.0, -1.0, 0.1,
           1.7976931348623157e308, -1.7976931348623157e308]


def interval(draw_a, draw_b):
    a, b = sorted((draw_a, draw_b))
    return (a, b)


def _mid(iv):
    # a point of iv: no overflow, no underflow out of the interval
    return min(max(0.5 * iv[0] + 0.5 * iv[1], iv[0]), iv[1])


def contains(iv, q: Fraction):
    lo, hi = iv
    return (lo == -math.inf or Fraction(lo) <= q) and (hi == math.inf or q <= Fraction(hi))


@settings(max_examples=400, deadline=None)
@given(finite, finite, finite, finite, st.sampled_from(["add", "sub", "mul"]))
def test_arith_encloses_exact_results(a1, a2, b1, b2, op):
    A, B = interval(a1, a2), interval(b1, b2)
    R = getattr(ia, op)(A, B)
    f = {"add": lambda x, y: x + y, "sub": lambda x, y: x - y, "mul": lambda x, y: x * y}[op]
    for x in A:
        for y in B:
            assert contains(R, f(Fraction(x), Fraction(y)))


@settings(max_examples=400, deadline=None)
@given(finite, finite, finite, finite)
def test_div_encloses_exact_quotients(a1, a2, b1, b2):
    A, B = interval(a1, a2), interval(b1, b2)
    R = ia.div(A, B)
    for x in (A[0], _mid(A), A[1]):
        for y in (B[0], _mid(B), B[1]):
            if y != 0:
                assert not math.isnan(R[0])
                assert contains(R, Fraction(x) / Fraction(y))


@pytest.mark.parametrize("A,B,expected", [
    ((1.0, 2.0), (0.0, 0.0), "empty"),
    ((1.0, 2.0), (-1.0, 1.0), (-math.inf, math.inf)),
    ((1.0, 2.0), (0.0, 4.0), (0.25, math.inf)),
    ((-2.0, -1.0), (0.0, 4.0), (-math.inf, -0.25)),
    ((1.0, 2.0), (-4.0, 0.0), (-math.inf, -0.25)),
    ((-1.0, 1.0), (0.0, 1.0), (-math.inf, math.inf)),
])
def test_division_by_intervals_containing_zero(A, B, expected):
    R = ia.div(A, B)
    if expected == "empty":
        assert math.isnan(R[0]) and math.isnan(R[1])
    else:
        # infinite ends exactly; finite ends one ulp outside (the :ulp mode)
        for got, want, way in ((R[0], expected[0], -math.inf), (R[1], expected[1], math.inf)):
            assert got == (want if math.isinf(want) else np.nextafter(want, way))


@pytest.mark.parametrize("x", SPECIAL)
@pytest.mark.parametrize("y", SPECIAL)
def test_special_values(x, y):
    A, B = interval(x, y), interval(y, x)
    for op, f in (("add", lambda p, q: p + q), ("mul", lambda p, q: p * q)):
        R = getattr(ia, op)(A, B)
        for p in A:
            for q in B:
                assert contains(R, f(Fraction(p), Fraction(q)))


def test_division_underflow_is_not_exact_zero():
    # regression (found by hypothesis): 2.5e-36 / 1e288 underflows to 0.0 in
    # round-to-nearest, but the true quotient is positive
    R = ia.div((0.0, 2.5074499088027263e-36), (1.0150270231937646e+288,) * 2)
    assert R[1] > 0.0


def test_infinities_and_empty():
    E = ia.EMPTY
    assert math.isnan(ia.add(E, (1.0, 2.0))[0])
    assert ia.mul((0.0, 0.0), (-math.inf, math.inf)) == (0.0, 0.0)
    assert ia.add((1.0, math.inf), (1.0, 2.0))[1] == math.inf
    assert ia.sqrt((-2.0, -1.0)) != ia.sqrt((-2.0, -1.0))  # NaN: empty
    assert ia.sqrt((-1.0, 4.0))[0] == 0.0


@settings(max_examples=300, deadline=None)
@given(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3), st.integers(0, 9))
def test_pown_encloses_and_even_powers_are_nonnegative(a, b, n):
    A = interval(a, b)
    R = ia.pown(A, n)
    for x in (A[0], A[1], 0.5 * (A[0] + A[1])):
        assert contains(R, Fraction(x) ** n)
    if n % 2 == 0:
        assert R[0] >= 0.0


def _arb_interval(lo, hi, fn):
    flint.ctx.prec = 200
    vals = []
    for x in (lo, hi):
        v = fn(flint.arb(x))
        vals.append(v)
    return vals


@settings(max_examples=400, deadline=None)
@given(st.floats(-50, 50), st.floats(0, 7))
def test_sin_cos_enclose_arb(lo, width):
    hi = lo + width
    flint.ctx.prec = 200
    for name, fn in (("sin", flint.arb.sin), ("cos", flint.arb.cos)):
        R = getattr(ia, name)((lo, hi))
        for t in np.linspace(lo, hi, 9):
            v = fn(flint.arb(float(t)))
            # fail when the 200-bit ball is certainly outside (arb's < is "certainly")
            assert not (v < flint.arb(R[0])) and not (v > flint.arb(R[1]))


@settings(max_examples=300, deadline=None)
@given(st.floats(0, 1e300))
def test_sqrt_encloses_arb(x):
    flint.ctx.prec = 200
    R = ia.sqrt((x, x))
    v = flint.arb(x).sqrt()
    assert not (v < flint.arb(R[0])) and not (v > flint.arb(R[1]))


def test_extrema_of_sin_cos_are_included():
    assert ia.cos((-0.1, 0.1))[1] == 1.0
    assert ia.sin((1.5, 1.6))[1] == 1.0
    assert ia.cos((3.1, 3.2))[0] == -1.0
    assert ia.sin((-1.6, -1.5))[0] == -1.0
    assert ia.cos((0.0, 7.0)) == (-1.0, 1.0)


def test_random_bit_patterns(rng):
    bits = rng.integers(0, 2 ** 63, size=(2000, 4), dtype=np.uint64)
    vals = bits.view(np.float64)
    for a1, a2, b1, b2 in vals:
        if not all(math.isfinite(v) for v in (a1, a2, b1, b2)):
            continue
        A, B = interval(a1, a2), interval(b1, b2)
        for op, f in (("add", lambda p, q: p + q), ("sub", lambda p, q: p - q),
                      ("mul", lambda p, q: p * q)):
            R = getattr(ia, op)(A, B)
            assert contains(R, f(Fraction(A[0]), Fraction(B[1])))
            assert contains(R, f(Fraction(A[1]), Fraction(B[0])))


def test_no_fastmath_in_certify():
    # fastmath breaks outward rounding (reassociation, FMA contraction); the
    # fast map shares these kernels, so it is banned in the whole project
    for root in ("certify", "octree"):
        for path in pathlib.Path(__file__).parent.parent.joinpath(root).rglob("*.py"):
            tree = ast.parse(path.read_text())
            for node in ast.walk(tree):
                if isinstance(node, ast.keyword) and node.arg == "fastmath":
                    pytest.fail(f"fastmath= in {path}")
                if isinstance(node, ast.Constant) and node.value == "fastmath":
                    pytest.fail(f"'fastmath' option in {path}")


def test_rounding_primitive_is_strict_and_at_most_two_ulps(rng):
    """_up(x) > x and _dn(x) < x for every finite x, within two floats (Rump et al. 2009)."""
    bits = rng.integers(0, 2 ** 63, 200_000, dtype=np.int64).astype(np.uint64)
    bits |= rng.integers(0, 2, bits.size).astype(np.uint64) << np.uint64(63)
    xs = bits.view(np.float64)
    xs = np.concatenate([xs[np.isfinite(xs)], SPECIAL, [2.0 ** k for k in range(-1074, 1024, 7)],
                         [-(2.0 ** k) for k in range(-1074, 1024, 7)],
                         np.nextafter(2.0 ** np.arange(-1022, 1023, 5.0), 0)])
    with np.errstate(over="ignore"):
        up2 = np.nextafter(np.nextafter(xs, np.inf), np.inf)
        dn2 = np.nextafter(np.nextafter(xs, -np.inf), -np.inf)
    for x, u2, d2 in zip(xs, up2, dn2):
        up, dn = ia._up(x), ia._dn(x)
        assert up > x and dn < x
        assert up <= u2 and dn >= d2
    big = 1.7976931348623157e308
    assert ia._up(math.inf) == math.inf and ia._dn(-math.inf) == -math.inf
    assert ia._dn(math.inf) == big and ia._up(-math.inf) == -big
    assert math.isnan(ia._up(math.nan)) and math.isnan(ia._dn(math.nan))


def test_pi_and_two_pi_are_the_tightest_enclosures():
    flint.ctx.prec = 200
    for (lo, hi), k in ((ia.PI, 1), (ia.TWO_PI, 2)):
        v = k * flint.arb.pi()
        assert v > lo and v < hi
        assert math.nextafter(lo, math.inf) == hi


@pytest.mark.skipif(not (sys.platform.startswith("linux") and platform.machine() == "x86_64"),
                    reason="fesetround's mode constants are x86-64 glibc's")
def test_maps_and_certificates_refuse_a_process_that_does_not_round_to_nearest():
    # a library may change the mode (importing Codac sets it upwards): upwards,
    # round_down(x) rounds back to x and no enclosure holds. Two fresh processes:
    # round to nearest, then the three other modes one after the other (the first
    # set before the kernels' worker threads start, which inherit it; a later one
    # is refused in the calling thread whatever the threads hold)
    script = (
        "import ctypes, sys\n"
        "from certify.intervals import require_nearest\n"
        "from certify.errors import RoundingModeError\n"
        "from octree import build_map\n"
        "from certify import certify_map\n"
        "m = build_map('workspace', 'y=0.5', depth=3)\n"
        "for mode in sys.argv[1:]:\n"
        "    ctypes.CDLL('libm.so.6').fesetround(int(mode))\n"
        "    out = []\n"
        "    for f in (require_nearest, lambda: build_map('workspace', 'y=0.5', depth=3),\n"
        "              lambda: certify_map(m)):\n"
        "        try:\n"
        "            f()\n"
        "            out.append('ran')\n"
        "        except RoundingModeError:\n"
        "            out.append('refused')\n"
        "    print(' '.join(out))\n")
    for modes, expect in (((0x000,), "ran"), ((0x800, 0x400, 0xC00), "refused")):
        r = subprocess.run([sys.executable, "-c", script, *map(str, modes)],
                           capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr
        lines = r.stdout.strip().splitlines()
        assert [line.split() for line in lines] == [[expect] * 3] * len(modes), \
            (modes, r.stdout)

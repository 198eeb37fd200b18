"""The univariate interval polynomials and the tan-half fibre test.

Enclosures are checked exactly with ``fractions`` (every float is a rational);
the fibre test's verdicts against exact real-root counts (python-flint) at
rational joint points: an independent method, not the kernels' own floats.
"""
from fractions import Fraction

import flint
import numpy as np
import pytest

from certify import univariate as uv


def _rows(coeffs):
    c = np.zeros((uv.MAX_COEFFS, 2))
    for k, (a, b) in enumerate(coeffs):
        c[k] = a, b
    return c


def _exact(coeffs, t, pick):
    """Exact value at the rational t with each coefficient at its lo (0) or hi (1)."""
    return sum(Fraction(c[pick[k]]) * t ** k for k, c in enumerate(coeffs))


@pytest.mark.parametrize("seed", range(6))
def test_horner_and_mean_value_enclose_exact_values(seed):
    """Horner's and the mean-value enclosures hold the exact value of every
    polynomial with coefficients at the ends of their rows, at the ends, the
    centre and random rationals of T, including T through 0 and thin T."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 8))
    mid = rng.normal(size=n + 1) * 10.0 ** rng.integers(-3, 4, size=n + 1)
    rad = np.abs(rng.normal(size=n + 1)) * 1e-3 * (seed % 3)
    coeffs = [(float(m - r), float(m + r)) for m, r in zip(mid, rad)]
    c = _rows(coeffs)
    dc = np.zeros_like(c)
    uv.derivative(c, n, dc)
    for T in [(-0.3, 0.7), (1.5, 1.5), (-2.0, -1.0), (0.0, 0.125)]:
        h = uv.horner(c, n, T)
        mv = uv.mean_value(c, dc, n, T)
        ts = [Fraction(T[0]), Fraction(T[1]), (Fraction(T[0]) + Fraction(T[1])) / 2]
        ts += [Fraction(T[0]) + (Fraction(T[1]) - Fraction(T[0])) * Fraction(int(k), 97)
               for k in rng.integers(0, 98, size=4)]
        for t in ts:
            for pick in ([0] * (n + 1), [1] * (n + 1), list(rng.integers(0, 2, size=n + 1))):
                v = _exact(coeffs, t, pick)
                assert Fraction(h[0]) <= v <= Fraction(h[1])
                assert Fraction(mv[0]) <= v <= Fraction(mv[1])


def test_derivative_rows_enclose_exact_derivative():
    """Rows of c' hold (k + 1) c_{k+1} exactly (outward rounded products)."""
    coeffs = [(0.1, 0.1), (1.0 / 3.0, 0.5), (-2.0 / 7.0, -0.25), (1e300, 1e300)]
    c = _rows(coeffs)
    d = np.zeros_like(c)
    uv.derivative(c, 3, d)
    for k in range(3):
        lo, hi = coeffs[k + 1]
        assert Fraction(d[k, 0]) <= (k + 1) * Fraction(lo)
        assert (k + 1) * Fraction(hi) <= Fraction(d[k, 1])
    # a constant's derivative is the zero row
    z = np.ones_like(c)
    uv.derivative(c, 0, z)
    assert tuple(z[0]) == (0.0, 0.0)


def _family(centre, grads, dq):
    """C rows for A = centre and G_j = grads[j] (thin), prepared."""
    C = np.zeros((3 + 2 * len(grads), uv.MAX_COEFFS, 2))
    n = len(centre) - 1
    for k, v in enumerate(centre):
        C[0, k] = v, v
    for j, g in enumerate(grads):
        for k, v in enumerate(g):
            C[3 + 2 * j, k] = v, v
    uv.prepare(C, n, len(grads))
    return C, n, np.array(dq, dtype=float).reshape(-1, 2)


def _run(C, n, q, dq, a=-1.0, b=1.0, leftover=0.0, left_rows=0):
    stack = np.empty((80, 2))
    left = np.empty((left_rows, 2))
    return uv.no_double_root(C, n, q, dq, a, b, 8, 4000, 2.0 ** -24, leftover, stack, left,
                             np.empty((0, 2)))[:2]


def test_simple_roots_proved_and_double_root_refused():
    """t^2 - 1/4 (+ e, |e| <= 0.01): two simple roots, proved. t^2 - 2 t / 3 + 1/9 + e
    with e in [-0.01, 0.01]: a double root at e = 0 (t = 1/3), never proved,
    nor handed over as proved: a failure or a piece left to the caller that
    holds 1/3."""
    C, n, dq = _family([-0.25, 0.0, 1.0], [[1.0, 0.0, 0.0]], [(-0.01, 0.01)])
    used, k = _run(C, n, 1, dq)
    assert used > 0 and k == 0
    C, n, dq = _family([1.0 / 9.0, -2.0 / 3.0, 1.0], [[1.0, 0.0, 0.0]], [(-0.01, 0.01)])
    used, k = _run(C, n, 1, dq)
    assert used < 0
    left = np.empty((4, 2))
    used, k, _ = uv.no_double_root(C, n, 1, dq, -1.0, 1.0, 8, 4000, 2.0 ** -24, 2.0 ** -6,
                                   np.empty((80, 2)), left, np.empty((0, 2)))
    assert used < 0 or (k >= 1 and any(left[i, 0] <= 1 / 3 <= left[i, 1] for i in range(k)))


def test_root_pieces_hold_every_real_root():
    """With rows for them, the pieces that may hold a simple root are listed:
    (t - 1/2)(t + 1/4) has its two roots each in one listed piece."""
    C, n, dq = _family([-0.125, -0.25, 1.0], [[1.0, 0.0, 0.0]], [(-1e-3, 1e-3)])
    roots = np.empty((8, 2))
    used, k, r = uv.no_double_root(C, n, 1, dq, -1.0, 1.0, 8, 4000, 2.0 ** -24, 0.0,
                                   np.empty((80, 2)), np.empty((0, 2)), roots)
    assert used > 0 and k == 0 and r >= 2
    for t in (0.5, -0.25):
        assert any(roots[i, 0] <= t <= roots[i, 1] for i in range(r))
    # no rows left for them: the proof fails rather than drop a root
    used, _, _ = uv.no_double_root(C, n, 1, dq, -1.0, 1.0, 8, 4000, 2.0 ** -24, 0.0,
                                   np.empty((80, 2)), np.empty((0, 2)), np.empty((1, 2)))
    assert used < 0


def test_leftovers_are_merged_and_cover_the_undecided():
    """Undecided pieces narrower than the threshold that touch are one row:
    (t - 1/3)^2 + e (1 + t), |e| <= 0.1, has its critical point anywhere in
    1/3 +- 0.05, wider than one piece of the threshold."""
    C, n, dq = _family([1.0 / 9.0, -2.0 / 3.0, 1.0], [[1.0, 1.0, 0.0]], [(-0.1, 0.1)])
    left = np.empty((4, 2))
    used, k, _ = uv.no_double_root(C, n, 1, dq, -1.0, 1.0, 8, 4000, 2.0 ** -24, 2.0 ** -5,
                                   np.empty((80, 2)), left, np.empty((0, 2)))
    assert used > 0 and k == 1
    assert left[0, 0] < 1 / 3 < left[0, 1] and left[0, 1] - left[0, 0] > 2.0 ** -5


# --- the tan-half fibre test on a mechanism ----------------------------------------
def _sturm_count(p):
    """Distinct real roots of the rational polynomial p (Sturm's theorem, exact)."""
    if p.degree() <= 0:
        return 0
    p = p / p.gcd(p.derivative())
    seq = [p, p.derivative()]
    while seq[-1].degree() > 0:
        seq.append(-(seq[-2] % seq[-1]))

    def changes(at_plus):
        s = [(1 if q.coeffs()[-1] > 0 else -1) * (1 if at_plus or q.degree() % 2 == 0 else -1)
             for q in seq if q != 0]
        return sum(1 for a, b in zip(s, s[1:]) if a != b)
    return changes(False) - changes(True)


def _exact_count(pipe, q):
    """Real DKP roots on the circle at the rational joint point q: distinct real
    roots of the reduced polynomial in t = tan(phi/2), plus the root phi = pi
    where the degree drops; python-flint's rationals, not the kernels' floats."""
    red = pipe.derivation.reductions[0]
    ring = pipe.mechanism.ring
    names = ring.names()
    vals = [flint.fmpq(0)] * len(names)
    for v, x in zip(pipe.mechanism.joints, q):
        vals[names.index(v.name)] = flint.fmpq(x.numerator, x.denominator)
    cs = [(c.project_to_context(ring) if c.context() is not ring else c)(*vals)
          for c in red.coeffs]
    top = len(cs) - 1
    while top > 0 and cs[top] == 0:
        top -= 1
    return _sturm_count(flint.fmpq_poly(cs[:top + 1])) + (top < len(cs) - 1)


@pytest.fixture(scope="module")
def rpr3_level7():
    from certify.labels import J_DKP
    from certify.mechanism import load
    from octree.generic import pipeline
    pipe = pipeline(load("3rpr").with_params({"rho_max": "55"}))
    region = pipe.region("joint", "rho1=17")
    classify, _, _ = pipe.box_test(region)
    n = 128
    boxes = np.array([(i, j) for i in range(0, n, 3) for j in range(0, n, 3)], dtype=np.int64)
    proved = (classify(boxes, 7) & J_DKP) > 0
    return pipe, region, boxes, proved


def _points(region, box, level, rng, k):
    w = [Fraction(float(region.hi[a]) - float(region.lo[a])) / 2 ** level for a in range(2)]
    lo = [Fraction(float(region.lo[a])) + box[a] * w[a] for a in range(2)]
    pts = [(lo[0], lo[1]), (lo[0] + w[0], lo[1] + w[1]), (lo[0], lo[1] + w[1]),
           (lo[0] + w[0], lo[1])]
    pts += [(lo[0] + w[0] * Fraction(int(rng.integers(1, 1000)), 1000),
             lo[1] + w[1] * Fraction(int(rng.integers(1, 1000)), 1000)) for _ in range(k)]
    return [(Fraction(17), a, b) for a, b in pts]


def test_proved_boxes_have_one_exact_count(rpr3_level7):
    """On the 3-RPR's joint slice rho1 = 17 (level 7), every box whose DKP count
    the box test proves (the tan-half test first) has one exact count at its
    four corners and at random rational points: Sturm's count, an independent
    method."""
    pipe, region, boxes, proved = rpr3_level7
    rng = np.random.default_rng(1)
    idx = np.flatnonzero(proved)
    assert len(idx) > 200
    for i in rng.choice(idx, 40, replace=False):
        counts = {_exact_count(pipe, q) for q in _points(region, boxes[i], 7, rng, 3)}
        assert len(counts) == 1, (boxes[i], counts)


def test_boxes_with_two_exact_counts_are_never_proved(rpr3_level7):
    """The converse check, which a test proving too much fails: boxes whose
    corners have different exact counts are not proved (there are such boxes
    among those sampled: the slice has curves where the count changes)."""
    pipe, region, boxes, proved = rpr3_level7
    rng = np.random.default_rng(2)
    straddling = 0
    for i in range(0, len(boxes), 4):
        counts = {_exact_count(pipe, q) for q in _points(region, boxes[i], 7, rng, 0)}
        if len(counts) > 1:
            straddling += 1
            assert not proved[i], boxes[i]
    assert straddling > 10

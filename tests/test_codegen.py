"""Compiled bank kernels (certify.codegen) against the interpreter and exact values.

The interpreter (:func:`certify.codegen.interpret`: power tables and a term
loop, what the box tests compute) is the reference beside the generated code;
exact values come from the bank's own flint polynomials evaluated in rationals
at float points of each box (corners, centre, random points). Both slices of
the paper fix y = l2 sin(alpha2) = 1/2 (y = 0.5 in the workspace, alpha2 =
asin(1/6) in the joint space, where y = 3/6 exactly), so the exact values are
those of the polynomials at y = 1/2.
"""
from __future__ import annotations

import math
import os

import flint
import numpy as np
import pytest

from certify import codegen
from certify.algebra import PolyBank, bank_polynomials, kernel_polynomials, slice_bank
from certify.geometry import Geometry

#: the compiled enclosure is never wider than the interpreter's by more than this
#: factor (plus SLACK of the enclosure's magnitude, for the few ulps by which two
#: evaluation orders round differently on a point box); the generator admits no
#: order wider than codegen.MAX_RATIO = 2 on its sample boxes
FACTOR = 3.0
SLACK = 2.0 ** -40

BANKS = {
    "workspace y=0.5": (0, "y=0.5", 0.5),
    "joint alpha2=asin(1/6)": (1, "alpha2=asin(1/6)", 0.5),
}


def _bank(space, slice_text):
    return slice_bank(space, slice_text, Geometry())


def _exact_polys(space):
    return bank_polynomials(Geometry(), space)


def _fq(v: float):
    n, d = float(v).as_integer_ratio()
    return flint.fmpq(n, d)


def _points(lo, hi, rng, extra=2):
    """Float points of a box: its corners, its centre and ``extra`` random points."""
    nv = lo.shape[0]
    pts = []
    for m in range(2 ** nv):
        pts.append(np.where([(m >> j) & 1 for j in range(nv)], hi, lo))
    pts.append(np.clip(0.5 * lo + 0.5 * hi, lo, hi))
    for _ in range(extra):
        pts.append(np.clip(lo + (hi - lo) * rng.uniform(0, 1, nv), lo, hi))
    return pts


def _contains(lo, hi, q):
    return (lo == -math.inf or _fq(lo) <= q) and (hi == math.inf or q <= _fq(hi))


def special_boxes(bank, rng, n_random=150):
    """(lo, hi), (N, nv): random boxes of the domain and the special ones."""
    dom = codegen.default_domain(bank.names)
    L, H = codegen.sample_boxes(dom, n_random, seed=int(rng.integers(1 << 30)))
    lo, hi = list(L.T), list(H.T)
    nv = len(dom)
    mid = np.array([(a + b) / 2 for a, b in dom])
    for box in (
        (mid, mid),                                            # a point
        (np.zeros(nv), np.zeros(nv)),                          # the point 0
        (-np.full(nv, 0.0), np.full(nv, 0.0)),                 # -0.0 ends
        (np.full(nv, -1e-3), np.full(nv, 1e-3)),               # straddles 0
        (np.full(nv, -1.0), np.full(nv, 1.0)),
        (np.full(nv, 5e-324), np.full(nv, 1e-300)),            # subnormal / tiny
        (np.full(nv, -1e-300), np.full(nv, -5e-324)),
        (np.full(nv, 1e6), np.full(nv, 1e6 + 1)),              # large, cancellation
        (np.full(nv, -1e12), np.full(nv, 1e12)),
        (np.full(nv, 1e30), np.full(nv, 2e30)),
        (np.full(nv, 1e100), np.full(nv, 1e101)),              # beyond the fast path
        (np.full(nv, -1e300), np.full(nv, 1e300)),             # overflow
    ):
        lo.append(np.asarray(box[0], float))
        hi.append(np.asarray(box[1], float))
    for _ in range(20):                                        # one axis thin, others wide
        a, b = codegen.sample_boxes(dom, 1, seed=int(rng.integers(1 << 30)))
        j = int(rng.integers(nv))
        b[j] = a[j]
        lo.append(a[:, 0])
        hi.append(b[:, 0])
    return np.array(lo), np.array(hi)


@pytest.fixture(scope="module")
def compiled():
    return {name: codegen.compile_bank(_bank(sp, sl)) for name, (sp, sl, _) in BANKS.items()}


@pytest.mark.parametrize("name", list(BANKS))
def test_compiled_contains_exact_values(name, compiled, rng):
    # every exact value at points of each box lies in the compiled enclosure
    space, sl, _ = BANKS[name]
    bank = _bank(space, sl)
    cb = compiled[name]
    polys, names = _exact_polys(space)
    lo, hi = special_boxes(bank, rng, n_random=60)
    OL, OH = cb.enclose(lo, hi)
    IL, IH = codegen.interpret(bank, lo, hi)
    checked = 0
    for i in range(lo.shape[0]):
        for p in _points(lo[i], hi[i], rng):
            if not np.all(np.isfinite(p)) or np.max(np.abs(p)) > 1e30:
                continue            # exact values of degree-8 polynomials at 1e100: skip
            args = [_fq(v) for v in p]
            args[1] = flint.fmpq(1, 2)        # y, the slice's exact value
            for k, poly in enumerate(polys):
                q = poly(*args)
                assert _contains(OL[i, k], OH[i, k], q), (name, i, k, lo[i], hi[i])
                assert _contains(IL[i, k], IH[i, k], q)
                checked += 1
    assert checked > 1000


@pytest.mark.parametrize("name", list(BANKS))
def test_compiled_not_much_wider_than_interpreted(name, compiled, rng):
    space, sl, _ = BANKS[name]
    bank = _bank(space, sl)
    cb = compiled[name]
    lo, hi = special_boxes(bank, rng, n_random=3000)
    OL, OH = cb.enclose(lo, hi)
    IL, IH = codegen.interpret(bank, lo, hi)
    fin = np.isfinite(IL) & np.isfinite(IH)
    # an unbounded interpreted end allows anything; a finite one must be matched
    assert np.all(np.isfinite(OL[fin]) & np.isfinite(OH[fin]))
    wc, wi = (OH - OL)[fin], (IH - IL)[fin]
    mag = np.maximum(np.abs(IL), np.abs(IH))[fin]
    assert np.all(wc <= FACTOR * wi + SLACK * mag)
    # and it is tighter on most boxes: the choice of evaluation order pays
    assert np.median(wc / np.maximum(wi, 1e-300)) <= 1.0


@pytest.mark.slow        # two cold compilations of the 3D banks: 10-25 s on 2 shared cores
def test_full_banks_contain_exact_values(rng):
    # the 3D banks (y free): compiled inside the exact values, not much wider
    for space in (0, 1):
        bank = kernel_polynomials(Geometry())[space]
        cb = codegen.compile_bank(bank)
        polys, _ = bank_polynomials(Geometry(), space)
        lo, hi = special_boxes(bank, rng, n_random=25)
        OL, OH = cb.enclose(lo, hi)
        IL, IH = codegen.interpret(bank, lo, hi)
        for i in range(lo.shape[0]):
            for p in _points(lo[i], hi[i], rng, extra=1):
                if np.max(np.abs(p)) > 1e30:
                    continue
                args = [_fq(v) for v in p]
                for k, poly in enumerate(polys):
                    assert _contains(OL[i, k], OH[i, k], poly(*args)), (space, i, k)
        fin = np.isfinite(IL) & np.isfinite(IH)
        mag = np.maximum(np.abs(IL), np.abs(IH))[fin]
        assert np.all((OH - OL)[fin] <= FACTOR * (IH - IL)[fin] + SLACK * mag)


def test_outside_the_fast_path_is_the_interpreter(compiled):
    # NaN (empty), infinite, reversed and huge boxes go to the interpreter: same bounds
    bank = _bank(0, "y=0.5")
    cb = compiled["workspace y=0.5"]
    M = cb.safe_magnitude
    assert 1e10 < M < math.inf
    lo = np.array([[math.nan] * 4, [-math.inf, 0.5, 0.0, 0.0],
                   [1.0, 0.5, 0.5, 0.5], [2 * M, 0.5, 0.0, 0.1], [-1.0, 0.5, -1.0, -1.0]])
    hi = np.array([[math.nan] * 4, [1.0, 0.5, 1.0, 1.0],
                   [0.0, 0.5, 0.6, 0.6], [3 * M, 0.5, 0.5, 0.2], [1.0, 0.5, 1.0, 1.0]])
    OL, OH = cb.enclose(lo, hi)
    IL, IH = codegen.interpret(bank, lo, hi)
    np.testing.assert_array_equal(OL[:4], IL[:4])
    np.testing.assert_array_equal(OH[:4], IH[:4])
    assert np.all(np.isnan(OL[0]))            # the empty box gives the empty set
    # the last box is an ordinary one: the fast path (not the same code)
    assert np.all(OL[4] <= OH[4])


def test_enclose_refuses_bad_shapes(compiled):
    cb = compiled["joint alpha2=asin(1/6)"]
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        cb.enclose(np.zeros((4, 2)), np.zeros((4, 2)))


def _tiny_bank(c=3):
    R = flint.fmpq_mpoly_ctx.get(("u", "w"), "lex")
    u, w = R.gens()
    return PolyBank.from_flint([u ** 3 - c * u * w + flint.fmpq(1, 3), 2 * w ** 2 - u],
                               ("u", "w"))


def test_disk_cache_reused_and_keyed_by_content(tmp_path, monkeypatch):
    monkeypatch.setenv("UDOM_KERNEL_DIR", str(tmp_path))
    bank = _tiny_bank()
    first = codegen.compile_bank(bank)
    assert first.generated and os.path.dirname(first.path) == str(tmp_path)
    assert first.forms and first.rigorous
    box = (np.array([[0.5, -0.25]]), np.array([[0.75, 0.5]]))
    expect = first.enclose(*box)
    codegen.forget(first.key)

    def no_codegen(*a, **k):
        raise AssertionError("generated again")
    monkeypatch.setattr(codegen, "generate_source", no_codegen)
    again = codegen.compile_bank(bank)
    assert not again.generated and again.key == first.key and again.path == first.path
    got = again.enclose(*box)
    np.testing.assert_array_equal(got[0], expect[0])
    np.testing.assert_array_equal(got[1], expect[1])
    assert codegen.compile_bank(bank) is again          # in memory: the same object
    monkeypatch.undo()
    monkeypatch.setenv("UDOM_KERNEL_DIR", str(tmp_path))
    # one coefficient's enclosure moved by one ulp: a new key, a new module
    chi = bank.chi.copy()
    chi[0] = np.nextafter(chi[0], np.inf)
    moved = PolyBank(bank.names, bank.exps, bank.clo, chi, bank.coef, bank.offsets, bank.dmax)
    other = codegen.compile_bank(moved)
    assert other.key != first.key and other.generated
    assert codegen.compile_bank(_tiny_bank(c=4)).key not in (first.key, other.key)
    # the naive kernel is keyed apart and says it is not rigorous
    naive = codegen.compile_bank(bank, rigorous=False)
    assert naive.key != first.key and not naive.rigorous
    # written atomically: no temporary file is left
    assert not list(tmp_path.glob(".tmp-*"))
    assert len(list(tmp_path.glob("udom_kernel_*.py"))) == 4
    for k in (first.key, other.key, naive.key):
        codegen.forget(k)


def test_rounding_is_outward_on_exact_sums():
    # 1/3 is not a float: the bank's enclosure of it is used, never the nearest float
    R = flint.fmpq_mpoly_ctx.get(("u",), "lex")
    (u,) = R.gens()
    bank = PolyBank.from_flint([u * flint.fmpq(1, 3), u * u * 3 - u * u * 2], ("u",))
    cb = codegen.compile_bank(bank)
    OL, OH = cb.enclose(np.array([[3.0], [0.1]]), np.array([[3.0], [0.1]]))
    assert OL[0, 0] < 1.0 < OH[0, 0]               # exactly 1 inside, strictly
    q = _fq(0.1) ** 2                              # u^2 at the float 0.1
    assert _contains(OL[1, 1], OH[1, 1], q) and OL[1, 1] < OH[1, 1]


def test_naive_kernel_agrees_and_is_marked():
    # the benchmarks' roofline kernel: no rounding, so its bounds lie inside the
    # rigorous ones on ordinary boxes
    bank = _bank(1, "alpha2=asin(1/6)")
    rig = codegen.compile_bank(bank)
    naive = codegen.compile_bank(bank, rigorous=False)
    assert not naive.rigorous and rig.rigorous
    L, H = codegen.sample_boxes(codegen.default_domain(bank.names), 500, seed=5)
    a = rig.enclose(L.T, H.T)
    b = naive.enclose(L.T, H.T)
    assert np.all(a[0] <= b[0]) and np.all(b[1] <= a[1])


def test_box_kernel_matches_block_kernel(compiled):
    # enclose_box (one box, for other kernels to call) computes the same bounds
    cb = compiled["joint alpha2=asin(1/6)"]
    bank = _bank(1, "alpha2=asin(1/6)")
    L, H = codegen.sample_boxes(codegen.default_domain(bank.names), 50, seed=9)
    L[:, 0] = np.nan                                 # one box through the fallback
    OL, OH = cb.enclose(L.T, H.T)
    ol, oh = np.empty(cb.npoly), np.empty(cb.npoly)
    for i in range(L.shape[1]):
        cb.box_kernel(np.ascontiguousarray(L[:, i]), np.ascontiguousarray(H[:, i]), ol, oh)
        np.testing.assert_array_equal(ol, OL[i])
        np.testing.assert_array_equal(oh, OH[i])


def test_naive_kernel_misses_exact_values_the_rigorous_one_holds(compiled):
    # on point boxes only rounding separates the two: the naive kernel's plain float
    # bounds exclude the exact value somewhere, the rigorous kernel's never do (so
    # the containment checks above can fail)
    bank = _bank(0, "y=0.5")
    naive = codegen.compile_bank(bank, rigorous=False)
    rig = compiled["workspace y=0.5"]
    polys, _ = _exact_polys(0)
    L, _ = codegen.sample_boxes(codegen.default_domain(bank.names), 100, seed=3)
    pts = L.T.copy()
    NL, NH = naive.enclose(pts, pts)
    RL, RH = rig.enclose(pts, pts)
    missed = 0
    for i in range(pts.shape[0]):
        args = [_fq(v) for v in pts[i]]
        args[1] = flint.fmpq(1, 2)
        for k, poly in enumerate(polys):
            q = poly(*args)
            assert _contains(RL[i, k], RH[i, k], q)
            missed += not _contains(NL[i, k], NH[i, k], q)
    assert missed > 0


def test_rows_compile_a_sub_bank(compiled):
    # the value rows alone (what a box test tries first): the same bounds as the
    # full bank's columns
    bank = _bank(0, "y=0.5")
    full = compiled["workspace y=0.5"]
    vals = codegen.compile_bank(bank, rows=(0, 4))
    assert vals.npoly == 2 and vals.key != full.key
    L, H = codegen.sample_boxes(codegen.default_domain(bank.names), 300, seed=11)
    a = full.enclose(L.T, H.T)
    b = vals.enclose(L.T, H.T)
    np.testing.assert_array_equal(b[0], a[0][:, [0, 4]])
    np.testing.assert_array_equal(b[1], a[1][:, [0, 4]])
    with pytest.raises(ValueError, match="rows"):
        codegen.compile_bank(bank, rows=(0, 8))


def _arb_value(poly, point):
    """An arb ball (200 bits) of a flint polynomial at a point of arb balls."""
    out = flint.arb(0)
    for mon, cf in poly.terms():
        t = flint.arb(int(cf.p)) / int(cf.q)
        for v, e in zip(point, mon):
            if e:
                t *= v ** int(e)
        out += t
    return out


@pytest.mark.parametrize("space, text, y_of", [
    (0, "y=sqrt(2)", lambda: flint.arb(2).sqrt()),
    (1, "alpha2=0.5", lambda: 3 * flint.arb(0.5).sin()),
])
def test_irrational_slices_enclose_arb_values(space, text, y_of, rng):
    # a slice value that is no float: the bank's coefficients are arb balls rounded
    # outward; the compiled enclosure holds the arb value of the exact polynomial
    bank = _bank(space, text)
    assert np.any(bank.clo < bank.chi)
    cb = codegen.compile_bank(bank)
    polys, _ = _exact_polys(space)
    old = flint.ctx.prec
    flint.ctx.prec = 200
    try:
        y = y_of()
        L, H = codegen.sample_boxes(codegen.default_domain(bank.names), 40, seed=13)
        lo, hi = L.T.copy(), H.T.copy()
        lo = np.vstack([lo, lo[:10]])
        hi = np.vstack([hi, lo[:10]])                         # and ten point boxes
        OL, OH = cb.enclose(lo, hi)
        for i in range(lo.shape[0]):
            for p in _points(lo[i], hi[i], rng, extra=1):
                point = [flint.arb(float(v)) for v in p]
                point[1] = y
                for k, poly in enumerate(polys):
                    ball = _arb_value(poly, point)
                    assert OL[i, k] < ball.lower() and ball.upper() < OH[i, k], (i, k)
    finally:
        flint.ctx.prec = old


def test_rounding_intrinsics_are_the_interval_primitive():
    # the generated code's _rdn / _rup / _rdnp give certify.intervals' round_down /
    # round_up bit for bit on finite floats (the fast path sees no others)
    import numba
    from certify import intervals as ia

    @numba.njit
    def both(x):
        return (codegen._rdn(x), ia.round_down(x), codegen._rup(x), ia.round_up(x),
                codegen._rdnp(x), max(ia.round_down(x), 0.0))

    rng = np.random.default_rng(4)
    bits = rng.integers(0, 2 ** 63 - 1, 2000, dtype=np.int64)
    vals = bits.view(np.float64)
    vals = vals[np.isfinite(vals)]
    vals = np.concatenate([vals, -vals, [0.0, -0.0, 5e-324, -5e-324, 1.0, -1.0,
                                                     2.2250738585072014e-308, 0.1,
                                                     1.7976931348623157e308]])
    for v in vals:
        a, b, c, d, e, f = both(float(v))
        assert a == b and c == d and e == f, v
        assert a < v < c


# --- runtime-coefficient kernels (the box tests' kernels) ---------------------------
def _check_one_box_kernel(kern, bank, space, rng, n_random):
    """Exact values inside a one-box kernel's enclosures (slice y = 1/2), never much
    wider than the interpreter; returns the number of values checked."""
    polys, _ = _exact_polys(space)
    lo, hi = special_boxes(bank, rng, n_random=n_random)
    IL, IH = codegen.interpret(bank, lo, hi)
    checked = 0
    for i in range(lo.shape[0]):
        ol, oh = kern.enclose(lo[i], hi[i])
        w, wi = oh - ol, IH[i] - IL[i]
        fin = np.isfinite(wi)
        assert np.all(w[fin] <= FACTOR * wi[fin] + SLACK * np.abs(IH[i][fin]) + 1e-300)
        for p in _points(lo[i], hi[i], rng, extra=1):
            if not np.all(np.isfinite(p)) or np.max(np.abs(p)) > 1e30:
                continue
            args = [_fq(v) for v in p]
            args[1] = flint.fmpq(1, 2)
            for k, poly in enumerate(polys):
                assert _contains(ol[k], oh[k], poly(*args)), (i, k, lo[i], hi[i])
                checked += 1
    return checked


@pytest.mark.parametrize("compile_kind", [codegen.compile_runtime, codegen.compile_block])
@pytest.mark.parametrize("name", list(BANKS))
def test_runtime_kernel_contains_exact_values(name, compile_kind, rng):
    # the one-box kernel and the block kernel the box tests call: exact values
    # inside, about the interpreter's width (the order is chosen on the pattern)
    space, sl, _ = BANKS[name]
    bank = _bank(space, sl)
    assert _check_one_box_kernel(compile_kind(bank), bank, space, rng, 40) > 500


@pytest.mark.parametrize("name", list(BANKS))
def test_block_kernel_is_the_one_box_kernel_box_by_box(name, rng):
    # the same floats box by box (same evaluation orders, loops split for
    # vectorisation), and (-inf, inf) exactly where the one-box kernel refuses
    space, sl, _ = BANKS[name]
    bank = _bank(space, sl)
    rt, rb = codegen.compile_runtime(bank), codegen.compile_block(bank)
    assert rb.kind == "block" and rb.cf is not None and np.array_equal(rb.cf, rt.cf)
    lo, hi = special_boxes(bank, rng, n_random=200)
    lo = np.concatenate([lo, [[1.0] * rt.nv, [-math.inf] * rt.nv]])
    hi = np.concatenate([hi, [[0.0] * rt.nv, [1.0] * rt.nv]])   # a reversed box, an infinite end
    L, H = np.ascontiguousarray(lo.T), np.ascontiguousarray(hi.T)
    n = L.shape[1]
    OL, OH = np.full((rt.npoly, n + 1), 7.0), np.full((rt.npoly, n + 1), 7.0)
    assert rb.box(L, H, n, rb.cf, OL, OH) == 0
    assert np.all(OL[:, n] == 7.0) and np.all(OH[:, n] == 7.0)    # nothing past m
    refused = 0
    for i in range(n):
        ol, oh = np.empty(rt.npoly), np.empty(rt.npoly)
        if rt.box(lo[i].copy(), hi[i].copy(), rt.cf, ol, oh):
            refused += 1
            assert np.all(OL[:, i] == -math.inf) and np.all(OH[:, i] == math.inf), i
        else:
            assert np.array_equal(ol, OL[:, i]) and np.array_equal(oh, OH[:, i]), i
    assert refused >= 2


def test_runtime_kernel_serves_every_geometry(rng):
    # one compiled kernel for the banks of two geometries: the coefficients differ,
    # each enclosure holds its own geometry's exact values
    g1, g2 = Geometry(), Geometry(l2=2.5, l3=3.5, a=1.25, b=0.75)
    b1, b2 = kernel_polynomials(g1)[0], kernel_polynomials(g2)[0]
    r1, r2 = codegen.compile_runtime(b1), codegen.compile_runtime(b2)
    assert r1.key == r2.key and r1.kernel is r2.kernel
    assert not np.array_equal(r1.cf, r2.cf)
    lo = np.array([0.3, -0.4, 0.2, 0.5])
    hi = np.array([0.5, -0.1, 0.4, 0.7])
    for g, rb in ((g1, r1), (g2, r2)):
        polys, _ = bank_polynomials(g, 0)
        ol, oh = rb.enclose(lo, hi)
        for p in _points(lo, hi, rng):
            args = [_fq(v) for v in p]
            for k, poly in enumerate(polys):
                assert _contains(ol[k], oh[k], poly(*args)), (g, k)
    assert not np.array_equal(r1.enclose(lo, hi)[0], r2.enclose(lo, hi)[0])
    # a coefficient of another sign class is another kernel (the products branch on it)
    clo, chi = b1.clo.copy(), b1.chi.copy()
    clo[0], chi[0] = -abs(clo[0]) - 1.0, abs(chi[0]) + 1.0
    other = PolyBank(b1.names, b1.exps, clo, chi, b1.coef, b1.offsets, b1.dmax)
    assert codegen.runtime_key(other) != r1.key


def test_runtime_kernel_outside_the_fast_path_gives_sound_enclosures():
    # boxes the kernel refuses, through RuntimeBank.enclose: the empty box gives
    # the empty set, a box with an infinite end still holds the exact values
    bank = _bank(0, "y=0.5")
    rb = codegen.compile_runtime(bank)
    ol, oh = rb.enclose(np.full(4, math.nan), np.full(4, math.nan))
    assert np.all(np.isnan(ol)) and np.all(np.isnan(oh))
    lo, hi = np.array([-math.inf, 0.5, 0.0, 0.0]), np.array([1.0, 0.5, 1.0, 1.0])
    ol, oh = rb.enclose(lo, hi)
    polys, _ = _exact_polys(0)
    for p in ([0.5, 0.5, 0.25, 0.75], [-1e6, 0.5, 1.0, 0.0], [1.0, 0.5, 0.0, 1.0]):
        args = [_fq(v) for v in p]
        args[1] = flint.fmpq(1, 2)
        for k, poly in enumerate(polys):
            assert _contains(ol[k], oh[k], poly(*args)), (p, k)


def test_row_kernel_contains_exact_values(rng):
    # the row kernel (one polynomial per call, the fibre test's) on a bank with
    # exact values: the paper's workspace forms, y = 1/2
    bank = _bank(0, "y=0.5")
    rk = codegen.compile_rows(bank)
    assert rk.kind == "rows" and rk.npoly == len(bank.offsets) - 1
    assert _check_one_box_kernel(rk, bank, 0, rng, 30) > 500


def test_kernels_refuse_boxes_outside_their_fast_path():
    # a box the straight-line code may not take (reversed, non-finite, huge ends)
    # makes a kernel return 1 and write nothing; the callers then decide nothing
    bank = _bank(0, "y=0.5")
    rb, rk = codegen.compile_runtime(bank), codegen.compile_rows(bank)
    M = rb.cf[-1]
    ol, oh = np.full(rb.npoly, 7.0), np.full(rb.npoly, 7.0)
    out = np.full(2, 7.0)
    for lo, hi in (([1.0, 0.5, 0.5, 0.5], [0.0, 0.5, 0.6, 0.6]),
                   ([-math.inf, 0.5, 0.0, 0.0], [1.0, 0.5, 1.0, 1.0]),
                   ([2 * M, 0.5, 0.0, 0.0], [3 * M, 0.5, 0.5, 0.5]),
                   ([math.nan] * 4, [math.nan] * 4)):
        lo, hi = np.array(lo), np.array(hi)
        assert rb.box(lo, hi, rb.cf, ol, oh) == 1
        assert rk.box(0, np.ascontiguousarray(np.column_stack([lo, hi])), rk.cf, out) == 1
    assert np.all(ol == 7.0) and np.all(oh == 7.0) and np.all(out == 7.0)
    assert rk.box(rk.npoly, np.zeros((4, 2)), rk.cf, out) == 1      # no such row
    ok = np.array([0.1, 0.5, 0.2, 0.3]), np.array([0.2, 0.5, 0.3, 0.4])
    assert rb.box(*ok, rb.cf, ol, oh) == 0 and np.all(ol <= oh)


def test_tiny_coefficients_do_not_admit_overflowing_boxes(rng):
    # coefficients ~1e-250: the powers of a box end near the old safe magnitude
    # overflowed before any coefficient multiplied them (a finite enclosure that
    # missed the value); now such a box is refused or enclosed correctly
    from fractions import Fraction as F
    terms = [((3, 1), (-8.804296747759655e-251, 8.804296747759655e-251)),
             ((1, 3), (9.852456181293966e-251, 9.852456181293966e-251)),
             ((3, 4), (9.65139451468316e-251, 9.65139451468316e-251))]
    ex = np.array([e for e, _ in terms], dtype=np.int64)
    clo = np.array([c[0] for _, c in terms])
    chi = np.array([c[1] for _, c in terms])
    bank = PolyBank(("x", "y"), ex, clo, chi, (clo + chi) / 2, np.array([0, 3]), 4)
    lo = np.array([-2.2418177544050722e+79, -5.393539001117211e+78])
    hi = np.array([2.175884117282376e+79, 1.384983802649893e+78])
    for kern in (codegen.compile_runtime(bank), codegen.compile_rows(bank),
                 codegen.compile_block(bank)):
        ol, oh = kern.enclose(lo, hi)
        for x in (lo[0], hi[0]):
            for y in (lo[1], hi[1]):
                v = sum(F(c[0]) * F(x) ** e[0] * F(y) ** e[1] for e, c in terms)
                assert _contains(ol[0], oh[0], v)
    # a linear bank of tiny coefficients: a safe magnitude, no overflow in computing it
    one = PolyBank(("x",), np.array([[1]]), np.array([1e-300]), np.array([1e-300]),
                   np.array([1e-300]), np.array([0, 1]), 1)
    assert 1.0 <= codegen.safe_magnitude(one) <= 2.0 ** 1000


def test_runtime_kernel_of_a_bank_with_an_empty_polynomial():
    R = flint.fmpq_mpoly_ctx.get(("u", "w"), "lex")
    u, w = R.gens()
    bank = PolyBank.from_flint([u * w - 1, R.constant(0), u ** 2], ("u", "w"))
    for kern in (codegen.compile_runtime(bank), codegen.compile_rows(bank),
                 codegen.compile_block(bank)):
        ol, oh = kern.enclose(np.array([0.5, 1.0]), np.array([1.0, 2.0]))
        assert ol[1] == 0.0 and oh[1] == 0.0
        assert ol[0] <= -0.5 and 1.0 <= oh[0] and ol[2] <= 0.25 and 1.0 <= oh[2]


def test_box_kernels_refuse_a_bank_the_scratch_cannot_hold():
    from certify.boxes import box_kernels
    bank = _bank(0, "y=0.5")
    with pytest.raises(ValueError, match="has 4 polynomials in 3 variables"):
        box_kernels(bank, 1)          # a workspace bank for a joint box test


def test_row_kernels_serve_every_design_of_one_pattern():
    # the fibre bank's row kernel depends on the exponents alone: two designs of
    # the RPR-2PRR whose coefficients fall in different sign classes share it,
    # and each design's enclosures hold its own exact values (the cf array)
    from certify import fibre as fb
    from certify.derive import derive
    from certify.mechanism import load
    m0 = load("rpr2prr")
    banks = [fb.pack(derive(m0.with_params(p))).bank
             for p in ({"a": "1/2", "b": "1/3"}, {"a": "7/10", "b": "2"})]
    assert all(int(b.offsets[-1]) <= fb.ROW_KERNEL_TERMS for b in banks)
    b1, b2 = banks
    assert np.array_equal(b1.exps, b2.exps) and np.array_equal(b1.offsets, b2.offsets)
    classes = [[codegen.sign_class(lo, hi) for lo, hi in zip(b.clo, b.chi)] for b in banks]
    assert classes[0] != classes[1]                 # the sign classes differ ...
    assert codegen.runtime_key(b1, "rows") == codegen.runtime_key(b2, "rows")
    assert codegen.runtime_key(b1, "runtime") != codegen.runtime_key(b2, "runtime")
    r1, r2 = codegen.compile_rows(b1), codegen.compile_rows(b2)
    assert r1.kernel is r2.kernel and not np.array_equal(r1.cf, r2.cf)
    # ... and one kernel encloses each design's polynomials with its own cf
    V = np.ascontiguousarray(np.column_stack([np.full(len(b1.names), 0.25),
                                              np.full(len(b1.names), 0.5)]))
    mid = V.mean(axis=1)[None, :]
    for b, r in ((b1, r1), (b2, r2)):
        # the interpreter at the box's midpoint: an enclosure of the exact value
        # there, which the row kernel's enclosure over the box must meet
        ref_lo, ref_hi = codegen.interpret(b, mid, mid)
        for k in range(len(b.offsets) - 1):
            out = np.empty(2)
            assert r.box(k, V, r.cf, out) == 0
            assert out[0] <= ref_hi[0, k] and ref_lo[0, k] <= out[1], k

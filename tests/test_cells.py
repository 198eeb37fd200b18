"""``udom cells`` and :mod:`certify.cells`: the exact curves of the RPR-2PRR's design
plane, their certified enclosure, the cells and their certified counts.

Every count compared here is computed in the test by the certified cusp search
(:func:`certify.cells.count_at`, i.e. :func:`certify.triple.find_cusps`); the
only numbers taken from elsewhere are the bisection brackets of docs/atlas.md,
which the cells must reproduce. Small depths: each test takes a few seconds once
the kernels are compiled.
"""
import json
import random
import sys
from fractions import Fraction

import flint
import pyarrow.parquet as pq
import pytest

from certify.cells import (Range, count_at, cusp_system, design_cells, parse_ranges,
                           partition, sign_on_box, slice_values)
from certify.errors import InputError
from certify.mechanism import load
from cli_runner import udom

SLICE = "alpha2=asin(1/6)"
RECT = "a=0.1:2.2,b=0:3.2"
#: docs/atlas.md, "Where the cusp count changes": the atlas's bisection brackets
#: (a, b below, b above), each 0.0012 wide
BRACKETS = [("0.25", "0.18242", "0.18359"), ("0.25", "3.01719", "3.01836"),
            ("1", "0.22461", "0.22578"), ("1", "2.83320", "2.83437"),
            ("2", "0.23516", "0.23633"), ("2", "2.66445", "2.66563")]


@pytest.fixture(scope="module")
def mech():
    return load("rpr2prr")


@pytest.fixture(scope="module")
def system(mech):
    return cusp_system(mech, SLICE, ("a", "b"))


@pytest.fixture(scope="module")
def cells(mech):
    return design_cells(mech, SLICE, parse_ranges(RECT, mech), 6)


def _value(p, point):
    D = p.context()
    subs = [D.constant(flint.fmpq(Fraction(point[n]).numerator, Fraction(point[n]).denominator))
            for n in D.names()]
    v = p.compose(*subs, ctx=D)
    return Fraction(0) if v.is_zero() else Fraction(str(v.leading_coefficient()))


# --- the exact derivation --------------------------------------------------------
def test_the_derivation_checks_itself(system):
    # the reduction agrees with certify.derive, and the Jacobian identity of the
    # module notes holds as a polynomial identity
    assert system.facts and all(f["holds"] for f in system.facts), system.facts
    assert system.length_joint == "rho1" and system.angle_joint == "alpha3"
    assert system.w == "cos_alpha3"


def test_the_reduction_agrees_with_derive_at_another_design(mech):
    other = mech.with_params({"a": "7/5", "b": "2/9"})
    s = cusp_system(other, SLICE, ("a", "b"))
    assert s.facts[0]["holds"]


def test_the_degenerate_curves_are_where_the_projection_has_a_double_root(system):
    # each quadratic curve marked 'degenerate' is linear in a: at b = 1/8 its point
    # a* makes the projection's factor in t have a repeated root; a* + 1 does not
    R = system.roots[0].context()
    f = system.roots[0]
    deg = [c for c in system.curves if "degenerate" in c.events and c.degree == 2]
    assert deg
    b = Fraction(1, 8)
    for c in deg:
        D = c.polynomial.context()
        on_b = c.polynomial.compose(D.gen(0), D.constant(flint.fmpq(1, 8)), ctx=D)
        slope = _value(on_b.derivative("a"), {"a": 0, "b": b})
        a = -_value(on_b, {"a": 0, "b": b}) / slope
        assert _value(c.polynomial, {"a": a, "b": b}) == 0

        def at(av):
            return f.compose(R.gen(0), R.constant(flint.fmpq(av.numerator, av.denominator)),
                             R.constant(flint.fmpq(b.numerator, b.denominator)), ctx=R)
        g = at(a)
        assert not g.gcd(g.derivative("t")).is_constant(), (c.text, a)
        h = at(a + 1)
        assert h.gcd(h.derivative("t")).is_constant()


def test_every_event_kind_is_derived(system):
    kinds = {e.split()[0] for c in system.curves for e in c.events}
    assert {"degenerate", "joint", "domain", "fibre", "projection"} <= kinds


def test_slice_values_are_exact():
    m = load("rpr2prr")
    assert slice_values(m, "alpha2=asin(1/6)")[1] == {"cos_alpha2": None,
                                                      "sin_alpha2": Fraction(1, 6)}
    assert slice_values(m, "alpha2=acos(3/5)")[1] == {"cos_alpha2": Fraction(3, 5),
                                                      "sin_alpha2": Fraction(4, 5)}
    assert slice_values(m, "alpha2=pi - asin(1/6)")[1] == {"cos_alpha2": None,
                                                           "sin_alpha2": Fraction(1, 6)}
    assert slice_values(m, "alpha2=0.5")[1] == {"cos_alpha2": None, "sin_alpha2": None}
    with pytest.raises(InputError):
        cusp_system(m, "alpha2=0.5", ("a", "b"))       # sin(1/2) is irrational


@pytest.mark.parametrize("name,slice_text", [("3rpr", "rho1=17"), ("fivebar", None)])
def test_other_structures_are_refused_in_one_line(name, slice_text):
    m = load(name)
    names = tuple(k for k, _ in m.params[:2])
    with pytest.raises(InputError) as e:
        cusp_system(m, slice_text, names)
    assert "\n" not in str(e.value)


def test_sign_on_box_is_a_proof():
    R = flint.fmpq_mpoly_ctx.get(("a", "b"), "lex")
    a, b = R.gens()
    p = 4 * a * b - a + 2 * b * b
    rnd = random.Random(7)
    for _ in range(300):
        lo = [Fraction(rnd.randint(-40, 40), 16) for _ in range(2)]
        hi = [x + Fraction(rnd.randint(1, 40), 64) for x in lo]
        s = sign_on_box(p, [flint.fmpq(x.numerator, x.denominator) for x in lo],
                        [flint.fmpq(x.numerator, x.denominator) for x in hi])
        if s == 0:
            continue
        for _ in range(5):
            pt = {n: lo[k] + (hi[k] - lo[k]) * Fraction(rnd.randint(0, 64), 64)
                  for k, n in enumerate(("a", "b"))}
            v = _value(p, pt)
            assert v != 0 and (v > 0) == (s > 0)


# --- the cells ------------------------------------------------------------------------
def test_cells_cover_the_rectangle_with_the_curves(cells, mech):
    part = cells.partition
    total = Fraction(0)
    for lv, i, j, _ in part.regular + [c[:3] + (None,) for c in part.critical]:
        lo, hi = part.box(lv, i, j)
        total += (hi[0] - lo[0]) * (hi[1] - lo[1])
    assert total == Fraction(21, 10) * Fraction(16, 5)
    assert sum(c["area"] for c in cells.cells) < total
    assert all(c["status"] == "certified" and c["count"] is not None for c in cells.cells)
    # the regular boxes: every curve has a proved sign there, or no real solution
    for lv, i, j, why in part.regular[:200]:
        lo, hi = (tuple(flint.fmpq(v.numerator, v.denominator) for v in e)
                  for e in part.box(lv, i, j))
        if why == "curves":
            assert all(sign_on_box(c.polynomial, lo, hi) != 0 for c in cells.system.curves)


def test_a_random_design_in_each_cell_has_the_cells_count(cells):
    rnd = random.Random(20261212)
    part = cells.partition
    for cell in cells.cells:
        boxes = [b for b in part.regular
                 if cells.labels[b[1] * 2 ** (part.depth - b[0]),
                                 b[2] * 2 ** (part.depth - b[0])] == cell["id"]]
        lv, i, j, _ = rnd.choice(boxes)
        lo, hi = part.box(lv, i, j)
        point = {r.name: lo[k] + (hi[k] - lo[k]) * Fraction(rnd.randint(1, 99), 100)
                 for k, r in enumerate(cells.ranges)}
        assert cell["id"] in cells.locate(point)
        got = count_at(cells.system, point)
        assert got["status"] == "certified", got
        assert got["count"] == cell["count"], (point, got, cell)


@pytest.mark.parametrize("a,b0,b1", BRACKETS)
def test_the_atlas_brackets_lie_on_the_curves(cells, a, b0, b1):
    lo = {"a": Fraction(a), "b": Fraction(b0)}
    hi = {"a": Fraction(a), "b": Fraction(b1)}
    c0, c1 = count_at(cells.system, lo), count_at(cells.system, hi)
    assert c0["status"] == c1["status"] == "certified"
    assert c0["count"] != c1["count"]
    counts = {c["id"]: c["count"] for c in cells.cells}
    for point, res in ((lo, c0), (hi, c1)):
        # an end in a cell has the cell's count
        assert all(counts[i] == res["count"] for i in cells.locate(point))
    # a curve kept by the critical boxes changes sign exactly between the two ends,
    # and its critical boxes meet the segment
    part = cells.partition
    kept = {k for *_, alive in part.critical for k in alive}
    crossing = [k for k in kept if (_value(cells.system.curves[k].polynomial, lo) > 0)
                != (_value(cells.system.curves[k].polynomial, hi) > 0)]
    assert crossing
    meets = False
    for lv, i, j, alive in part.critical:
        (alo, blo), (ahi, bhi) = part.box(lv, i, j)
        if alo <= lo["a"] <= ahi and blo <= hi["b"] and lo["b"] <= bhi \
                and set(alive) & set(crossing):
            meets = True
    assert meets


def test_an_undecided_count_is_never_a_number(mech):
    c = design_cells(mech, SLICE, parse_ranges(RECT, mech), 3, max_boxes=5)
    assert c.cells
    for cell in c.cells:
        assert cell["status"] == "undecided" and cell["count"] is None and cell["message"]


def test_a_partition_stopped_by_its_budget_stays_valid(system, mech):
    ranges = parse_ranges(RECT, mech)
    part = partition(system, ranges, 8, budget=0.0)
    assert part.stopped and not part.regular and len(part.critical) == 1


def test_parse_ranges_refuses_bad_input(mech):
    for text in ("a=1:1,b=0:1", "a=1:2", "a=1:2,z=0:1", "a=1:2,a=2:3", "a=1,b=0:1",
                 "a=-1:2,b=0:1"):
        with pytest.raises(InputError):
            parse_ranges(text, mech)
    with pytest.raises(InputError):
        parse_ranges("a=1:2,b=0:1", mech, fixed=("b",))
    assert parse_ranges("a=1/10:2,b=0:1", mech)[0] == Range("a", Fraction(1, 10),
                                                            Fraction(2))


# --- the command ---------------------------------------------------------------------
BAD = [
    ["--vary", "a=1:2"],                                 # one parameter
    ["--vary", "a=2:1,b=0:1"],                           # lo >= hi
    ["--vary", "a=0.1:2.2,b=0:3.2", "--depth", "0"],
    ["--vary", "a=0.1:2.2,b=0:3.2", "--depth", "13"],
    ["--vary", "a=0.1:2.2,b=0:3.2", "--budget", "-1"],
    ["--vary", "a=0.1:2.2,b=0:3.2", "--slice", "alpha2=0.5"],
    ["--vary", "a=0.1:2.2,b=0:3.2", "--slice", "rho1=1"],
    ["--vary", "d1=15:17,d2=15:17", "--mechanism", "3rpr", "--slice", "rho1=17"],
]


@pytest.mark.parametrize("argv", BAD)
def test_bad_input_is_one_line_and_status_2(argv, tmp_path):
    r = udom("cells", *argv, "-o", tmp_path / "c.parquet")
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("udom: error:"), r.stderr
    assert not (tmp_path / "c.parquet").exists()


def test_bad_output_path_is_refused(tmp_path):
    r = udom("cells", "--vary", RECT, "-o", tmp_path / "c.csv")
    assert r.returncode == 2 and ".parquet" in r.stderr


def test_without_pyarrow_one_line(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    r = udom("cells", "--vary", RECT, "-o", tmp_path / "c.parquet")
    assert r.returncode == 2 and "udom[atlas]" in r.stderr and r.stderr.count("\n") == 1


def test_the_command_writes_the_cells(tmp_path):
    out, png = tmp_path / "c.parquet", tmp_path / "c.png"
    r = udom("cells", "--vary", RECT, "--depth", "4", "-o", out, "--plot", png, "--json")
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    t = pq.read_table(out)
    rows = t.to_pylist()
    assert len(rows) == len(summary["cells"]) and png.stat().st_size > 0
    meta = json.loads(t.schema.metadata[b"udom_cells"])
    assert meta["curves"] == summary["curves"]
    for row, cell in zip(rows, summary["cells"]):
        assert row["id"] == cell["id"] and row["count"] == cell["count"]
        assert row["status"] == cell["status"]
        assert row["a_exact"] == cell["point"]["a"] and row["b_exact"] == cell["point"]["b"]
        assert row["a_min"] <= row["a"] <= row["a_max"]
        assert row["b_min"] <= row["b"] <= row["b_max"]
        assert row["area"] > 0
    r = udom("cells", "--vary", RECT, "--depth", "3", "-o", out)
    assert r.returncode == 0 and "cells of a=1/10:11/5, b=0:16/5" in r.stdout

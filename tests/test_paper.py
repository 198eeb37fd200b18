"""verify-paper: exact checks, and proof that they can fail."""
import flint
import pytest

from certify import paper
from octree import Geometry


def test_every_check_passes_for_the_paper_geometry():
    checks = paper.verify_paper()
    assert len(checks) == 7
    assert all(c.passed is True for c in checks), [c.line() for c in checks]


def test_other_geometry_keeps_the_facts_and_skips_the_printed_polynomials():
    checks = {c.name: c for c in paper.verify_paper(Geometry(2.5, 3, 0.5, 1.5))}
    facts = [c for c in checks.values() if "model fact" in c.source and c.passed is not None]
    assert facts and all(c.passed for c in facts)
    assert sum(c.passed is None for c in checks.values()) == 3


@pytest.mark.parametrize("old,new", [("558*C3**2*C2**2", "585*C3**2*C2**2"),
                                     ("- 7168", "- 7169"), ("(36*C2**2 - 32", "(36*C2**2 - 31")])
def test_a_misprint_in_eq11_is_detected(old, new):
    assert old in paper.EQ11_TEXT
    e = paper._eq11_in_joint(Geometry(), paper.EQ11_TEXT.replace(old, new, 1))
    from certify.algebra import joint_discriminant
    jd, _ = joint_discriminant(Geometry())
    assert paper.ratio(jd, e) is None
    assert paper.ratio(jd, paper._eq11_in_joint(Geometry())) is not None


def test_a_misprint_in_sc_is_detected(monkeypatch):
    monkeypatch.setattr(paper, "S_C_TEXT", paper.S_C_TEXT.replace("184*x*c", "148*x*c"))
    checks = {c.name: c for c in paper.verify_paper()}
    assert checks["S_C (IV.E) = k * derived S_C"].passed is False


def test_parse_poly_refuses_what_is_not_a_polynomial():
    from certify.algebra import ring
    R = ring(("x", "y"))
    x, y = R.gens()
    assert paper.parse_poly("2*x**2 - y/3", R) == 2 * x ** 2 - y * flint.fmpq(1, 3)
    for bad in ("x**y", "x/y", "__import__('os')", "z + 1", "x**-1"):
        with pytest.raises(ValueError):
            paper.parse_poly(bad, R)


def _pi_w_check():
    return {c.name: c for c in paper.verify_paper()}[
        "pi_W(S_s) = {y = +-l2, x + b cos(phi) = +-l3}"]


@pytest.mark.parametrize("printed", [
    ("y - 3", "y - 3", "2*(c - 3 + x)", "2*(c + 3 + x)"),    # y + 3 dropped, y - 3 twice
    ("y - 3", "y + 3", "2*(c - 3 + x)"),                     # one left out
    ("y - 3", "y + 3", "2*(c - 3 + x)", "2*(c + 3 + x)", "y - 3"),  # one printed twice
    ("y - 3", "y + 3", "2*(c - 3 + x)", "0"),                # a zero matches nothing
])
def test_pi_w_ss_is_compared_both_ways(monkeypatch, printed):
    assert _pi_w_check().passed is True        # the transcription as printed
    monkeypatch.setattr(paper, "PI_W_SS_TEXTS", printed)
    assert _pi_w_check().passed is False


def test_match_both_ways_pairs_distinct_partners():
    from certify.algebra import ring
    R = ring(("x", "y"))
    x, y = R.gens()
    derived = [y - 3, y + 3, x + 1]
    # a permutation, scaled: every one has its own partner
    assert paper.match_both_ways([2 * (x + 1), -(y - 3), 5 * y + 15], derived) == [2, 0, 1]
    # each printed one equals SOME derived one, but not one to one
    assert paper.match_both_ways([y - 3, y - 3, x + 1], derived) is None
    assert paper.match_both_ways([y - 3, y + 3], derived) is None
    assert paper.match_both_ways([], []) == []
    assert paper.ratio(R.constant(0), y - 3) is None

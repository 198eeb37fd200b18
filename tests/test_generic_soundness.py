"""Soundness of the certifier of maps of any mechanism (review findings).

Each test builds a case where an earlier certifier reported a fact it had not
proved: a slice value outside its own enclosure, leaves outside the region,
per-mode counts carried through boxes proved only per det A sign, a bridge
outside the domain proof, straddles resting on points off the slice, derived
parameters rounded and trusted.
"""
from dataclasses import replace
from fractions import Fraction

import numpy as np
import pytest

from certify.errors import InputError
from certify.maps import certify_map
from certify.mechanism import load
from octree.generic import pipeline


@pytest.fixture(scope="module")
def fivebar():
    return pipeline(load("fivebar"))


@pytest.fixture(scope="module")
def fb_joint(fivebar):
    return fivebar.build_map("joint", depth=4)


def _with_leaf(m, level, coord):
    """A copy of m with one more leaf (level, coords) labelled as leaf 0."""
    def ext(a, v):
        return np.concatenate([a, np.array([v], dtype=a.dtype).reshape((1,) + a.shape[1:])])
    return replace(m, level=ext(m.level, level), coords=ext(m.coords, coord),
                   label=ext(m.label, m.label[0]), proven=ext(m.proven, 0),
                   seen=ext(m.seen, m.seen[0]), status=None)


@pytest.mark.parametrize("level, coord", [(4, (16, 0)), (4, (-1, 3)), (9, (0, 0)),
                                          (-1, (0, 0))])
def test_leaf_outside_region_refused(fb_joint, tmp_path, level, coord):
    """A leaf outside the region (coordinates past 2**level, or a level outside
    [min_depth, depth]) is refused: by certify_map in memory, by Map.load
    from a file (one line naming the file)."""
    bad = _with_leaf(fb_joint, level, coord)
    with pytest.raises(InputError):
        certify_map(bad)
    path = tmp_path / "bad.npz"
    bad.save(path)
    from octree.generic import load_map
    with pytest.raises(InputError) as e:
        load_map(path)
    assert str(path) in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize("text", ["rho1=17.5000000000000000001", "rho1=35/3", "rho1=17.5",
                                  "rho1=sqrt(306.2500000000000000001)"])
def test_exact_slice_inside_enclosure(text):
    """The exact slice value (where the factors are substituted) lies in the
    enclosure the box tests and the domain proof use, and the enclosure holds
    the value of the text as written."""
    from certify.generic_maps import MechanismProver
    from certify.mechanism import exact_eval
    m = pipeline(load("3rpr")).build_map("joint", text, depth=2)
    p = MechanismProver(m)
    if p.exact_slice is not None:
        assert Fraction(p.flo[0]) <= p.exact_slice <= Fraction(p.fhi[0])
    _, ball = exact_eval(text.split("=")[1], {})
    lo, hi = p.flo[0], p.fhi[0]
    assert (ball > lo and ball < hi) or (lo == hi and ball == lo)
    from certify.generic_maps import slice_value
    assert slice_value(text, False) == (p.exact_slice, lo, hi)


def test_bridge_inside_domain_proof(monkeypatch):
    """A thin non-zero angle slice counts on a bridge box reaching into a slab
    off the slice; the domain proof (no solution on the pose domain's
    boundary) must cover the joints of that slab, not the thin slice alone."""
    import certify.generic_maps as gm
    faces = []
    original = gm._domain_cells

    def record(bk, ints, roles, owner, nvar, box, scale, budget):
        faces.append(box.copy())
        return original(bk, ints, roles, owner, nvar, box, scale, budget)
    monkeypatch.setattr(gm, "_domain_cells", record)
    monkeypatch.setattr(gm, "_DOMAIN", {})
    m = pipeline(load("rpr2prr")).build_map("joint", "alpha2=0.5", depth=3)
    p = gm.MechanismProver(m)
    blo, bhi, bridge = p.count_box(0)
    assert bridge and blo[1] < bhi[1]
    p.domain_proved()
    assert faces
    nd = p.ndof
    for box in faces:
        for j in range(nd):
            assert box[nd + j, 0] <= blo[j] and bhi[j] <= box[nd + j, 1]


class _Spy:
    """The exact solver, keeping the last pose label it gave."""

    def __init__(self, ex):
        self.ex, self.last = ex, None

    def pose_label(self, *a):
        self.last = self.ex.pose_label(*a)
        return self.last

    def __getattr__(self, name):
        return getattr(self.ex, name)


@pytest.fixture(scope="module")
def rpr_short(tmp_path_factory):
    """The 3-RPR with legs of at most 30 (the pose domain's edge out of reach:
    the domain proof holds, so workspace counts are proved)."""
    from certify.mechanism import builtin_path
    text = builtin_path("3rpr").read_text().replace('domain = ["0", "rho_max"]',
                                                    'domain = ["0", "30"]')
    text = text.replace('name = "3rpr"', 'name = "3rpr-short"')
    f = tmp_path_factory.mktemp("mech") / "3rpr_short.toml"
    f.write_text(text)
    return pipeline(load(str(f)))


@pytest.mark.parametrize("text, seam", [("x=1", False),          # thin: bridge boxes
                                        ("y=sqrt(200)", True)])  # phi periodic: the seam
def test_per_mode_count_needs_level2_on_bridge_and_seam(rpr_short, text, seam):
    """A count per mode (dkp_in_aspect) is carried through a bridge box and the
    seam's widened boxes only where these have level-2 proofs: with their proofs
    weakened to level 1 (still true), it is not carried (unless the pose's
    solution is the only one of its det A sign)."""
    from certify.generic_maps import MechanismProver
    from certify.maps import periodic_edges
    m = rpr_short.build_map("workspace", text, depth=5)
    p = MechanismProver(m, straddle_budget_s=0)
    signs = p.signs()
    orig = p.signs

    def weak(levels=None, coords=None, widen=False, fixed=None, whole=None, strong=False):
        s = orig(levels, coords, widen, fixed, whole, strong)
        if fixed is not None or widen:
            s[:, 2] = np.minimum(s[:, 2], 1)
        return s
    p.signs = weak
    edge = periodic_edges(m)[0]
    cand = np.flatnonzero(p.count_ok(signs))
    if seam:
        cand = cand[edge[cand]]
    wide = signs.copy()
    wide[edge] = weak(m.level[edge], m.coords[edge], widen=True)
    p.seam = (edge, wide)
    cand = cand[:40]
    p.prepare_counts(cand, signs)
    p.exact = _Spy(p.exact)
    checked = 0
    for leaf in cand:
        members = np.array([leaf])
        if not p._strong(members):
            continue
        v = p.count(int(leaf), members)
        if v is not None and p.exact.last is not None and p.exact.last[4] != 1:
            checked += 1
            assert v[1] == -1
    assert checked > 0


class _JointSpy:
    """The exact solver, keeping the joint points it labels."""

    def __init__(self, ex):
        self.ex, self.points = ex, []

    def joint_label(self, qv):
        self.points.append(qv)
        return self.ex.joint_label(qv)

    def pose_label(self, *a):
        self.points.append(a)
        return self.ex.pose_label(*a)

    def unreachable(self, *a):
        self.points.append(a)
        return self.ex.unreachable(*a)

    def __getattr__(self, name):
        return getattr(self.ex, name)


@pytest.mark.parametrize("space, text", [("joint", "rho1=sqrt(300)"),
                                         ("workspace", "y=sqrt(200)")])
def test_exact_straddles_stay_on_the_slice(rpr_short, space, text):
    """A slice whose value is irrational (an expression: its enclosure is a
    slab) holds no rational point: the exact labels of straddles would rest on
    points off the slice, so none is computed (the thin-point sign straddles,
    which keep the slice's enclosure, still run)."""
    from certify.generic_maps import MechanismProver
    m = rpr_short.build_map(space, text, depth=4)
    bnd = np.flatnonzero(m.label < 0)
    assert ((m.seen[bnd] >= 0).sum(axis=1) > 1).any()
    p = MechanismProver(m, straddle_budget_s=None)
    assert p.domain_proved()
    spy = _JointSpy(p.exact)
    p.exact = spy
    p.straddles(bnd)
    assert spy.points == []


def test_derived_parameters_exact_or_recorded():
    """A derived parameter is exact where its expression is rational (the
    3-RPR's p3x: the law of cosines in the sides), and an irrational one (p3y,
    a square root) is a short rational recorded with a proved bound on its
    distance to the true value; every certificate of the mechanism says so."""
    mech = load("3rpr")
    p = dict(mech.params)
    d1, d2, d3 = p["d1"], p["d2"], p["d3"]
    p3x = (d1 ** 2 + d3 ** 2 - d2 ** 2) / (2 * d1)
    assert mech.param_values["p3x"] == p3x
    assert "p3x" not in mech.rationalised
    q, bound = mech.rationalised["p3y"]
    assert mech.param_values["p3y"] == q and 0 < bound < Fraction(1, 10 ** 9)
    true_sq = d3 ** 2 - p3x ** 2          # p3y = sqrt(true_sq) > 0
    assert (q - bound) ** 2 <= true_sq <= (q + bound) ** 2
    m = pipeline(mech).build_map("joint", "rho1=17", depth=2)
    notes = certify_map(m).notes
    assert any("p3y" in n and str(q) in n for n in notes)


def test_sub_levels_checked():
    """The sub-box search stacks hold 1 + K (2^n - 1) entries: a depth K that
    would overflow them (or a negative one) is refused at construction."""
    from certify.generic_maps import MechanismProver
    m = pipeline(load("3rpr")).build_map("joint", depth=2)
    with pytest.raises(ValueError):
        MechanismProver(m, sub_levels=10)
    with pytest.raises(ValueError):
        MechanismProver(m, sub_levels=-1)
    assert MechanismProver(m, sub_levels=1).K == 1


def test_count_sign_disagreement_left_undecided(rpr_short):
    """An exact solution whose det A sign disagrees with the leaf's proved one
    (never expected) leaves the count unproved, with a note, instead of
    raising."""
    from certify.generic_maps import MechanismProver
    m = rpr_short.build_map("workspace", "y=sqrt(200)", depth=5)
    p = MechanismProver(m, straddle_budget_s=0)
    signs = p.signs()
    cand = np.flatnonzero(p.count_ok(signs))[:5]
    assert cand.size
    p.prepare_counts(cand, signs)

    class Flip(_Spy):
        def pose_label(self, *a):
            lab = self.ex.pose_label(*a)
            return None if lab is None else (lab[0], -lab[1]) + tuple(lab[2:])
    p.exact = Flip(p.exact)
    assert all(p.count(int(leaf), np.array([leaf])) is None for leaf in cand)
    assert any("det A sign" in n for n in p.notes)

"""Box loops that allocate their scratch once per block of boxes, not per box.

A kernel that reuses work arrays across the boxes of a block must give each
box the result it gets alone (fresh arrays): nothing may leak from one box to
the next. Each test runs a block of boxes in one call and then each box in a
call of its own, on mechanisms whose banks are compiled (RPR-2PRR) and
interpreted (five-bar, 3-RPR: the midpoint's power tables come from the
scratch, ``certify.fibre.power_tables``).
"""
import numba
import numpy as np
import pytest

from certify.generic_maps import MechanismProver
from certify.mechanism import load
from octree.generic import pipeline
from octree.roots import poly_roots, roots_work


@numba.njit
def _np_roots(c, deg):
    return np.roots(c[deg::-1].astype(np.complex128))


def test_poly_roots_are_np_roots_bit_for_bit():
    rng = np.random.default_rng(11)
    rw = roots_work(14)
    out = np.empty(14, dtype=np.complex128)
    cases = [np.array([0.0, 0.0, 1.0]), np.array([2.0]), np.array([0.0, 3.0]),
             np.array([1.0, 0.0, 0.0, 0.0, -1.0]), np.array([0.0, 0.0, 0.0, 5.0, 0.0])]
    for _ in range(3000):
        deg = int(rng.integers(1, 15))
        c = rng.normal(size=deg + 1) * 10.0 ** rng.integers(-9, 9, size=deg + 1)
        if rng.random() < 0.3:
            c[:rng.integers(1, deg + 1)] = 0.0       # zero roots
        if rng.random() < 0.2:
            c[deg] = 0.0                               # the degree drops
        if rng.random() < 0.2:
            c = np.round(c)                            # multiple roots, exact zeros
        cases.append(c)
    for c in cases:
        deg = c.size - 1
        n = poly_roots(c, deg, out, rw)
        ref = _np_roots(c, deg) if np.any(c) else np.zeros(0, dtype=np.complex128)
        assert n == ref.size
        # the same floats, signed zeros included
        assert np.array_equal(out[:n].view(np.float64), ref.view(np.float64))


def test_poly_roots_refuses_non_finite_coefficients():
    rw = roots_work(3)
    out = np.empty(3, dtype=np.complex128)
    for bad in (np.nan, np.inf):
        with pytest.raises(ValueError):
            poly_roots(np.array([1.0, bad, 1.0]), 2, out, rw)
    assert poly_roots(np.zeros(3), 2, out, rw) == 0


def _boxes(level, ndim, n, seed):
    rng = np.random.default_rng(seed)
    return rng.integers(0, 2 ** level, size=(n, ndim), dtype=np.int64)


@pytest.mark.parametrize("name, space, sl, level, n", [
    ("fivebar", "workspace", None, 4, 160),
    ("fivebar", "joint", None, 4, 160),
    ("3rpr", "workspace", "phi=0.5", 3, 40),
    ("rpr2prr", "workspace", "y=0.5", 4, 120),
])
def test_fast_map_box_tests_of_a_block_are_those_of_each_box(name, space, sl, level, n):
    pipe = pipeline(load(name))
    region = pipe.region(space, sl)
    classify, label, _ = pipe.box_test(region)
    boxes = _boxes(level, region.ndim, n, 3)
    bits = classify(boxes, level)
    uniform = np.zeros(n, dtype=bool)       # every box labelled at its corners too
    lab, seen = label(boxes, level, uniform, 2 ** region.ndim + 1)
    assert len(set(bits.tolist())) > 1, "the sample should meet several outcomes"
    for i in range(n):
        one = boxes[i:i + 1]
        assert classify(one, level)[0] == bits[i]
        l1, s1 = label(one, level, uniform[i:i + 1], seen.shape[1])
        assert l1[0] == lab[i] and np.array_equal(s1[0], seen[i])


@pytest.mark.parametrize("name, space, sl, depth", [
    ("fivebar", "workspace", None, 5),
    ("fivebar", "joint", None, 5),
    ("3rpr", "workspace", "phi=0.5", 4),
])
def test_certifier_proofs_of_a_block_are_those_of_each_leaf(name, space, sl, depth):
    m = pipeline(load(name)).build_map(space, sl, depth=depth)
    p = MechanismProver(m, straddle_budget_s=None)
    rng = np.random.default_rng(5)
    leaves = np.sort(rng.choice(m.n_leaves, size=min(m.n_leaves, 48), replace=False))
    lv, co = m.level[leaves], m.coords[leaves]
    signs = p.signs(lv, co)
    strad = p.straddles(leaves)
    assert len({tuple(r) for r in signs.tolist()}) > 1
    for k, i in enumerate(leaves):
        assert np.array_equal(p.signs(lv[k:k + 1], co[k:k + 1])[0], signs[k])
        assert p.straddles([i])[0] == strad[k]


@pytest.mark.parametrize("name", ["fivebar", "3rpr"])
def test_point_labels_in_one_kernel_are_zero_width_box_centres(name):
    from octree.generic import _codes
    pipe = pipeline(load(name))
    m = pipe.mechanism
    rng = np.random.default_rng(9)
    for space, vars_ in (("workspace", m.pose), ("joint", m.joints)):
        sp = 0 if space == "workspace" else 1
        lo = [m.domain(v.name)[0] for v in vars_]
        hi = [m.domain(v.name)[1] for v in vars_]
        P = rng.uniform(lo, hi, (200, m.dof))
        P[0] = 0.0
        P[1, 0] = -0.0
        codes = pipe.point_labels(space, P)
        assert len(set(codes.tolist())) > 1
        # each point alone: the centre label of a level-0 box of zero width
        axes = np.arange(m.dof, dtype=np.int64)
        full = np.zeros(3)
        one = np.empty((1, 1), dtype=np.int16)
        for i in range(P.shape[0]):
            full[:m.dof] = P[i]
            _codes(np.zeros((1, m.dof), dtype=np.int64), 0, P[i], P[i], axes, full, sp,
                   *pipe.args(0), pipe.msign, m.dof, False, one)
            assert codes[i] == one[0, 0]


@pytest.mark.parametrize("name", ["fivebar", "3rpr"])
def test_dkp_solutions_are_those_the_labels_count(name):
    from octree.domains import MechanismKinematics
    from octree.generic import Design
    m = load(name)
    pipe = pipeline(m)
    kin = MechanismKinematics(Design(m, 0))
    rng = np.random.default_rng(4)
    lo = [m.domain(v.name)[0] for v in m.joints]
    hi = [m.domain(v.name)[1] for v in m.joints]
    Q = rng.uniform(lo, hi, (300, m.dof))
    count, _, signs, _ = kin.dkp(Q)
    labels = [pipe.decode(1, c) for c in pipe.point_labels("joint", Q)]
    assert len(set(count.tolist())) > 1
    for i, lab in enumerate(labels):
        assert count[i] == lab["dkp"]
        assert (signs[i, :count[i]] > 0).sum() == lab["dkp_pos"]

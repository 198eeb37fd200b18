"""The DKP count decided on the fibre where the sign of eq. (11) is not.

The slice ``alpha2 = 0`` (y = 0) of the paper's geometry (l2 = l3 = 3, a = b = 1) holds
a curve on which eq. (11) vanishes without the DKP count changing on part of it:
with ``K = 3 cos alpha3``, the DKP equation of docs/model.md,
``f(phi) = (K - 2 cos phi)^2 + sin(phi)^2 - rho1^2``, is
``3 cos^2 phi - 4 K cos phi + K^2 + 1 - rho1^2``, a quadratic in ``cos phi`` whose
discriminant vanishes on ``rho1^2 = 1 - K^2 / 3``; there ``f = 3 (cos phi - 2K/3)^2``.
For ``|K| > 3/2`` the double root ``cos phi = 2K/3`` is not a real angle: two complex
double roots, no real solution on either side of the curve (the count stays 0). For
``|K| < 3/2`` it is a real double root, and the count jumps from 0 to 4 across the
curve. Eq. (11) vanishes to even order on both parts (it is ``16 A C (B^2 - 4AC)^2`` up
to a constant, the quartic being even in ``t = tan(phi/2)``), so its sign tells them
apart nowhere: only the fibre can. The tests check each of these facts numerically
(roots of the quartic by numpy, sign changes of ``f`` on a fine grid of ``phi``),
independently of the code under test.
"""
import math
from dataclasses import replace

import numpy as np
import pytest

from certify.labels import J_DKP, J_FULL, expected_codes, fields
from certify.maps import (CERTIFIED, FIBRE, certify_map, disc_nonzero, fibre_kernels,
                          leaf_signs, sin_open_sign)
from certify.boxes import JOINT
from octree import build_map

SLICE = "alpha2=0"
DEPTH = 11
#: phi samples of the independent root count
GRID = np.linspace(-math.pi, math.pi, 20001)


def f(rho1, alpha3, phi):
    """The DKP equation at y = 0 (docs/model.md), a = b = 1, l3 = 3."""
    K = 3 * np.cos(alpha3)
    return (K - 2 * np.cos(phi)) ** 2 + np.sin(phi) ** 2 - rho1 ** 2


def real_count(rho1, alpha3):
    """Real DKP solutions by sign changes of f on the circle (never used off a double
    root: a grid misses a double root, so callers stay away from them)."""
    v = f(rho1, alpha3, GRID)
    return int(np.count_nonzero(np.sign(v[1:]) != np.sign(v[:-1])))


def t_roots(rho1, alpha3):
    """The roots of the DKP quartic in t = tan(phi/2) (numpy)."""
    K = 3 * math.cos(alpha3)
    u, v = K + 2, K - 2
    # (u t^2 + v)^2 + (y t^2 - 2 a t + y)^2 - rho1^2 (1 + t^2)^2 at y = 0, a = 1
    p = (np.polymul([u, 0, v], [u, 0, v]) + np.array([0, 0, 4, 0, 0])
         - rho1 ** 2 * np.polymul([1, 0, 1], [1, 0, 1]))
    return np.roots(p)


def on_curve(K):
    """(rho1, alpha3) of the point of the curve rho1^2 = 1 - K^2/3 with alpha3 > 0."""
    return math.sqrt(1 - K * K / 3), math.acos(K / 3)


def leaf_at(m, point):
    lo, hi = m.box_bounds()
    p = np.asarray(point)
    hit = np.flatnonzero(((lo <= p) & (p <= hi)).all(axis=1))
    assert hit.size >= 1
    return int(hit[0])


@pytest.fixture(scope="module")
def slice0():
    m = build_map("joint", SLICE, depth=DEPTH)
    return m, certify_map(m)


def test_the_curve_is_a_double_root_complex_for_large_k_real_for_small():
    for K in (1.6, 1.7):                   # complex double roots, count 0 on both sides
        r, a3 = on_curve(K)
        phi = np.linspace(-3, 3, 7)
        assert np.allclose(f(r, a3, phi), 3 * (np.cos(phi) - 2 * K / 3) ** 2)
        t = t_roots(r, a3)
        assert np.all(np.abs(t.imag) > 0.1)                   # no real root
        gap = np.abs(t[:, None] - t[None, :]) + np.eye(4)
        assert np.all(gap.min(axis=1) < 1e-4)                 # each root double
        assert real_count(r - 0.01, a3) == real_count(r + 0.01, a3) == 0
    for K in (0.6, -0.9):                  # real double roots, the count jumps 0 -> 4
        r, a3 = on_curve(K)
        assert real_count(r - 0.01, a3) == 0 and real_count(r + 0.01, a3) == 4


def test_a_box_on_the_complex_double_root_curve_is_certified_by_the_fibre(slice0):
    m, cert = slice0
    for K in (1.62, 1.7):
        leaf = leaf_at(m, on_curve(K))
        lo, hi = m.box_bounds()
        # the real count is the same (0) at points all over the box
        rng = np.random.default_rng(1)
        pts = rng.uniform(lo[leaf], hi[leaf], size=(25, 2))
        assert {real_count(*p) for p in pts} == {0}
        # eq. (11) vanishes in the box: its sign is not proved; the fibre decides
        alone = leaf_signs(m, m.level[[leaf]], m.coords[[leaf]], fibre=False)[0]
        both = leaf_signs(m, m.level[[leaf]], m.coords[[leaf]])[0]
        assert alone[2] == 0 and both[2] == FIBRE
        assert cert.status[leaf] == CERTIFIED and fields(JOINT, m.label[leaf])["dkp"] == 0
        # the discriminant's sign alone does not prove the count, so no label
        assert not disc_nonzero(JOINT, alone[None])[0]
        assert expected_codes(JOINT, alone[None], np.array([-1]))[0] < 0


def test_a_box_on_a_real_double_root_curve_is_never_certified(slice0):
    m, cert = slice0
    lo, hi = m.box_bounds()
    # the real part of the curve (count 0 | 4) and the curve rho1 = 2 - K, where phi = 0
    # is a double root (f(0) = (K - 2)^2 - rho1^2 and f is even in phi)
    points = [on_curve(K) for K in np.linspace(-1.4, 1.4, 15)]
    points += [(2 - K, math.acos(K / 3)) for K in np.linspace(-1.5, 1.5, 15)]
    # a careless map: every leaf labelled with its centre's label
    careless = certify_map(replace(m, label=m.seen[:, 0].copy()))
    for p in points:
        r, a3 = p
        assert real_count(r - 0.01, a3) != real_count(r + 0.01, a3)   # a true boundary
        leaf = leaf_at(m, p)
        s = leaf_signs(m, m.level[[leaf]], m.coords[[leaf]])[0]
        assert s[2] != FIBRE
        assert cert.status[leaf] != CERTIFIED and careless.status[leaf] != CERTIFIED
        assert m.label[leaf] < 0            # nor accepted by the fast map


def test_fast_map_leaves_on_the_complex_arc_are_uniform(slice0):
    m, _ = slice0
    from octree.labels import classify_boxes
    r = m.region
    from certify.algebra import slice_bank
    from certify.boxes import box_kernels
    kb = box_kernels(slice_bank(r.space, r.slice_text, m.geom), r.space)
    for K in np.linspace(1.62, 1.72, 11):
        rho1, a3 = on_curve(K)
        for p in ((rho1, a3), (rho1, -a3)):
            leaf = leaf_at(m, p)
            assert m.label[leaf] >= 0 and m.proven[leaf] == J_FULL
            assert fields(JOINT, m.label[leaf])["dkp"] == 0
            # the same box without the fibre test: the count is not proved
            proven = np.empty(1, dtype=np.uint8)
            classify_boxes(m.coords[[leaf]], int(m.level[leaf]), r.lo, r.hi, r.axis_index,
                      r.fixed, r.space, m.geom.as_array(), kb, *fibre_kernels(m.geom, 0),
                      proven)
            assert not proven[0] & J_DKP


def test_a_face_on_alpha3_0_is_decided_from_the_open_box(slice0):
    m, cert = slice0
    pi_f = math.pi
    assert sin_open_sign((0.0, 0.5)) == 1 and sin_open_sign((-0.5, 0.0)) == -1
    assert sin_open_sign((0.0, pi_f)) == 1 and sin_open_sign((-pi_f, 0.0)) == -1
    assert sin_open_sign((0.0, 0.0)) == 0                   # a point of S_s itself
    assert sin_open_sign((-0.1, 0.1)) == 0                  # S_s inside: no sign
    assert sin_open_sign((0.0, math.nextafter(pi_f, 4.0))) == 0   # reaches pi
    # every leaf with a face on alpha3 = 0 and no other open field is certified
    lo, hi = m.box_bounds()
    face = (lo[:, 1] == 0.0) | (hi[:, 1] == 0.0)
    assert face.any()
    s = cert.signs
    settled = face & (s[:, 2] != 0)
    assert settled.sum() > 0.9 * face.sum()
    assert np.all(cert.status[settled] == CERTIFIED)
    sides = np.where(lo[:, 1] == 0.0, 1, -1)
    assert np.all(s[settled, 1] == sides[settled])


def test_a_certified_map_draws_undecided_apart_from_straddle(slice0):
    """An undecided leaf is not drawn as a proved boundary; the legend
    names both."""
    from octree.plot import SCHEME, draw_map, figure
    m, cert = slice0
    cm = replace(m, status=cert.status)
    fig, ax = figure(1, 1)
    handles = draw_map(ax, cm, legend=False)
    polys = {c.get_gid(): len(c.get_paths()) for c in ax.collections if c.get_gid()}
    for status, key in ((0, "undecided"), (2, "straddle")):
        n = int((cert.status == status).sum())
        assert n > 0 and polys[key] == n
    assert SCHEME["undecided"][0] != SCHEME["straddle"][0]
    texts = {h.get_label() for h in handles}
    assert {SCHEME["undecided"][1], SCHEME["straddle"][1]} <= texts
    # every boundary leaf is drawn by its status: no "label changes inside" fill
    assert "boundary" not in polys and SCHEME["boundary"][1] not in texts
    # the same map without its certificate draws boundary leaves as before
    fig2, ax2 = figure(1, 1)
    draw_map(ax2, m, legend=False)
    polys2 = {c.get_gid(): len(c.get_paths()) for c in ax2.collections if c.get_gid()}
    assert polys2["boundary"] == int((m.label < 0).sum()) and "undecided" not in polys2

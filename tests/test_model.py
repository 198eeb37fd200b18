"""Kinematic model: IK, DKP, det A, det B against references."""
import numpy as np
import pytest

from certify.labels import fields
from octree import MODES, Geometry, InputError, det_a, det_b, dkp, ik
from octree.labels import point_labels

from conftest import random_poses

GEOMS = [Geometry(), Geometry(2.5, 3.5, 0.7, 1.3)]


def _angle_diff(a, b):
    return np.abs(np.angle(np.exp(1j * (a - b))))


def _residual(X, q, g):
    """The three equations of eq. (10), read as in docs/model.md."""
    x, y, phi = X.T
    rho1, a2, a3 = q.T
    return np.stack([g.l2 * np.sin(a2) - y,
                     g.l3 * np.cos(a3) - g.b * np.cos(phi) - x,
                     (x - g.a * np.cos(phi)) ** 2 + (y - g.a * np.sin(phi)) ** 2 - rho1 ** 2])


@pytest.mark.parametrize("geom", GEOMS)
@pytest.mark.parametrize("mode", MODES)
def test_ik_solves_eq10_in_its_mode(rng, geom, mode):
    X = random_poses(rng, 500, geom)
    q, ok = ik(X, mode=mode, geom=geom)
    assert ok.all()
    assert np.abs(_residual(X, q, geom)).max() < 1e-12
    assert (np.sign(np.cos(q[:, 1])) == mode[0]).all()
    assert (np.sign(np.sin(q[:, 2])) == mode[1]).all()


@pytest.mark.parametrize("geom", GEOMS)
@pytest.mark.parametrize("mode", MODES)
def test_ik_dkp_round_trip(rng, geom, mode):
    X = random_poses(rng, 500, geom)
    q, _ = ik(X, mode=mode, geom=geom)
    count, poses = dkp(q, geom=geom)
    assert set(np.unique(count)) <= {2, 4}
    d = np.maximum(np.abs(poses[..., 0] - X[:, None, 0]),
                   _angle_diff(poses[..., 2], X[:, None, 2]))
    assert np.nanmin(d, axis=1).max() < 1e-8
    # every returned solution solves eq. (10) with the same joints
    for k in range(4):
        sel = count > k
        r = _residual(poses[sel, k], q[sel], geom)
        assert np.abs(r).max() < 1e-9


def _brute_count(q, g, n=20000):
    """Sign changes of f(phi) = |ellipse(phi) - (K, y)|^2 - rho1^2 on a fine circle."""
    phi = np.linspace(-np.pi, np.pi, n, endpoint=False)
    y = g.l2 * np.sin(q[:, 1])[:, None]
    K = g.l3 * np.cos(q[:, 2])[:, None]
    f = (K - (g.a + g.b) * np.cos(phi)) ** 2 + (y - g.a * np.sin(phi)) ** 2 - q[:, 0:1] ** 2
    s = np.sign(f)
    # |f| at its local extrema: small there means a near-tangency
    d = np.roll(f, -1, axis=1) - f
    ext = d * np.roll(d, 1, axis=1) <= 0
    return (s != np.roll(s, -1, axis=1)).sum(axis=1), np.where(ext, np.abs(f), np.inf).min(axis=1)


@pytest.mark.parametrize("geom", GEOMS)
def test_dkp_count_against_brute_force(rng, geom):
    q = np.column_stack([rng.uniform(0, geom.rho_max, 3000), rng.uniform(-np.pi, np.pi, 3000),
                         rng.uniform(-np.pi, np.pi, 3000)])
    count, _ = dkp(q, geom=geom)
    ref, fmin = _brute_count(q, geom)
    # skip near-tangent joint points (an extremum of f near 0), where a
    # sampled count is not reliable
    clear = fmin > 1e-3
    assert clear.mean() > 0.9
    assert (count[clear] == ref[clear]).all()
    assert {0, 2, 4} <= set(np.unique(count))


def test_dkp_returns_phi_pi_when_the_leading_coefficient_vanishes(paper):
    # (K + a + b)^2 + y^2 = rho1^2: phi = pi solves the DKP and the plain
    # tan-half quartic loses its degree
    a2, a3 = 0.3, 1.0
    y, K = 3 * np.sin(a2), 3 * np.cos(a3)
    q = np.array([np.hypot(K + 2, y), a2, a3])
    count, poses = dkp(q)
    phis = poses[0, :count[0], 2]
    assert _angle_diff(phis, np.pi).min() < 1e-10


def _fd_det(res, v, h=1e-6):
    """det of the central finite-difference Jacobian of ``res`` at ``v``."""
    J = np.empty((3, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        J[:, j] = (res(v + e) - res(v - e)) / (2 * h)
    return np.linalg.det(J)


@pytest.mark.parametrize("geom", GEOMS)
def test_det_a_against_finite_difference_jacobian(rng, geom):
    X = random_poses(rng, 200, geom)
    q, _ = ik(X, geom=geom)
    for Xi, qi, d in zip(X, q, det_a(X, geom=geom)):
        ref = _fd_det(lambda v: _residual(v[None], qi[None], geom)[:, 0], Xi)
        assert d == pytest.approx(ref, rel=1e-6, abs=1e-7)


@pytest.mark.parametrize("geom", GEOMS)
def test_det_b_against_finite_difference_jacobian(rng, geom):
    X = random_poses(rng, 200, geom)
    q, _ = ik(X, mode=(-1, 1), geom=geom)
    for Xi, qi, d in zip(X, q, det_b(q, geom=geom)):
        ref = _fd_det(lambda v: _residual(Xi[None], v[None], geom)[:, 0], qi)
        assert d == pytest.approx(ref, rel=1e-6, abs=1e-7)


@pytest.mark.parametrize("geom", GEOMS)
def test_dkp_count_is_the_same_in_all_four_modes(rng, geom):
    # docs/model.md fact 4
    X = random_poses(rng, 2000, geom)
    counts = [dkp(ik(X, mode=m, geom=geom)[0], geom=geom)[0] for m in MODES]
    for c in counts[1:]:
        assert np.array_equal(c, counts[0])


def test_det_a_signs_alternate_among_dkp_solutions(rng, paper):
    # f'(phi) = -2 S_P at a solution, so half the solutions have each sign
    X = random_poses(rng, 3000, paper)
    f = fields(0, point_labels("workspace", X, reference=True))
    assert f["reachable"].all()
    assert np.array_equal(f["dkp_in_aspect"] * 2, f["dkp"])
    # the maps' count-only labels agree with the reference that solves for the roots
    assert np.array_equal(point_labels("workspace", X), point_labels("workspace", X,
                                                                   reference=True))
    q = np.column_stack([rng.uniform(0, paper.rho_max, 3000),
                         rng.uniform(-np.pi, np.pi, 3000), rng.uniform(-np.pi, np.pi, 3000)])
    fj = fields(1, point_labels("joint", q, reference=True))
    assert np.array_equal(point_labels("joint", q), point_labels("joint", q, reference=True))
    assert np.array_equal(fj["dkp_pos"], fj["dkp_neg"])
    assert np.array_equal(fj["dkp_pos"] + fj["dkp_neg"], fj["dkp"])


def test_label_fast_path_is_the_same_float_as_the_trigonometric_one(rng, paper):
    # the label step's tables and closed forms (octree.model._ROT_TRIG, _det_a_cs,
    # _dkp_trig_ky) must give the floats of the forms they replace
    from octree import model as m
    g = paper.as_array()
    X = random_poses(rng, 2000, paper)
    for x, y, phi in X:
        assert m._det_a_cs(x, y, np.cos(phi), np.sin(phi), g) == m._det3(m._jac_a(x, y, phi, g))
        t = m._dkp_trig(*m._ik(x, y, phi, g, 1, 1), g)
        k = m._best_rotation(t)
        assert m._best_phi0(t) == -np.pi + k * (np.pi / 4.0)
        row = m._ROT_TRIG[k]
        assert m._rotate(t, *row[4:]) == m._rotated_quartic(t, m._best_phi0(t))
        assert abs(t[0] + t[1] * row[0] + t[2] * row[1] + t[3] * row[2]) == abs(
            m._trig_f(t, m._best_phi0(t) + np.pi))
    # a pose's DKP form straight from (x, y, phi) equals the one through the IK
    x, y, phi = X.T
    k = x + paper.b * np.cos(phi)
    r2 = (x - paper.a * np.cos(phi)) ** 2 + (y - paper.a * np.sin(phi)) ** 2
    q, _ = ik(X, geom=paper)
    for i in range(len(X)):
        a = np.array(m._dkp_trig_ky(k[i], y[i], r2[i], g))
        b = np.array(m._dkp_trig(*q[i], g))
        assert np.allclose(a, b, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("bad", [(3, 3, 1, 0), (3, -1, 1, 1), (3, 3, float("nan"), 1),
                                 (3, float("inf"), 1, 1), ("x", 3, 1, 1)])
def test_bad_geometry_is_refused(bad):
    with pytest.raises(InputError, match="geometry"):
        Geometry(*bad)


def test_geometry_parse():
    g = Geometry.parse("l2=2.5,b=1/2")
    assert (g.l2, g.l3, g.a, g.b) == (2.5, 3.0, 1.0, 0.5)
    with pytest.raises(InputError):
        Geometry.parse("l4=3")
    with pytest.raises(InputError):
        Geometry.parse("l2=-3")

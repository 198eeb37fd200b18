"""Kinematics of the RPR-2PRR robot: IK, DKP, det A, det B (paper IV.A-B).

Coordinates (docs/model.md): pose ``X = (x, y, phi)``, joints
``q = (rho1, alpha2, alpha3)``, geometry ``g = [l2, l3, a, b]``. Eq. (10) reads

* ``y = l2 sin(alpha2)``
* ``x = l3 cos(alpha3) - b cos(phi)``
* ``(x - a cos phi)^2 + (y - a sin phi)^2 = rho1^2``

Working modes are ``(sign cos alpha2, sign sin alpha3)`` (section II.B: B is
diagonal up to row order, ``det B = 2 rho1 l2 l3 cos(alpha2) sin(alpha3)``).

The DKP
-------
Given q, ``y`` and ``K = l3 cos alpha3`` are fixed and phi solves
``f(phi) = (K - (a+b) cos phi)^2 + (y - a sin phi)^2 - rho1^2 = 0``,
the intersections of a circle with the ellipse ``((a+b) cos phi, a sin phi)``.
``f`` is a trigonometric polynomial of degree 2; with ``t = tan(psi/2)`` it
becomes the quartic of docs/model.md. We take ``psi = phi - phi0`` with ``phi0``
one of eight angles chosen so that ``|f(phi0 + pi)|``, the quartic's leading
coefficient, is largest: the root at ``t = infinity`` that the plain
tan-half substitution loses when ``phi = pi`` solves the DKP (leading
coefficient 0) is then an ordinary root. The real-root count comes from the
sign of the quartic's discriminant and of the two classical invariants
(Rees), the roots from the companion matrix' eigenvalues, polished by Newton
steps on ``f`` itself.

Note ``f'(phi) = -2 S_P`` at a DKP solution (a one-line computation from
eq. 10), so ``det A = 2 S_P = -f'``: the solutions alternate in the sign of
det A around the circle, and each sign is taken by exactly half of them.
"""
from __future__ import annotations

import math

import numpy as np
from numba import prange

from certify.angles import wrap_angle
from certify.errors import InputError
from certify.geometry import Geometry
from certify.jit import jit, pjit

# the working modes, in the order used by every array with a mode axis
MODES = ((1, 1), (1, -1), (-1, 1), (-1, -1))


# --- inverse kinematics ----------------------------------------------------
@jit
def _reachable(x, y, phi, g):
    return abs(y) < g[0] and abs(x + g[3] * math.cos(phi)) < g[1]


@jit
def _ik(x, y, phi, g, s2, s3):
    """IK of a reachable pose in working mode (s2, s3) -> (rho1, alpha2, alpha3)."""
    l2, l3, a, b = g[0], g[1], g[2], g[3]
    a2 = math.asin(y / l2)
    if s2 < 0:
        a2 = wrap_angle(math.pi - a2)
    a3 = math.acos(min(1.0, max(-1.0, (x + b * math.cos(phi)) / l3)))
    if s3 < 0:
        a3 = -a3
    rho1 = math.hypot(x - a * math.cos(phi), y - a * math.sin(phi))
    return rho1, a2, a3


# --- Jacobians (eq. 3) -----------------------------------------------------
@jit
def _det3(m):
    return (m[0, 0] * (m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1])
            - m[0, 1] * (m[1, 0] * m[2, 2] - m[1, 2] * m[2, 0])
            + m[0, 2] * (m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0]))


@jit
def _jac_a(x, y, phi, g):
    """A = dF/dX of eq. (10) (rows: the y, x and rho1 equations)."""
    a, b = g[2], g[3]
    c, s = math.cos(phi), math.sin(phi)
    m = np.zeros((3, 3))
    m[0, 1] = -1.0                                   # l2 sin a2 - y
    m[1, 0] = -1.0                                   # l3 cos a3 - b cos phi - x
    m[1, 2] = b * s
    m[2, 0] = 2.0 * (x - a * c)                      # circle equation
    m[2, 1] = 2.0 * (y - a * s)
    m[2, 2] = 2.0 * (x - a * c) * a * s - 2.0 * (y - a * s) * a * c
    return m


@jit
def _jac_b(rho1, a2, a3, g):
    """B = dF/dq of eq. (10)."""
    m = np.zeros((3, 3))
    m[0, 1] = g[0] * math.cos(a2)
    m[1, 2] = -g[1] * math.sin(a3)
    m[2, 0] = -2.0 * rho1
    return m


@jit
def _det_a_cs(x, y, c, s, g):
    """det A of eq. (10) at a pose given by ``cos phi`` and ``sin phi``.

    The cofactor expansion of :func:`_det3` on :func:`_jac_a`'s entries with
    its zero terms dropped (A has five zeros; each dropped term is an exact 0
    and ``-(-1) u`` is exact), so it is the same float as ``_det3(_jac_a(...))``
    without the 3x3 array the hot loops would allocate at every point.
    """
    a, b = g[2], g[3]
    m20 = 2.0 * (x - a * c)
    m21 = 2.0 * (y - a * s)
    m22 = m20 * a * s - m21 * a * c
    return -m22 - (b * s) * m20


@jit
def _det_a(x, y, phi, g):
    return _det_a_cs(x, y, math.cos(phi), math.sin(phi), g)


# --- direct kinematics -----------------------------------------------------
@jit
def _dkp_trig_ky(k, y, rho1_sq, g):
    """:func:`_dkp_trig` from ``k = l3 cos alpha3``, ``y = l2 sin alpha2`` and rho1^2."""
    a, b = g[2], g[3]
    c = a + b
    return (k * k + y * y - rho1_sq + 0.5 * (c * c + a * a),
            -2.0 * k * c, -2.0 * y * a, 0.5 * (c * c - a * a), 0.0)


@jit
def _dkp_trig(rho1, a2, a3, g):
    """f(phi) = A0 + A1 cos phi + B1 sin phi + A2 cos 2phi + B2 sin 2phi."""
    return _dkp_trig_ky(g[1] * math.cos(a3), g[0] * math.sin(a2), rho1 * rho1, g)


@jit
def _trig_f(t, phi):
    return (t[0] + t[1] * math.cos(phi) + t[2] * math.sin(phi)
            + t[3] * math.cos(2.0 * phi) + t[4] * math.sin(2.0 * phi))


@jit
def _trig_df(t, phi):
    return (-t[1] * math.sin(phi) + t[2] * math.cos(phi)
            - 2.0 * t[3] * math.sin(2.0 * phi) + 2.0 * t[4] * math.cos(2.0 * phi))


@jit
def _rotate(t, c1, s1, c2, s2):
    """Quartic in tan((phi - phi0)/2) of ``t``, from cos/sin of phi0 and 2 phi0.

    Returns coefficients (q4, q3, q2, q1, q0); ``q4 = f(phi0 + pi)``.
    """
    a0 = t[0]
    a1 = t[1] * c1 + t[2] * s1
    b1 = -t[1] * s1 + t[2] * c1
    a2 = t[3] * c2 + t[4] * s2
    b2 = -t[3] * s2 + t[4] * c2
    return (a0 - a1 + a2, 2.0 * b1 - 4.0 * b2, 2.0 * a0 - 6.0 * a2,
            2.0 * b1 + 4.0 * b2, a0 + a1 + a2)


@jit
def _rotated_quartic(t, phi0):
    """Quartic in tan((phi - phi0)/2) of a degree-2 trigonometric polynomial.

    Returns coefficients (q4, q3, q2, q1, q0); ``q4 = f(phi0 + pi)``.
    """
    return _rotate(t, math.cos(phi0), math.sin(phi0), math.cos(2.0 * phi0),
                   math.sin(2.0 * phi0))


@jit
def _quartic_real_count(q):
    """Number of distinct real roots of a quartic with q[0] != 0.

    Discriminant < 0: two; > 0: four if P = 8ac - 3b^2 < 0 and
    D = 64a^3e - 16a^2c^2 + 16ab^2c - 16a^2bd - 3b^4 < 0, else none.
    A zero discriminant (a tangency, measure zero) counts as two.
    """
    s = max(max(abs(q[0]), abs(q[1])), max(max(abs(q[2]), abs(q[3])), abs(q[4])))
    a, b, c, d, e = q[0] / s, q[1] / s, q[2] / s, q[3] / s, q[4] / s
    disc = (256 * a**3 * e**3 - 192 * a**2 * b * d * e**2 - 128 * a**2 * c**2 * e**2
            + 144 * a**2 * c * d**2 * e - 27 * a**2 * d**4 + 144 * a * b**2 * c * e**2
            - 6 * a * b**2 * d**2 * e - 80 * a * b * c**2 * d * e + 18 * a * b * c * d**3
            + 16 * a * c**4 * e - 4 * a * c**3 * d**2 - 27 * b**4 * e**2
            + 18 * b**3 * c * d * e - 4 * b**3 * d**3 - 4 * b**2 * c**3 * e
            + b**2 * c**2 * d**2)
    if disc <= 0.0:
        return 2
    p = 8 * a * c - 3 * b * b
    dd = 64 * a**3 * e - 16 * a**2 * c**2 + 16 * a * b**2 * c - 16 * a**2 * b * d - 3 * b**4
    if p < 0.0 and dd < 0.0:
        return 4
    return 0


# The eight rotations phi0 = -pi + k pi/4 that _best_phi0 chooses from, with
# cos and sin of phi0 + pi, 2 (phi0 + pi), phi0 and 2 phi0 (columns 0-7),
# computed once: a count then needs no trigonometric call (it made 40 of them,
# most of a label's time), and the floats are those math.cos/math.sin give at
# run time (the same libm), so the chosen rotation and the quartic are unchanged.
_ROTATIONS = np.array([-math.pi + k * (math.pi / 4.0) for k in range(8)])
_ROT_TRIG = np.array([[math.cos(p + math.pi), math.sin(p + math.pi),
                       math.cos(2.0 * (p + math.pi)), math.sin(2.0 * (p + math.pi)),
                       math.cos(p), math.sin(p), math.cos(2.0 * p), math.sin(2.0 * p)]
                      for p in _ROTATIONS])


@jit
def _best_rotation(t):
    """Index k of the rotation maximising ``|f(phi0 + pi)|`` (the quartic's lead)."""
    best = 0
    val = -1.0
    for k in range(8):
        v = abs(t[0] + t[1] * _ROT_TRIG[k, 0] + t[2] * _ROT_TRIG[k, 1]
                + t[3] * _ROT_TRIG[k, 2] + t[4] * _ROT_TRIG[k, 3])
        if v > val:
            val = v
            best = k
    return best


@jit
def _best_phi0(t):
    return _ROTATIONS[_best_rotation(t)]


@jit
def _dkp_count(t):
    """Real DKP solutions of the trigonometric form ``t``."""
    k = _best_rotation(t)
    q = _rotate(t, _ROT_TRIG[k, 4], _ROT_TRIG[k, 5], _ROT_TRIG[k, 6], _ROT_TRIG[k, 7])
    return _quartic_real_count(q)


@jit
def _dkp_solve(t, out):
    """All real roots phi in [-pi, pi) of the trigonometric form ``t``.

    Writes them (sorted) to ``out[:n]`` and returns ``n``.
    """
    phi0 = _best_phi0(t)
    q = _rotated_quartic(t, phi0)
    n = _quartic_real_count(q)
    if n == 0:
        return 0
    comp = np.zeros((4, 4))
    for j in range(4):
        comp[0, j] = -q[j + 1] / q[0]
    comp[1, 0] = 1.0
    comp[2, 1] = 1.0
    comp[3, 2] = 1.0
    lam = np.linalg.eigvals(comp.astype(np.complex128))
    # keep the n eigenvalues closest to the real axis
    score = np.empty(4)
    for j in range(4):
        score[j] = abs(lam[j].imag) / (1.0 + abs(lam[j]))
    order = np.argsort(score)
    for j in range(n):
        phi = phi0 + 2.0 * math.atan(lam[order[j]].real)
        fp = _trig_f(t, phi)
        for _ in range(4):  # Newton on f itself, kept only while it helps
            d = _trig_df(t, phi)
            if d == 0.0:
                break
            cand = phi - fp / d
            fc = _trig_f(t, cand)
            if abs(fc) >= abs(fp):
                break
            phi, fp = cand, fc
        out[j] = wrap_angle(phi)
    out[:n].sort()
    return n


# --- labels (see octree.labels for the encoding) ----------------------------
@jit
def ws_fields(x, y, phi, g):
    """(reachable, sp_sign, dkp, dkp_in_aspect) of a pose."""
    if not _reachable(x, y, phi, g):
        return 0, 0, 0, 0
    da = _det_a(x, y, phi, g)
    sp = 1 if da > 0.0 else -1
    rho1, a2, a3 = _ik(x, y, phi, g, 1, 1)
    t = _dkp_trig(rho1, a2, a3, g)
    roots = np.empty(4)
    n = _dkp_solve(t, roots)
    k = x + g[3] * math.cos(phi)
    inside = 0
    for j in range(n):
        pj = roots[j]
        dj = _det_a(k - g[3] * math.cos(pj), y, pj, g)
        if (dj > 0.0) == (sp > 0):
            inside += 1
    return 1, sp, n, inside


@jit
def ws_fields_count(x, y, phi, g):
    """:func:`ws_fields` from the root count alone (no root is computed).

    ``dkp_in_aspect = dkp / 2`` is a theorem here: det A = -f'(phi) at every
    DKP solution (``udom verify-paper`` checks the identity exactly), and the
    simple roots of f alternate in the sign of f'. The maps use this form;
    :func:`ws_fields` solves for the roots and is the reference.
    """
    return ws_fields_count_cs(x, y, math.cos(phi), math.sin(phi), g)


@jit
def ws_fields_count_cs(x, y, c, s, g):
    """:func:`ws_fields_count` at a pose given by ``cos phi`` and ``sin phi``
    (the corners of a box share their phi: the label step computes them once)."""
    l2, l3, a, b = g[0], g[1], g[2], g[3]
    k = x + b * c                     # l3 cos alpha3 (eq. 1), no acos/cos round trip
    if not (abs(y) < l2 and abs(k) < l3):
        return 0, 0, 0, 0
    sp = 1 if _det_a_cs(x, y, c, s, g) > 0.0 else -1
    dx = x - a * c
    dy = y - a * s
    n = _dkp_count(_dkp_trig_ky(k, y, dx * dx + dy * dy, g))
    return 1, sp, n, n // 2


@jit
def jt_fields_count(rho1, a2, a3, g):
    """:func:`jt_fields` from the root count alone (see :func:`ws_fields_count`)."""
    s2 = 1 if math.cos(a2) > 0.0 else -1
    s3 = 1 if math.sin(a3) > 0.0 else -1
    n = _dkp_count(_dkp_trig(rho1, a2, a3, g))
    return s2, s3, n, n // 2, n // 2


@jit
def jt_fields(rho1, a2, a3, g):
    """(s2, s3, dkp, dkp_pos, dkp_neg) of a joint point."""
    s2 = 1 if math.cos(a2) > 0.0 else -1
    s3 = 1 if math.sin(a3) > 0.0 else -1
    t = _dkp_trig(rho1, a2, a3, g)
    roots = np.empty(4)
    n = _dkp_solve(t, roots)
    y = g[0] * math.sin(a2)
    k = g[1] * math.cos(a3)
    pos = 0
    for j in range(n):
        pj = roots[j]
        if _det_a(k - g[3] * math.cos(pj), y, pj, g) > 0.0:
            pos += 1
    return s2, s3, n, pos, n - pos


# --- batch kernels -----------------------------------------------------------
@pjit
def _ik_batch(X, g, s2, s3, out, ok):
    for i in prange(X.shape[0]):
        x, y, phi = X[i, 0], X[i, 1], X[i, 2]
        ok[i] = _reachable(x, y, phi, g)
        if ok[i]:
            r, a2, a3 = _ik(x, y, phi, g, s2, s3)
            out[i, 0], out[i, 1], out[i, 2] = r, a2, a3
        else:
            out[i, 0] = out[i, 1] = out[i, 2] = np.nan


@pjit
def _dkp_batch(Q, g, count, phis):
    for i in prange(Q.shape[0]):
        t = _dkp_trig(Q[i, 0], Q[i, 1], Q[i, 2], g)
        roots = np.full(4, np.nan)
        count[i] = _dkp_solve(t, roots)
        phis[i, :] = roots


@pjit
def _det_batch(P, g, which, out):
    for i in prange(P.shape[0]):
        if which == 0:
            out[i] = _det3(_jac_a(P[i, 0], P[i, 1], P[i, 2], g))
        else:
            out[i] = _det3(_jac_b(P[i, 0], P[i, 1], P[i, 2], g))


# --- public wrappers ---------------------------------------------------------
def label_points(P, name):
    arr = np.ascontiguousarray(np.asarray(P, dtype=np.float64))
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InputError(f"{name} must have shape (3,) or (N, 3), got {np.shape(P)}")
    return arr


def _geom(geom):
    if geom is None:
        geom = Geometry()
    if not isinstance(geom, Geometry):
        geom = Geometry(*geom)
    return geom.as_array()


def ik(X, /, *, mode=(1, 1), geom=None):
    """Inverse kinematics of poses in one working mode.

    Parameters
    ----------
    X : (N, 3) array_like of (x, y, phi)
    mode : (s2, s3)
        Signs of cos(alpha2) and sin(alpha3) (section II.B).
    geom : Geometry, optional

    Returns
    -------
    q : (N, 3) float64 of (rho1, alpha2, alpha3), NaN where not reachable
    reachable : (N,) bool, ``|y| < l2`` and ``|x + b cos phi| < l3``
    """
    X = label_points(X, "X")
    s2, s3 = (int(np.sign(m)) for m in mode)
    if s2 == 0 or s3 == 0:
        raise InputError(f"mode must be two signs (+-1, +-1), got {mode}")
    out = np.empty_like(X)
    ok = np.empty(X.shape[0], dtype=np.bool_)
    _ik_batch(X, _geom(geom), s2, s3, out, ok)
    return out, ok


def dkp(q, /, *, geom=None):
    """All real DKP solutions of joint points.

    Returns
    -------
    count : (N,) int64 in {0, 2, 4}
    poses : (N, 4, 3) float64; ``poses[i, :count[i]]`` are the solutions
        (x, y, phi), sorted by phi in [-pi, pi); the rest is NaN.
    """
    q = label_points(q, "q")
    g = _geom(geom)
    count = np.empty(q.shape[0], dtype=np.int64)
    phis = np.empty((q.shape[0], 4))
    _dkp_batch(q, g, count, phis)
    y = g[0] * np.sin(q[:, 1])
    k = g[1] * np.cos(q[:, 2])
    poses = np.stack([k[:, None] - g[3] * np.cos(phis),
                      np.broadcast_to(y[:, None], phis.shape), phis], axis=-1)
    return count, poses


def det_a(X, /, *, geom=None):
    """det A = det(dF/dX) at poses (eq. 3); equals 2 S_P (docs/model.md fact 1)."""
    X = label_points(X, "X")
    out = np.empty(X.shape[0])
    _det_batch(X, _geom(geom), 0, out)
    return out


def det_b(q, /, *, geom=None):
    """det B = det(dF/dq) at joint points (eq. 3): the serial singularity S_s."""
    q = label_points(q, "q")
    out = np.empty(q.shape[0])
    _det_batch(q, _geom(geom), 1, out)
    return out

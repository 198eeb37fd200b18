"""A loop around a cusp of a joint slice, lifted and certified.

:func:`lift_loop` builds a circle in a joint slice ``alpha2 = const``, picks a
start where the circle has the most DKP solutions (:func:`octree.model.dkp`),
continues each solution along the circle with float Newton steps and hands the
proposed lift to :func:`certify.lift.certify_lift`, which proves it (the
module notes of :mod:`certify.lift`).
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from certify import intervals as ia
from certify.cusps import find_cusps
from certify.errors import InputError
from certify.exact import slice_enclosure
from certify.expressions import split_slice
from certify.geometry import Geometry
from certify.lift import certify_lift
from certify.triple import enclose_forms

from .model import dkp


def _circle(t, rc, ac, r, th0, sgn):
    th = th0 + sgn * math.tau * t
    return rc + r * np.cos(th), ac + r * np.sin(th)


def _float_lift(phi0, ts, rc, ac, r, th0, sgn, y, geom):
    """Continue the root phi0 along the loop with Newton steps; None if it fails."""
    a, c, l3 = geom.a, geom.a + geom.b, geom.l3
    out = np.empty(ts.size)
    phi = phi0
    sign0 = None
    for k, t in enumerate(ts):
        rho, a3 = _circle(t, rc, ac, r, th0, sgn)
        K = l3 * math.cos(a3)
        for _ in range(30):
            u, v = K - c * math.cos(phi), y - a * math.sin(phi)
            f = u * u + v * v - rho * rho
            d = 2 * (c * u * math.sin(phi) - a * v * math.cos(phi))
            if d == 0:
                return None
            step = f / d
            phi -= step
            if abs(step) < 1e-14:
                break
        u, v = K - c * math.cos(phi), y - a * math.sin(phi)
        d = 2 * (c * u * math.sin(phi) - a * v * math.cos(phi))
        if abs(u * u + v * v - rho * rho) > 1e-9:
            return None
        if sign0 is None:
            sign0 = np.sign(d)
        if np.sign(d) != sign0 or abs(d) < 1e-6:
            return None   # the branch meets (or nearly meets) a singularity
        if k and abs(phi - out[k - 1]) > 0.2:
            return None   # jumped to another branch
        out[k] = phi
    return out


def lift_loop(slice_text: str = "alpha2=asin(1/6)", geom=None, *, centre=None,
              radius=None, steps: int = 4000) -> dict:
    """Build a loop in a joint slice, lift it, and certify the lift.

    Parameters
    ----------
    slice_text : str
        ``alpha2=VALUE``.
    centre : (rho1, alpha3), optional
        Centre of the circle; by default the first certified cusp point of the
        slice (:func:`certify.cusps.find_cusps`).
    radius : float, optional
        Default: 0.1, or less than half the distance to the next cusp.
    steps : int
        Pieces of the certificate.

    Returns
    -------
    dict with ``start_pose``, ``end_pose`` (x, y, phi), ``joint_start``,
    ``joint_end`` (rho1, alpha2, alpha3; equal), ``certified``,
    ``assembly_mode_changed``, ``det_a_sign``, ``centre``, ``radius``,
    ``encircled_cusps``, ``path`` (sampled joint and pose curves).
    """
    geom = geom or Geometry()
    found = find_cusps(slice_text, geom)
    cusps = [(0.5 * sum(c["rho1"]), 0.5 * sum(c["alpha3"])) for c in found["cusps"]]
    if centre is None:
        if not cusps:
            raise InputError(f"no cusp point in {slice_text}; give --centre RHO1,ALPHA3")
        centre = cusps[0]
    rc, ac = (float(v) for v in centre)
    if radius is None:
        others = [math.hypot(p - rc, q - ac) for p, q in cusps if (p, q) != (rc, ac)]
        radius = min([0.1] + [0.45 * d for d in others])
    r = float(radius)
    if not r > 0 or rc - r <= 0:
        raise InputError("the loop radius must be positive and keep rho1 > 0")
    name, expr = split_slice(slice_text)
    alpha2 = 0.5 * sum(slice_enclosure(expr, angle=True, pad=False))
    Y = ia.scale(geom.l2, ia.sin(slice_enclosure(expr, angle=True, pad=False)))
    y = geom.l2 * math.sin(alpha2)
    encircled = [i for i, (p, q) in enumerate(cusps) if math.hypot(p - rc, q - ac) < r]
    ts = np.linspace(0.0, 1.0, steps + 1)
    best = None
    # start where the circle has the most DKP solutions (inside the cusp's wedge)
    th = np.linspace(0, math.tau, 360, endpoint=False)
    Q = np.column_stack([rc + r * np.cos(th), np.full(th.size, alpha2), ac + r * np.sin(th)])
    counts, _ = dkp(Q, geom=geom)
    top = counts.max()
    arc = np.flatnonzero(counts == top)
    th0 = float(th[arc[len(arc) // 2]])
    q0 = np.array([[rc + r * math.cos(th0), alpha2, ac + r * math.sin(th0)]])
    n0, poses0 = dkp(q0, geom=geom)
    tried = []
    for j in range(int(n0[0])):
        for sgn in (1.0, -1.0):
            lift = _float_lift(float(poses0[0, j, 2]), ts, rc, ac, r, th0, sgn, y, geom)
            if lift is None:
                tried.append({"solution": j, "direction": sgn, "lift": "meets a singularity"})
                continue
            cert = certify_lift(lift, ts, rc, ac, r, th0, sgn, Y, geom)
            tried.append({"solution": j, "direction": sgn, "certified": cert["certified"]})
            if not cert["certified"]:
                continue
            cand = (lift, sgn, cert)
            if best is None or (cert["different_pose"] and not best[2]["different_pose"]):
                best = cand
    if best is None:
        return {"certified": False, "centre": [rc, ac], "radius": r, "tried": tried,
                "encircled_cusps": encircled, "slice": slice_text}
    lift, sgn, cert = best
    K0 = geom.l3 * math.cos(q0[0, 2])

    def pose(phi):
        return [K0 - geom.b * math.cos(phi), y, float(math.remainder(phi, math.tau))]
    sample = np.linspace(0, ts.size - 1, 181).astype(int)
    rho, a3 = _circle(ts[sample], rc, ac, r, th0, sgn)
    phis = lift[sample]
    return {"slice": slice_text, "centre": [rc, ac], "radius": r,
            "encircled_cusps": encircled, "certified": cert["certified"],
            "assembly_mode_changed": cert["different_pose"],
            "returns_to_start": cert["same_pose"], "det_a_sign": cert["det_a_sign"],
            "start_pose": pose(lift[0]), "end_pose": pose(lift[-1]),
            "start_phi_enclosure": cert["start_phi"], "end_phi_enclosure": cert["end_phi"],
            "joint_start": [float(v) for v in q0[0]], "joint_end": [float(v) for v in q0[0]],
            "pieces": cert["pieces"], "tried": tried,
            "path": {"rho1": rho.tolist(), "alpha3": a3.tolist(),
                     "x": (geom.l3 * np.cos(a3) - geom.b * np.cos(phis)).tolist(),
                     "phi": [math.remainder(p, math.tau) for p in phis]}}


# --- any mechanism ------------------------------------------------------------------
def _pose_forms(P, X, Q):
    """Float F and dF/dX at pose X, joints Q (midpoints of thin enclosures)."""
    n = len(X)
    keys = [f"F{a}" for a in range(n)] + [f"A{a}{b}" for a in range(n) for b in range(n)]
    vals = enclose_forms(P, keys, [(v, v) for v in X] + [(q, q) for q in Q])
    mid = np.array([0.5 * a + 0.5 * b for a, b in vals])
    return mid[:n], mid[n:].reshape(n, n)


def _dkp_poses(m, fixed, q) -> np.ndarray:
    """Float DKP solutions (poses) of a 3-DOF mechanism at the free joints ``q``:
    roots of the derived reduction in t = tan(phi/2), then (x, y) = num / D."""
    from certify.derive import derive
    red = derive(m).reductions[0]
    names = m.ring.names()
    bank = _float_bank(m)
    joint_vals = _joint_values(m, fixed, q)

    def values(c, s):
        out = []
        for nm in names:
            if nm == "cos_phi":
                out.append(c)
            elif nm == "sin_phi":
                out.append(s)
            else:
                out.append(joint_vals.get(nm, 0.0))
        return out
    coeffs = np.array([bank.evaluate(k, values(0.0, 0.0)) for k in range(red.degree + 1)],
                      dtype=np.float64).ravel()
    top = np.max(np.abs(coeffs))
    k = coeffs.size - 1
    while k > 0 and abs(coeffs[k]) <= 1e-13 * top:
        k -= 1
    roots = np.roots(coeffs[k::-1])
    phis = [2.0 * math.atan(z.real) for z in roots if abs(z.imag) <= 1e-9 * (1 + abs(z))]
    if k < coeffs.size - 1:
        phis.append(math.pi)
    out = []
    base = red.degree + 1
    for phi in phis:
        c, s = math.cos(phi), math.sin(phi)
        v = values(c, s)
        D = float(bank.evaluate(base, v))
        nx, ny = (float(bank.evaluate(base + 1 + j, v)) for j in range(2))
        out.append((nx / D, ny / D, phi))
    return np.array(out).reshape(-1, 3)


@lru_cache(maxsize=8)
def _float_bank(m):
    """Float evaluation bank of the reduction's coefficients in t, D, num_x, num_y
    (pictures and proposals only, never proofs)."""
    from certify.algebra import PolyBank
    from certify.derive import derive
    red = derive(m).reductions[0]
    R = m.ring
    ix, iy = R.variable_to_index("x"), R.variable_to_index("y")
    polys = [c.project_to_context(R) if c.context() is not R else c for c in red.coeffs]
    polys += [red.D, red.num[ix], red.num[iy]]
    return PolyBank.from_flint(polys, R.names())


def _joint_values(m, fixed, q) -> dict:
    """Ring-variable values of the joints: the slice's and the free ones ``q``."""
    vals = {}
    free = [v for v in m.joints if v.name != fixed[0]]
    fv = m.variable(fixed[0])
    for v, x in [(fv, 0.5 * (fixed[1] + fixed[2]))] + list(zip(free, q)):
        if v.is_angle:
            vals[f"cos_{v.name}"], vals[f"sin_{v.name}"] = math.cos(x), math.sin(x)
        else:
            vals[v.name] = x
    return vals


def _newton_pose(P, X, q, iters: int = 30):
    """Float Newton steps on F(., q) from the pose X; None if the Jacobian is singular."""
    X = np.array(X, dtype=np.float64)
    for _ in range(iters):
        F, A = _pose_forms(P, X, q)
        try:
            dX = np.linalg.solve(A, F)
        except np.linalg.LinAlgError:
            return None
        X = X - dX
        if np.abs(dX).max() < 1e-14 * (1 + np.abs(X).max()):
            break
    return X


def _continue(P, X0, ts, centre, r, th0, sgn):
    """Newton continuation of the pose X0 along the circle; None if it fails."""
    out = np.empty((ts.size, len(X0)))
    X = np.array(X0, dtype=np.float64)
    d0 = None
    for k, t in enumerate(ts):
        q = _circle(t, centre[0], centre[1], r, th0, sgn)
        X = _newton_pose(P, X, q)
        if X is None:
            return None
        F, A = _pose_forms(P, X, q)
        if np.abs(F).max() > 1e-9:
            return None
        d = np.linalg.det(A)
        if d0 is None:
            d0 = np.sign(d)
        if np.sign(d) != d0:
            return None   # the branch meets a singularity
        if k and np.abs(X - out[k - 1]).max() > 0.2 * (1 + np.abs(X).max()):
            return None   # jumped to another branch
        out[k] = X
    return out


def _pose_distance(m, a, b) -> float:
    """Largest coordinate difference of two poses, angles modulo 2 pi."""
    d = np.abs(np.asarray(a) - np.asarray(b))
    for j, v in enumerate(m.pose):
        if v.is_angle:
            d[j] = abs(math.remainder(float(a[j] - b[j]), math.tau))
    return float(d.max())


def _proposer(P, lift, ts, centre, r, th0, sgn):
    """A float pose near the lift at any ``t``: Newton from the nearest sample."""
    def propose(t):
        k = min(int(np.searchsorted(ts, t)), ts.size - 1)
        X = lift[k].copy()
        q = _circle(t, centre[0], centre[1], r, th0, sgn)
        Y = _newton_pose(P, X, q)
        return X if Y is None else Y
    return propose


def lift_loop_mechanism(m, slice_text: str, *, centre=None, radius=None, steps: int = 400,
                        cusps=None) -> dict:
    """A loop about a cusp of a joint slice of any 3-DOF mechanism, lifted and certified.

    Parameters
    ----------
    m : certify.mechanism.Mechanism
    slice_text : str
        ``NAME=VALUE`` fixing one joint, e.g. ``rho1=17`` for the 3-RPR.
    centre : (q_a, q_b), optional
        Centre in the plane of the two free joints; by default the first
        certified cusp (:func:`certify.triple.find_cusps`).
    radius : float, optional
        Default: 2 % of the free joints' smaller domain, or less than half the
        distance to the next cusp.
    cusps : dict, optional
        A result of :func:`certify.triple.find_cusps` for the slice (to reuse).

    Returns
    -------
    dict with ``certified``, ``assembly_mode_changed``, ``returns_to_start``,
    ``start_pose``, ``end_pose`` (by pose variable), ``joint_start``,
    ``joint_end`` (by joint; equal), ``det_a_sign``, ``centre``, ``radius``,
    ``encircled_cusps``, ``pieces``, ``tried``.
    """
    from certify.continuation import certify_lift as certify_any, lift_problem
    from certify.triple import find_cusps as find_any, parse_slice
    if m.dof != 3:
        raise InputError(f"{m.name} has 2 degrees of freedom and no joint slice: a loop "
                         "about a cusp needs a 3-DOF mechanism (and the five-bar has none)")
    fixed = parse_slice(m, slice_text)
    free = [v.name for v in m.joints if v.name != fixed[0]]
    found = cusps if cusps is not None else find_any(m, slice_text)
    pts = [(0.5 * sum(c[free[0]]), 0.5 * sum(c[free[1]])) for c in found["cusps"]]
    if centre is None:
        if not pts:
            raise InputError(f"no cusp point in {slice_text}; give --centre "
                             f"{free[0].upper()},{free[1].upper()}")
        centre = pts[0]
    centre = tuple(float(v) for v in centre)
    spans = [m.domain(v)[1] - m.domain(v)[0] for v in free]
    if radius is None:
        others = [math.hypot(p - centre[0], q - centre[1]) for p, q in pts
                  if math.hypot(p - centre[0], q - centre[1]) > 1e-9]
        radius = min([0.02 * min(spans)] + [0.45 * d for d in others])
    r = float(radius)
    if not r > 0:
        raise InputError("the loop radius must be positive")
    for j, v in enumerate(free):
        lo, hi = m.domain(v)
        if not m.variable(v).is_angle and not (lo < centre[j] - r and centre[j] + r < hi):
            raise InputError(f"the loop leaves the domain [{lo:g}, {hi:g}] of {v}")
    encircled = [i for i, (p, q) in enumerate(pts)
                 if math.hypot(p - centre[0], q - centre[1]) < r]
    P = lift_problem(m, fixed)
    ts = np.linspace(0.0, 1.0, steps + 1)
    # start where the circle has the most DKP solutions (inside a cusp's wedge)
    th = np.linspace(0, math.tau, 720, endpoint=False)
    counts = [len(_dkp_poses(m, fixed, (centre[0] + r * math.cos(a),
                                        centre[1] + r * math.sin(a)))) for a in th]
    top = max(counts)
    arc = [i for i, c in enumerate(counts) if c == top]
    th0 = float(th[arc[len(arc) // 2]])
    q0 = _circle(0.0, centre[0], centre[1], r, th0, 1.0)
    tried, lifts = [], []
    for j, X0 in enumerate(_dkp_poses(m, fixed, q0)):
        for sgn in (1.0, -1.0):
            lift = _continue(P, X0, ts, centre, r, th0, sgn)
            if lift is None:
                tried.append({"solution": j, "direction": sgn, "lift": "meets a singularity"})
                continue
            moved = _pose_distance(m, lift[0], lift[-1]) > 1e-6
            lifts.append((not moved, j, sgn, lift))
    # certify the float lifts that change assembly mode first; stop at the first proof
    best = None
    for _, j, sgn, lift in sorted(lifts, key=lambda e: e[0]):
        cert = certify_any(m, fixed, lift, ts, centre, r, th0, sgn,
                           propose=_proposer(P, lift, ts, centre, r, th0, sgn))
        tried.append({"solution": j, "direction": sgn, "certified": cert["certified"],
                      **({} if cert["certified"] else {"reason": cert["reason"]})})
        if cert["certified"]:
            best = (lift, cert)
            break
    joints = {fixed[0]: 0.5 * (fixed[1] + fixed[2]), free[0]: q0[0], free[1]: q0[1]}
    base = {"mechanism": m.name, "slice": slice_text,
            "centre": dict(zip(free, centre)), "radius": r, "encircled_cusps": encircled,
            "tried": tried, "joint_start": joints, "joint_end": joints,
            "notes": [n for n in (m.rational_note(),) if n]}
    if best is None:
        return dict(base, certified=False,
                    reason="no solution's continuation was proved along the loop")
    lift, cert = best
    pose = [v.name for v in m.pose]
    return dict(base, certified=True, assembly_mode_changed=cert["different_pose"],
                returns_to_start=cert["same_pose"], det_a_sign=cert["det_a_sign"],
                start_pose=dict(zip(pose, lift[0].tolist())),
                end_pose=dict(zip(pose, lift[-1].tolist())),
                start_enclosure=dict(zip(pose, cert["start"])),
                end_enclosure=dict(zip(pose, cert["end"])), pieces=cert["pieces"])

"""Path certificate in a workspace slice.

A path is a polyline of poses ``(x, phi)`` in the slice ``y = y0``; segment
``i`` is ``X(s) = (1 - s) X_i + s X_{i+1}``, ``s in [0, 1]``, between the
float vertices exactly (the interval evaluation of ``(1 - s) X_i + s X_{i+1}``
encloses the true segment, with no rounded direction vector).

For S_P and S_C (section IV.B, IV.E; the trigonometric forms of
:mod:`certify.algebra`, valid across ``phi = pi``) and for reachability, each
segment is cut into pieces of ``s`` on which one of these is proved:

* the polynomial keeps one sign (its enclosure excludes 0);
* it crosses 0 exactly once: its derivative along the segment excludes 0 on
  the piece and its proved signs at the two ends differ; the piece is then
  narrowed by bisection to width ``tol`` in ``s`` (a crossing enclosure);
* undecided: the piece reached ``min_width`` with neither (a tangency or a
  crossing at a vertex), or the budget of ``max_pieces`` enclosures per
  polynomial and segment ran out (a path lying on S_P = 0 would otherwise be
  bisected down to ``min_width`` everywhere: 2^30 pieces); the path is then not
  certified, and the undecided pieces are listed, merged where they touch.

Enclosures are the natural one intersected with the mean-value form in
``s`` with the exact gradient (``dP/ds = P_x dx + P_phi dphi``).
"""
from __future__ import annotations

import math
import time

import numpy as np

from . import fibre, intervals as ia
from .algebra import kernel_polynomials
from .boxes import tables
from .errors import InputError
from .exact import slice_enclosure
from .expressions import split_slice
from .geometry import Geometry
from .jit import jit


@jit
def _seg_enclose(be, bl, bh, offs, dmax, f, xa, xb, pa, pb, ylo, yhi, slo, shi):
    """(P enclosure, dP/ds enclosure) of bank form ``f`` over ``s in [slo, shi]``."""
    S = (slo, shi)
    om = ia.sub((1.0, 1.0), S)
    X = ia.add(ia.mul(om, (xa, xa)), ia.mul(S, (xb, xb)))
    P = ia.add(ia.mul(om, (pa, pa)), ia.mul(S, (pb, pb)))
    sm = 0.5 * slo + 0.5 * shi
    Sm = (sm, sm)
    omm = ia.sub((1.0, 1.0), Sm)
    Xm = ia.add(ia.mul(omm, (xa, xa)), ia.mul(Sm, (xb, xb)))
    Pm = ia.add(ia.mul(omm, (pa, pa)), ia.mul(Sm, (pb, pb)))
    C, Sn = ia.cos(P), ia.sin(P)
    Cm, Snm = ia.cos(Pm), ia.sin(Pm)
    vlo = np.array([X[0], ylo, C[0], Sn[0]])
    vhi = np.array([X[1], yhi, C[1], Sn[1]])
    mlo = np.array([Xm[0], ylo, Cm[0], Snm[0]])
    mhi = np.array([Xm[1], yhi, Cm[1], Snm[1]])
    tb, tm = tables(vlo, vhi, mlo, mhi, dmax)
    k = 4 * f
    nat = ia.poly_enclose_table(be, bl, bh, offs[k], offs[k + 1], tb[0], tb[1])
    vm = ia.poly_enclose_table(be, bl, bh, offs[k], offs[k + 1], tm[0], tm[1])
    px = ia.poly_enclose_table(be, bl, bh, offs[k + 1], offs[k + 2], tb[0], tb[1])
    pp = ia.poly_enclose_table(be, bl, bh, offs[k + 3], offs[k + 4], tb[0], tb[1])
    dx = ia.sub((xb, xb), (xa, xa))
    dp = ia.sub((pb, pb), (pa, pa))
    deriv = ia.add(ia.mul(px, dx), ia.mul(pp, dp))
    mv = ia.add(vm, ia.mul(deriv, ia.sub(S, Sm)))
    return ia.intersect(nat, mv), deriv


@jit
def _seg_reach(g, xa, xb, pa, pb, ylo, yhi, slo, shi):
    """+1 reachable on the whole piece, -1 nowhere, 0 undecided."""
    S = (slo, shi)
    om = ia.sub((1.0, 1.0), S)
    X = ia.add(ia.mul(om, (xa, xa)), ia.mul(S, (xb, xb)))
    P = ia.add(ia.mul(om, (pa, pa)), ia.mul(S, (pb, pb)))
    W = ia.add(X, ia.scale(g[3], ia.cos(P)))
    l2, l3 = g[0], g[1]
    if ylo > -l2 and yhi < l2 and W[0] > -l3 and W[1] < l3:
        return 1
    if yhi <= -l2 or ylo >= l2 or W[1] <= -l3 or W[0] >= l3:
        return -1
    return 0


def _merge(pieces):
    """Sorted (lo, hi) pieces with touching ones joined."""
    out = []
    for lo, hi in sorted(pieces):
        if out and out[-1][1] >= lo:
            out[-1] = (out[-1][0], max(out[-1][1], hi))
        else:
            out.append((lo, hi))
    return out


def _pieces(sign_of, deriv_sign_of, tol, min_width, max_pieces=10_000):
    """Cut [0, 1] into proved-sign pieces, single crossings and undecided pieces.

    Returns ``(signs, crossings, undecided, exhausted)``; ``exhausted`` is True
    when the budget of ``max_pieces`` pieces ran out, what was left on the
    stack being then undecided.
    """
    signs, crossings, undecided = [], [], []
    stack = [(0.0, 1.0)]
    examined = 0
    exhausted = False
    while stack:
        if examined >= max_pieces:
            exhausted = True
            undecided += stack
            break
        examined += 1
        lo, hi = stack.pop()
        s = sign_of(lo, hi)
        if s != 0:
            signs.append((lo, hi, s))
            continue
        if deriv_sign_of(lo, hi) != 0:
            a, b = sign_of(lo, lo), sign_of(hi, hi)
            if a != 0 and b != 0 and a != b:
                # exactly one zero; narrow it, keeping the sign change
                while hi - lo > tol:
                    m = 0.5 * lo + 0.5 * hi
                    sm = sign_of(m, m)
                    if sm == 0 or m <= lo or m >= hi:
                        break
                    if sm == a:
                        lo = m
                    else:
                        hi = m
                crossings.append((lo, hi, a, b))
                continue
        if hi - lo < min_width:
            undecided.append((lo, hi))
            continue
        m = 0.5 * lo + 0.5 * hi
        stack.append((m, hi))
        stack.append((lo, m))
    signs.sort()
    crossings.sort()
    undecided = _merge(undecided)
    merged = []
    for lo, hi, sg in signs:
        if merged and merged[-1][1] == lo and merged[-1][2] == sg:
            merged[-1] = (merged[-1][0], hi, sg)
        else:
            merged.append((lo, hi, sg))
    return merged, crossings, undecided, exhausted


def _at(va, vb, lo, hi):
    """Enclosure of (1 - s) va + s vb over s in [lo, hi]."""
    S = (lo, hi)
    om = ia.sub((1.0, 1.0), S)
    return list(ia.add(ia.mul(om, (va, va)), ia.mul(S, (vb, vb))))


def certify_path(points, slice_text: str = "y=0.5", geom=None, *, tol: float = 1e-12,
                 min_width: float = 1e-9, max_pieces: int = 10_000) -> dict:
    """Prove the signs of S_P and S_C along a polyline in a workspace slice.

    Parameters
    ----------
    points : (N, 2) array-like of (x, phi)
    slice_text : str
        ``"y=VALUE"``.
    tol : float
        Width in ``s`` of each crossing enclosure.
    min_width : float
        Pieces narrower than this are left undecided.
    max_pieces : int
        Budget: enclosures per polynomial and segment; what is left when it
        runs out is undecided.

    Returns
    -------
    dict with ``sp_crossings`` and ``sc_crossings`` (lists of
    ``{"segment", "s", "x", "phi", "from", "to"}``, enclosures as [lo, hi]),
    ``sp_pieces``, ``sc_pieces`` (``{"segment", "s", "sign"}``),
    ``reachable`` (bool, proved on the whole path), ``undecided``
    (``{"segment", "polynomial", "s"}``: pieces on which no sign of S_P or S_C
    was proved), ``reach_undecided`` (pieces where reachability was not
    decided), ``budget_exhausted`` and ``certified`` (no undecided piece).
    """
    geom = geom or Geometry()
    P = np.asarray(points, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 2 or P.shape[0] < 2:
        raise InputError("a path needs at least two (x, phi) points")
    if not np.all(np.isfinite(P)):
        raise InputError("path points must be finite numbers")
    name, expr = split_slice(slice_text) if "=" in slice_text else ("", "")
    if name != "y":
        raise InputError("a path lives in a workspace slice y=VALUE, e.g. --slice y=0.5")
    t0 = time.perf_counter()
    ylo, yhi = slice_enclosure(expr, angle=False, pad=False)
    bank = kernel_polynomials(geom)[0]
    g = geom.as_array()
    out = {"slice": slice_text, "points": P.tolist(), "sp_crossings": [], "sc_crossings": [],
           "sp_pieces": [], "sc_pieces": [], "undecided": [], "reachable": True,
           "reach_undecided": [], "budget_exhausted": False}
    for i in range(P.shape[0] - 1):
        xa, pa = P[i]
        xb, pb = P[i + 1]
        rs = _pieces(lambda lo, hi: _seg_reach(g, xa, xb, pa, pb, ylo, yhi, lo, hi),
                     lambda lo, hi: 0, tol, min_width, max_pieces)
        if rs[2] or any(s != 1 for *_, s in rs[0]):
            out["reachable"] = False
        out["reach_undecided"] += [{"segment": i, "s": [lo, hi]} for lo, hi in rs[2]]
        out["budget_exhausted"] |= rs[3]
        for f, key in ((0, "sp"), (1, "sc")):
            def sign_of(lo, hi, f=f):
                v, _ = _seg_enclose(bank.exps, bank.clo, bank.chi, bank.offsets, bank.dmax,
                                    f, xa, xb, pa, pb, ylo, yhi, lo, hi)
                return ia.sign(v)

            def dsign_of(lo, hi, f=f):
                _, d = _seg_enclose(bank.exps, bank.clo, bank.chi, bank.offsets, bank.dmax,
                                    f, xa, xb, pa, pb, ylo, yhi, lo, hi)
                return ia.sign(d)

            signs, crossings, undecided, exhausted = _pieces(sign_of, dsign_of, tol,
                                                             min_width, max_pieces)
            out["budget_exhausted"] |= exhausted
            out[f"{key}_pieces"] += [{"segment": i, "s": [lo, hi], "sign": int(s)}
                                     for lo, hi, s in signs]
            out[f"{key}_crossings"] += [
                {"segment": i, "s": [lo, hi], "x": _at(xa, xb, lo, hi),
                 "phi": _at(pa, pb, lo, hi), "from": int(a), "to": int(b)}
                for lo, hi, a, b in crossings]
            out["undecided"] += [{"segment": i, "polynomial": key, "s": [lo, hi]}
                                 for lo, hi in undecided]
    out["certified"] = not out["undecided"]
    out["seconds"] = time.perf_counter() - t0
    return out


def sign_at(poly_index: int, x: float, phi: float, y: float = 0.5, geom=None) -> int:
    """Proved sign of S_P (0) or S_C (1) at one pose (0 when not proved)."""
    bank = kernel_polynomials(geom or Geometry())[0]
    v, _ = _seg_enclose(bank.exps, bank.clo, bank.chi, bank.offsets, bank.dmax, poly_index,
                        x, x, phi, phi, y, y, 0.0, 0.0)
    return ia.sign(v) if not math.isnan(v[0]) else 0


# --- any mechanism -------------------------------------------------------------------
@jit
def _pose_piece(bk, ints, roles, owner, lo, hi, branches, X):
    """(reach, sign of det A) over the pose box X in a working mode (0: not proved)."""
    nv = roles.shape[0]
    V = np.zeros((nv, 2))
    plo, phi = fibre.power_tables(nv, bk[4])
    B = np.zeros((lo.shape[0], 2))
    reach, da, finite, M = fibre.det_a_over_pose(bk, ints, roles, owner, lo, hi, branches,
                                                 V, plo, phi, X, B, fibre.fibre_work(V, B))
    if reach != 1:
        return reach, 0
    return 1, ia.sign(da)


def certify_path_mechanism(m, points, slice_text: str | None = None, mode: int = 0, *,
                           min_width: float = 1e-9, max_pieces: int = 10_000) -> dict:
    """Prove the sign of det A (S_P) along a polyline in a 2D workspace of any mechanism.

    The workspace of a 2-DOF mechanism, or a slice ``NAME=VALUE`` fixing one
    pose variable of a 3-DOF one (``phi=0.5`` for the 3-RPR); ``points`` give
    the two other pose variables in the mechanism's order. The joints come from
    the inverse kinematics of working mode ``mode`` (:func:`certify.fibre.ik_box`),
    so det A is proved for that mode's motion. Each segment is cut as in
    :func:`certify_path`; a crossing is a piece narrower than ``min_width``
    whose end poses have proved opposite signs (an odd number of crossings, by
    the intermediate value theorem: without a derivative along the path, one
    crossing is not proved single).

    Returns
    -------
    dict with ``sp_pieces``, ``sp_crossings`` (``count: "odd"``),
    ``undecided``, ``reach_undecided``, ``reachable``, ``budget_exhausted``,
    ``certified`` (every piece has a proved sign or a proved sign change) and
    ``meets_no_singularity`` (certified, reachable and no crossing).
    """
    from .derive import derive
    from .exact import slice_enclosure
    d = derive(m)
    pose = [v.name for v in m.pose]
    if m.dof == 3:
        if not slice_text or "=" not in slice_text:
            raise InputError(f"a path of {m.name} lives in a workspace slice NAME=VALUE "
                             f"with NAME one of {', '.join(pose)}, e.g. --slice phi=0.5")
        name, expr = split_slice(slice_text)
        if name not in pose:
            raise InputError(f"slice {slice_text!r}: NAME must be one of {', '.join(pose)}")
        fixed = (pose.index(name), *slice_enclosure(expr, angle=m.variable(name).is_angle,
                                                    pad=False))
    elif slice_text:
        raise InputError(f"{m.name} has a 2D workspace: give the path without --slice")
    else:
        fixed = None
    if not 0 <= mode < len(d.modes):
        raise InputError(f"{m.name} has {len(d.modes)} working mode(s); mode takes 0 to "
                         f"{len(d.modes) - 1}")
    P = np.asarray(points, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 2 or P.shape[0] < 2 or not np.all(np.isfinite(P)):
        raise InputError("a path needs at least two points of two finite coordinates")
    axes = [j for j in range(m.dof) if fixed is None or j != fixed[0]]
    for j, ax in enumerate(axes):
        lo_, hi_ = m.domain(pose[ax])
        if not m.variable(pose[ax]).is_angle and not (
                (P[:, j] >= lo_).all() and (P[:, j] <= hi_).all()):
            raise InputError(f"the path leaves the domain [{lo_:g}, {hi_:g}] of {pose[ax]}")
    k = fibre.pack(d)
    b = k.bank
    bk = fibre.bank_args(b)
    branches = np.array(d.modes[mode], dtype=np.int64)
    t0 = time.perf_counter()
    out = {"mechanism": m.name, "slice": slice_text, "mode": mode, "points": P.tolist(),
           "sp_pieces": [], "sp_crossings": [], "undecided": [], "reach_undecided": [],
           "reachable": True, "budget_exhausted": False}
    for i in range(P.shape[0] - 1):
        a, c = P[i], P[i + 1]

        def box(lo, hi):
            X = np.empty((m.dof, 2))
            for j, ax in enumerate(axes):
                X[ax] = _at(a[j], c[j], lo, hi)
            if fixed is not None:
                X[fixed[0]] = fixed[1:]
            return X

        def reach_of(lo, hi):
            return _pose_piece(bk, k.ints, k.roles, k.owner, k.lo, k.hi, branches,
                               box(lo, hi))[0]

        def sign_of(lo, hi):
            r, s = _pose_piece(bk, k.ints, k.roles, k.owner, k.lo, k.hi, branches,
                               box(lo, hi))
            return s if r == 1 else 0

        rs = _pieces(reach_of, lambda lo, hi: 0, 0.0, min_width, max_pieces)
        if rs[2] or any(s != 1 for *_, s in rs[0]):
            out["reachable"] = False
        out["reach_undecided"] += [{"segment": i, "s": [lo, hi]} for lo, hi in rs[2]]
        signs, _, undecided, exhausted = _pieces(sign_of, lambda lo, hi: 0, 0.0, min_width,
                                                 max_pieces)
        out["budget_exhausted"] |= rs[3] or exhausted
        out["sp_pieces"] += [{"segment": i, "s": [lo, hi], "sign": int(s)}
                             for lo, hi, s in signs]
        for lo, hi in undecided:
            sa, sb = sign_of(lo, lo), sign_of(hi, hi)
            where = {"segment": i, "s": [lo, hi],
                     **{pose[ax]: _at(a[j], c[j], lo, hi) for j, ax in enumerate(axes)}}
            if sa and sb and sa != sb and hi - lo < 2 * min_width:
                out["sp_crossings"].append(dict(where, frm=int(sa), to=int(sb), count="odd"))
            else:
                out["undecided"].append(where)
    out["certified"] = not out["undecided"]
    out["meets_no_singularity"] = (out["certified"] and out["reachable"]
                                   and not out["sp_crossings"])
    out["seconds"] = time.perf_counter() - t0
    return out

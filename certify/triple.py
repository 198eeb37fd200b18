"""Cusps of any mechanism, certified: triple roots of its reduced DKP polynomial.

A cusp point of the joint space is a joint point where three solutions of the
direct kinematic problem (DKP) meet. The derivation (:mod:`certify.derive`)
reduces the DKP to one polynomial ``G(v; q)`` in a pose variable ``v``
(``phi`` for a 3-DOF mechanism, ``y`` or ``x`` for a 2-DOF one); the other
pose variables are ``num / D``. Where the degeneracy factor ``D`` does not
vanish, the DKP solutions are the roots of ``G`` with their multiplicities
(``G = D^2 E(num / D, v)`` with ``E`` the remaining equation), so a cusp is a
zero of the square system

    G = dG/dv = d2G/dv2 = 0

in ``(v, q_a, q_b)``: the two free joints of a joint slice of a 3-DOF
mechanism, or both joints of a 2-DOF one. For ``v = phi`` the derivatives
are taken in ``phi`` itself (chain rule on ``cos phi, sin phi``), so a cusp
at ``phi = pi`` is no exception, as it would be in ``t = tan(phi/2)``.

Method
------
1. Branch and prune over the domain (lengths over their domains, angles over
   ``[-pi, pi]`` widened by one ulp): a box is discarded when the centred
   enclosure (:func:`certify.fibre.centred_form`) of ``G``, ``G'`` or ``G''``
   excludes 0. The search has a budget of boxes; what it leaves is reported.
2. The boxes narrower than the prune width are grouped into touching
   clusters; the Krawczyk operator (:mod:`certify.krawczyk`) on the inflated
   hull of each proves a unique zero there and narrows it.
3. A proved zero is a cusp of the mechanism only if ``D`` is proved non-zero
   on its box (else it is reported undecided, never as a cusp: a zero of the
   reduced polynomial where the elimination degenerates need not be a
   solution). ``d3G/dv3`` proved non-zero makes it exactly a triple root.
4. A cluster where the Krawczyk test fails is cleared when the constraint
   equations themselves have no singular solution with the pose over the
   cluster (:func:`certify.fibre.no_singular_solution`): a cusp is a singular
   solution. This also decides boxes near ``D = 0``, where ``G`` can vanish
   to higher order without three solutions meeting.
5. A reduction of degree 2 or less has no triple root where it applies; a
   2-DOF mechanism's clusters where every reduction degenerates are examined
   by :func:`_degenerate_point`.

Every zero of the system in the domain lies in a box of step 2 (the rest
were excluded), so when every cluster is settled the listed cusps are all the
cusps of the domain: ``excluded_elsewhere``.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numba import prange

from . import intervals as ia
from . import fibre as fb
from .algebra import PolyBank
from .boxes import BLOCK
from .derive import adjugate, derive, diff, trig
from .errors import InputError
from .exact import slice_enclosure
from .jit import jit, pjit
from .krawczyk import krawczyk, midpoint, touching_clusters
from .mechanism import Mechanism


# --- the problem -----------------------------------------------------------------
@dataclass
class Problem:
    """A square polynomial system over a box domain, packed for the kernels.

    Attributes
    ----------
    mechanism : Mechanism
    unknowns : (n,) int64
        Mechanism-variable indices of the unknowns.
    names : tuple of str
        Their names.
    lo, hi : (n,) float64
        The search domain of each unknown.
    periodic : (n,) bool
    equations : (n,) int64
        Bank forms of the system's equations.
    bk : tuple
        The bank (``exps, clo, chi, offsets, dmax``) of every form.
    forms : dict
        Bank index of each named form; each form is a polynomial followed by
        its gradient in every mechanism variable (the centred form's rows).
    roles, owner : ring-variable layout (:func:`certify.fibre.pack`)
    V0, M0, B0 : base enclosures (the slice joint filled in)
    slice : (name, lo, hi) or None
    packed : certify.fibre.Kernels of the mechanism
    """

    mechanism: Mechanism
    unknowns: np.ndarray
    names: tuple
    lo: np.ndarray
    hi: np.ndarray
    periodic: np.ndarray
    equations: np.ndarray
    bk: tuple
    forms: dict
    roles: np.ndarray
    owner: np.ndarray
    V0: np.ndarray
    M0: np.ndarray
    B0: np.ndarray
    slice: tuple | None
    packed: object


def scaled(p):
    """``p`` divided by its largest coefficient (exact): the 3-RPR's coefficients
    reach 1e60, and the zero set is what matters."""
    if p.is_zero():
        return p
    big = max(abs(c) for c in p.coeffs())
    return p * (1 / big)


def parse_slice(m: Mechanism, slice_text: str | None):
    """``(name, lo, hi)``: the joint slice of a 3-DOF mechanism, enclosed; None for
    a 2-DOF one. Checked before any computation."""
    joints = [v.name for v in m.joints]
    if m.dof == 2:
        if slice_text:
            raise InputError(f"{m.name} has 2 degrees of freedom: its cusps are found in "
                             "the whole joint space, without --slice")
        return None
    if not slice_text or "=" not in slice_text:
        raise InputError(f"cusps of {m.name} (3 DOF) are found in a joint slice: give "
                         f"--slice NAME=VALUE with NAME one of {', '.join(joints)}")
    name, _, expr = (s.strip() for s in slice_text.partition("="))
    if name not in joints or not expr:
        raise InputError(f"slice {slice_text!r}: cusps of {m.name} are found in a joint "
                         f"slice NAME=VALUE with NAME one of {', '.join(joints)}")
    v = m.variable(name)
    lo, hi = slice_enclosure(expr, angle=v.is_angle, pad=False)
    if not v.is_angle:
        dlo, dhi = m.domain(name)
        if not (dlo <= lo and hi <= dhi):
            raise InputError(f"slice {slice_text!r} lies outside the domain "
                             f"[{dlo:g}, {dhi:g}] of {name}")
    return (name, lo, hi)


def pack_forms(m: Mechanism, unknowns, named: dict, equations, fixed) -> Problem:
    """Pack the forms ``named`` (name -> polynomial) and the system ``equations``
    (names) over the box domain of ``unknowns`` (variable names)."""
    variables = m.variables
    vnames = [v.name for v in variables]
    polys, forms = [], {}
    for key, p in named.items():
        forms[key] = len(polys)
        polys.append(p)
        for v in variables:
            polys.append(diff(p, m, v.name))
    R = m.ring
    bank = PolyBank.from_flint(polys, R.names())
    packed = fb.pack(derive(m))
    nv = len(R.names())
    V0 = np.zeros((nv, 2))
    M0 = np.zeros((nv, 2))
    B0 = np.zeros((len(variables), 2))
    if fixed is not None:
        j = vnames.index(fixed[0])
        fb.set_variable(V0, packed.roles, packed.owner, j, fixed[1], fixed[2])
        mid = 0.5 * fixed[1] + 0.5 * fixed[2]
        fb.set_variable(M0, packed.roles, packed.owner, j, mid, mid)
        B0[j] = fixed[1:]
    lo, hi, per = [], [], []
    for u in unknowns:
        if m.variable(u).is_angle:
            # widened by one ulp: the closed domain holds +-pi
            a, b = ia.round_down(-math.pi), ia.round_up(math.pi)
        else:
            a, b = m.domain(u)
        lo.append(a)
        hi.append(b)
        per.append(m.variable(u).is_angle)
    return Problem(mechanism=m,
                   unknowns=np.array([vnames.index(u) for u in unknowns], dtype=np.int64),
                   names=tuple(unknowns), lo=np.array(lo), hi=np.array(hi),
                   periodic=np.array(per),
                   equations=np.array([forms[e] for e in equations], dtype=np.int64),
                   bk=fb.bank_args(bank),
                   forms=forms, roles=packed.roles, owner=packed.owner, V0=V0, M0=M0,
                   B0=B0, slice=fixed, packed=packed)


def reduced_problem(m: Mechanism, fixed, reduction: int = 0) -> tuple:
    """The cusp system ``G = G' = G'' = 0`` in ``(v, free joints)`` (module notes).

    Returns ``(problem, degree, pose_keys)``: the DKP degree of the reduction
    and the forms of the eliminated pose variables' numerators.
    """
    d = derive(m)
    red = d.reductions[reduction]
    free = [v.name for v in m.joints if fixed is None or v.name != fixed[0]]
    unk = [red.var] + free
    G = [scaled(red.G)]
    for _ in range(3):
        G.append(trig(diff(G[-1], m, red.var), m))
    named = {f"G{i}": g for i, g in enumerate(G)}
    for i in range(3):
        for j, u in enumerate(unk):
            named[f"J{i}{j}"] = G[i + 1] if j == 0 else trig(diff(G[i], m, u), m)
    # D and the numerators share one scale: the pose is their quotient
    big = max(abs(c) for p in [red.D, *red.num.values()] for c in p.coeffs())
    named["D"] = red.D * (1 / big)
    names = m.ring.names()
    pose_keys = []
    for idx, p in red.num.items():
        named[f"n{names[idx]}"] = p * (1 / big)
        pose_keys.append(f"n{names[idx]}")
    return pack_forms(m, unk, named, ["G0", "G1", "G2"], fixed), red.degree, tuple(pose_keys)


def _tangency(m: Mechanism, d, j: int):
    """``grad_X(det A) . k_j`` with ``k_j`` column ``j`` of ``adj(A)``."""
    adj = adjugate(d.A)
    grad = [diff(d.det_a, m, v.name) for v in m.pose]
    c = sum((grad[i] * adj[i][j] for i in range(m.dof)), m.ring.constant(0))
    return scaled(trig(c, m))


@lru_cache(maxsize=16)
def full_square(m: Mechanism, fixed, j: int) -> Problem:
    """The square system ``F = 0, det A = 0, C_j = 0`` with its Jacobian forms
    ``K{a}{b}`` (for Krawczyk on the constraint equations; :func:`full_problem`)."""
    d = derive(m)
    free = [v.name for v in m.joints if fixed is None or v.name != fixed[0]]
    unk = [v.name for v in m.pose] + free
    eqs = [scaled(f) for f in m.polynomials] + [scaled(d.det_a), _tangency(m, d, j)]
    named = {f"E{a}": e for a, e in enumerate(eqs)}
    for a, e in enumerate(eqs):
        for b, u in enumerate(unk):
            named[f"K{a}{b}"] = trig(diff(e, m, u), m)
    return pack_forms(m, unk, named, [f"E{a}" for a in range(len(eqs))], fixed)


def full_problem(m: Mechanism, fixed) -> Problem:
    """The cusp system of the constraint equations themselves (no elimination).

    Unknowns: the pose and the free joints. Equations: ``F_i = 0``,
    ``det A = 0`` and ``grad_X(det A) . k_j = 0`` for the columns ``k_j`` of
    ``adj(A)``, which span the kernel of ``A`` where its rank is ``n - 1``: at
    a cusp the kernel direction is tangent to the singular set, the condition
    for three solutions, not two, to meet (a fold has it transverse). A box
    is excluded when any of these excludes 0 (where ``adj(A) = 0`` every
    tangency form vanishes, so such a point is never excluded by them).
    """
    d = derive(m)
    free = [v.name for v in m.joints if fixed is None or v.name != fixed[0]]
    pose = [v.name for v in m.pose]
    named = {f"F{i}": scaled(f) for i, f in enumerate(m.polynomials)}
    named["detA"] = scaled(d.det_a)
    for j in range(m.dof):
        named[f"C{j}"] = _tangency(m, d, j)
    eqs = list(named)
    return pack_forms(m, pose + free, named, eqs, fixed)


# --- kernels -------------------------------------------------------------------------
@jit
def _setup(box, unk, roles, owner, V0, M0, B0, V, M, B):
    """Enclosures of the ring variables over a box of the unknowns (and its midpoint)."""
    V[:, :] = V0
    M[:, :] = M0
    B[:, :] = B0
    for j in range(unk.shape[0]):
        lo, hi = box[2 * j], box[2 * j + 1]
        fb.set_variable(V, roles, owner, unk[j], lo, hi)
        mid = min(max(0.5 * lo + 0.5 * hi, lo), hi)
        fb.set_variable(M, roles, owner, unk[j], mid, mid)
        B[unk[j], 0], B[unk[j], 1] = lo, hi


@jit
def _form(bk, k, V, M, B, plo, phi):
    return fb.centred_form(bk, k, k + 1, V, M, B, plo, phi)


@pjit
def _excludes(boxes, bk, ks, unk, roles, owner, V0, M0, B0, first, out):
    """``out[i, f]``: form ``ks[f]`` excludes 0 on box i (with ``first``, the
    forms after the first that excludes 0 are not evaluated and left False)."""
    nv, dm = V0.shape[0], bk[4] + 1
    n = boxes.shape[0]
    for blk in prange((n + BLOCK - 1) // BLOCK):
        # scratch per block (_setup overwrites V, M, B from the templates per box)
        V = np.empty_like(V0)
        M = np.empty_like(M0)
        B = np.empty_like(B0)
        plo, phi = fb.power_tables(nv, dm - 1)
        for i in range(blk * BLOCK, min(n, (blk + 1) * BLOCK)):
            _setup(boxes[i], unk, roles, owner, V0, M0, B0, V, M, B)
            done = False
            for f in range(ks.shape[0]):
                if done:
                    out[i, f] = False
                    continue
                e = _form(bk, ks[f], V, M, B, plo, phi)
                out[i, f] = e[0] > 0.0 or e[1] < 0.0
                done = first and out[i, f]


@jit
def _values(box, bk, ks, unk, roles, owner, V0, M0, B0):
    """Enclosures ``(len(ks), 2)`` of the forms ``ks`` over one box."""
    nv, dm = V0.shape[0], bk[4] + 1
    V = np.empty_like(V0)
    M = np.empty_like(M0)
    B = np.empty_like(B0)
    plo, phi = fb.power_tables(nv, dm - 1)
    _setup(box, unk, roles, owner, V0, M0, B0, V, M, B)
    out = np.empty((ks.shape[0], 2))
    for i in range(ks.shape[0]):
        e = _form(bk, ks[i], V, M, B, plo, phi)
        out[i, 0], out[i, 1] = e[0], e[1]
    return out


def enclose_forms(p: Problem, keys, X) -> list:
    """Enclosures of the named forms over the box X (a list of (lo, hi))."""
    box = np.array([v for iv in X for v in iv], dtype=np.float64)
    ks = np.array([p.forms[k] for k in keys], dtype=np.int64)
    out = _values(box, p.bk, ks, p.unknowns, p.roles, p.owner, p.V0, p.M0, p.B0)
    return [(float(a), float(b)) for a, b in out]


def _fj(p: Problem):
    """Midpoint values and Jacobian of the reduced system, for :func:`krawczyk`."""
    jk = [f"J{i}{j}" for i in range(3) for j in range(3)]

    def fj(X):
        m = midpoint(X)
        Fm = enclose_forms(p, ["G0", "G1", "G2"], [(v, v) for v in m])
        J = enclose_forms(p, jk, X)
        return Fm, [J[3 * i:3 * i + 3] for i in range(3)]
    return fj


def _nonzero(e) -> bool:
    return e[0] > 0.0 or e[1] < 0.0


# --- the search ----------------------------------------------------------------------
def _domain_box(p: Problem) -> np.ndarray:
    return np.array([[v for j in range(len(p.names)) for v in (p.lo[j], p.hi[j])]])


def _split(boxes, span, width):
    """``(done, children)``: the boxes narrower than ``width`` (a fraction of
    ``span`` on every axis), and the others bisected along their relatively
    widest axis."""
    rel = (boxes[:, 1::2] - boxes[:, 0::2]) / span
    small = rel.max(axis=1) < width
    done = boxes[small]
    boxes, rel = boxes[~small], rel[~small]
    axis = rel.argmax(axis=1)
    rows = np.arange(boxes.shape[0])
    mid = 0.5 * boxes[rows, 2 * axis] + 0.5 * boxes[rows, 2 * axis + 1]
    lo, hi = boxes.copy(), boxes.copy()
    lo[rows, 2 * axis + 1] = mid
    hi[rows, 2 * axis] = mid
    return done, np.concatenate([lo, hi])


def _branch_and_prune(p: Problem, prune_width: float, max_boxes: int, boxes=None,
                      known=()):
    """Boxes (N, 2n) where every equation may vanish, narrower than ``prune_width``
    (a fraction of the domain); the number examined; the hull of what the budget
    left (or None). Starts from the whole domain, or from ``boxes``; a box inside
    one of the ``known`` boxes (each proved to hold one zero, already found) is
    dropped."""
    span = p.hi - p.lo
    n = len(p.names)
    if boxes is None:
        boxes = _domain_box(p)
    small, examined, left = [], 0, None
    while boxes.shape[0]:
        if examined + boxes.shape[0] > max_boxes:
            left = {"box": {nm: [float(boxes[:, 2 * j].min()), float(boxes[:, 2 * j + 1].max())]
                            for j, nm in enumerate(p.names)},
                    "boxes": int(boxes.shape[0]), "reason": "box budget"}
            break
        examined += boxes.shape[0]
        ex = np.empty((boxes.shape[0], p.equations.size), dtype=np.bool_)
        _excludes(boxes, p.bk, p.equations, p.unknowns, p.roles, p.owner, p.V0, p.M0, p.B0,
                  True, ex)
        keep = ~ex.any(axis=1)
        for K in known:
            inside = np.ones(boxes.shape[0], dtype=bool)
            for j, (a, b) in enumerate(K):
                inside &= (boxes[:, 2 * j] >= a) & (boxes[:, 2 * j + 1] <= b)
            keep &= ~inside
        done, boxes = _split(boxes[keep], span, prune_width)
        small.append(done)
    small = np.concatenate(small) if small else np.empty((0, 2 * n))
    return small, examined, left


def _fj_square(P: Problem):
    """Midpoint values and Jacobian of a :func:`full_square` system."""
    n = len(P.names)
    eq = [f"E{a}" for a in range(n)]
    jk = [f"K{a}{b}" for a in range(n) for b in range(n)]

    def fj(X):
        m = midpoint(X)
        Fm = enclose_forms(P, eq, [(v, v) for v in m])
        J = enclose_forms(P, jk, X)
        return Fm, [J[n * a:n * a + n] for a in range(n)]
    return fj


def _float_newton(fj, u, steps: int = 40):
    """Float Newton iterates of a system from ``u`` (a proposal, proved by Krawczyk)."""
    u = np.array(u, dtype=np.float64)
    for _ in range(steps):
        Fm, J = fj([(v, v) for v in u])
        F = np.array([0.5 * a + 0.5 * b for a, b in Fm])
        A = np.array([[0.5 * a + 0.5 * b for a, b in row] for row in J])
        if not (np.all(np.isfinite(F)) and np.all(np.isfinite(A))):
            return None
        try:
            du = np.linalg.solve(A, F)
        except np.linalg.LinAlgError:
            return None
        u = u - du
        if not np.all(np.isfinite(u)):
            return None
        if np.abs(du).max() <= 1e-15 * (1.0 + np.abs(u).max()):
            break
    return u


def _search_full(m, fixed, full: Problem, p: Problem, X, tol, max_boxes):
    """Every cusp of the constraint equations with the reduced unknowns in X.

    For a cluster the reduced system cannot settle (near ``D = 0`` it vanishes
    on sheets that hold no cusp, and its Jacobian is nearly singular at a cusp
    there): branch and prune on the full system of :func:`full_problem` over
    the pose domain times X; each cluster it leaves gets a float Newton
    proposal on a square system ``F = 0, det A = 0, C_j = 0``
    (:func:`full_square`) from its midpoint and Krawczyk on a box around it
    (the largest that passes); the boxes inside a proved box are dropped and
    the rest pruned again, finer. Returns ``(boxes, P, settled, examined)``:
    the proved cusps' boxes in ``P``'s unknowns, and whether every other box
    was excluded within the budget.
    """
    b0 = _domain_box(full)[0]
    for i, n in enumerate(p.names):
        k = full.names.index(n)
        b0[2 * k], b0[2 * k + 1] = X[i]
    boxes, known, found, P_used = b0[None, :], [], [], None
    examined = 0
    width = FULL_WIDTH
    while True:
        small, n_, left = _branch_and_prune(full, width, max(0, max_boxes - examined),
                                            boxes, known=known)
        examined += n_
        if left is not None:
            return found, P_used, False, examined
        if small.shape[0] == 0:
            return found, P_used, True, examined
        if width <= EQUATIONS_WIDTH:
            return found, P_used, False, examined
        for cl in touching_clusters(small):
            hull = _inflate(cl, full)
            start = midpoint(hull)
            for j in range(m.dof):
                P = full_square(m, fixed, j)
                fj = _fj_square(P)
                u = _float_newton(fj, start)
                if u is None or not all(hull[i][0] <= u[i] <= hull[i][1]
                                        for i in range(len(u))):
                    continue
                if any(all(K[i][0] <= u[i] <= K[i][1] for i in range(len(u))) for K in known):
                    break   # a zero already proved
                span = P.hi - P.lo
                for e in (16, 20, 24, 28, 32):   # the largest box Krawczyk proves first
                    Xs = [(u[i] - span[i] * 2.0 ** -e, u[i] + span[i] * 2.0 ** -e)
                          for i in range(len(u))]
                    ok, box = krawczyk(fj, Xs, tol)
                    if ok:
                        known.append(Xs)
                        found.append(box)
                        P_used = P
                        break
                break
        boxes = small
        width *= 2.0 ** -4


def _inflate(cl, p: Problem):
    X = []
    for j in range(len(p.names)):
        a, b = float(cl[:, 2 * j].min()), float(cl[:, 2 * j + 1].max())
        pad = 0.5 * (b - a) + 1e-9 * (p.hi[j] - p.lo[j])
        X.append((a - pad, b + pad))
    return X


def _same(X, Y, p: Problem) -> bool:
    """Do two proved boxes hold the same zero (overlap, modulo 2 pi on angles)?"""
    for j in range(len(p.names)):
        a, b = X[j], Y[j]
        shifts = (0.0, 2.0 * math.pi, -2.0 * math.pi) if p.periodic[j] else (0.0,)
        if not any(a[0] <= b[1] + s + 1e-12 and b[0] + s - 1e-12 <= a[1] for s in shifts):
            return False
    return True


#: a cluster that no proof settles is pruned again at this fraction of its width,
#: at most this many times
REFINE_FACTOR = 2.0 ** -3
REFINE_LEVELS = 4
#: the full-system search starts pruning at this fraction of the domain, and
#: refines down to EQUATIONS_WIDTH
FULL_WIDTH = 2.0 ** -14
EQUATIONS_WIDTH = 2.0 ** -30


def find_cusps(m: Mechanism, slice_text: str | None = None, *, tol: float = 1e-10,
               prune_width: float = 2.0 ** -10, max_boxes: int = 3_000_000) -> dict:
    """Every cusp point of a joint slice (3 DOF) or of the joint space (2 DOF), certified.

    Parameters
    ----------
    m : Mechanism
    slice_text : str
        ``"NAME=VALUE"`` with NAME a joint, for a 3-DOF mechanism; None for a
        2-DOF one.
    tol : float
        Width below which each cusp's box is reported.
    prune_width : float
        Boxes narrower than this fraction of the domain go to the Krawczyk test.
    max_boxes : int
        Budget of boxes, over every stage of the search.

    Returns
    -------
    dict with ``cusps`` (each joint and pose variable by name as ``[lo, hi]``,
    ``triple_root``), ``excluded_elsewhere``, ``undecided`` (with a reason
    each), ``cleared`` (clusters with no cusp, proved from the equations),
    ``degenerate``, ``boxes_examined``, ``seconds``.

    Examples
    --------
    >>> from certify.mechanism import load
    >>> out = find_cusps(load("fivebar"))
    >>> out["cusps"], out["excluded_elsewhere"]
    ([], True)
    """
    t0 = time.perf_counter()
    fixed = parse_slice(m, slice_text)
    p, degree, pose_keys = reduced_problem(m, fixed)
    undecided, cleared, degenerate, found, by_equations = [], [], [], [], []
    if degree <= 2:
        examined = _low_degree(m, fixed, tol, undecided, degenerate, max_boxes)
    else:
        full = full_problem(m, fixed)
        small, examined, left = _branch_and_prune(p, prune_width, max_boxes)
        if left:
            undecided.append(left)
        # a cluster the Krawczyk test cannot settle is pruned again, finer (a
        # coarse cluster can join a zero to boxes that hold none), then handed
        # to the equations themselves (near D = 0 the reduced system has zeros
        # that are no cusps)
        work = [(cl, prune_width) for cl in touching_clusters(small)]
        while work:
            cl, width = work.pop()
            X = _inflate(cl, p)
            ok, box = krawczyk(_fj(p), X, tol)
            if ok:
                if not any(_same(box, f, p) for f in found):
                    found.append(box)
                continue
            # near D = 0 the reduced system vanishes on whole sheets that hold
            # no cusp: the equations decide the cluster at once (refining it
            # would only cut the sheet into many clusters)
            near_d0 = not _nonzero(enclose_forms(p, ["D"], X)[0])
            if not near_d0 and width > prune_width * REFINE_FACTOR ** REFINE_LEVELS:
                sub, n, left = _branch_and_prune(p, width * REFINE_FACTOR,
                                                 max(0, max_boxes - examined), cl)
                examined += n
                if left:
                    undecided.append(left)
                work += [(c, width * REFINE_FACTOR) for c in touching_clusters(sub)]
                continue
            boxes, P, settled, n = _search_full(m, fixed, full, p, X, tol,
                                                max(0, max_boxes - examined))
            examined += n
            for box in boxes:
                proj = [box[P.names.index(nm)] for nm in p.names]
                if not any(_same(proj, f, p) for f in found):
                    found.append(proj)
                    by_equations.append((proj, box, P))
            if settled:
                if not boxes:
                    cleared.append({"box": _named(p, X), "boxes": int(cl.shape[0]),
                                    "reason": "no cusp of the constraint equations there"})
                continue
            undecided.append({"box": _named(p, X), "boxes": int(cl.shape[0]),
                              "reason": "no Krawczyk proof, and the equations did not "
                                        "settle it within the budget"})
    cusps = []
    full_boxes = {id(proj): (box, P) for proj, box, P in by_equations}
    for box in found:
        c = _cusp(p, box, pose_keys, full_boxes.get(id(box)))
        if c is None:
            continue
        if "reason" in c:
            undecided.append(c)
        else:
            cusps.append(c)
    cusps.sort(key=lambda c: tuple(c[n][0] for n in p.names[1:]))
    return {"mechanism": m.name, "slice": slice_text, "cusps": cusps,
            "excluded_elsewhere": not undecided, "undecided": undecided,
            "cleared": cleared, "degenerate": degenerate,
            "boxes_examined": int(examined), "reduction": p.names[0],
            "dkp_degree": degree, "seconds": time.perf_counter() - t0,
            # the mechanism proved: name the rationals that stand for irrational
            # derived parameters (Mechanism.rationalised)
            "notes": [n for n in (m.rational_note(),) if n]}


def _named(p: Problem, X) -> dict:
    return {n: [float(X[j][0]), float(X[j][1])] for j, n in enumerate(p.names)}


def _cusp(p: Problem, box, pose_keys, full=None):
    """The cusp of a proved box, or an undecided entry, or None (outside the domain).

    ``full``: ``(box, P)`` when the cusp was proved on the constraint equations
    (its pose is then that box, and ``D`` need not be proved non-zero)."""
    for j in range(len(p.names)):
        if p.periodic[j]:
            continue
        if box[j][1] < p.lo[j] or box[j][0] > p.hi[j]:
            return None
        if box[j][0] < p.lo[j] or box[j][1] > p.hi[j]:
            return {"box": _named(p, box), "boxes": 0,
                    "reason": "a zero on the edge of the joint domain"}
    keys = ["D", "G3", *pose_keys]
    vals = dict(zip(keys, enclose_forms(p, keys, box)))
    m = p.mechanism
    if full is not None:
        fbox, P = full
        out = {n: [float(fbox[j][0]), float(fbox[j][1])] for j, n in enumerate(P.names)}
        if p.slice is not None:
            out[p.slice[0]] = [p.slice[1], p.slice[2]]
        out = {v.name: out[v.name] for v in m.variables if v.name in out}
        # exactly three solutions: proved through the reduction where it applies
        out["triple_root"] = _nonzero(vals["D"]) and _nonzero(vals["G3"])
        out["proved_on"] = "constraint equations"
        return out
    if not _nonzero(vals["D"]):
        return {"box": _named(p, box), "boxes": 0,
                "reason": "a triple root of the reduced polynomial where the elimination "
                          "degenerates (D may vanish)"}
    out = _named(p, box)
    for k in keys[2:]:
        out[k[1:]] = list(ia.div(vals[k], vals["D"]))
    if p.slice is not None:
        out[p.slice[0]] = [p.slice[1], p.slice[2]]
    # every pose and joint variable by name, angles wrapped into [-pi, pi]
    out = {v.name: out[v.name] for v in m.variables if v.name in out}
    out["triple_root"] = _nonzero(vals["G3"])
    out["proved_on"] = "reduced polynomial"
    return out


#: joint boxes of the low-degree proof are split down to this fraction of the domain
LOW_DEGREE_WIDTH = 2.0 ** -12


def _low_degree(m, fixed, tol, undecided, degenerate, max_boxes) -> int:
    """No cusp where a reduction of degree <= 2 applies (module notes, step 5).

    A joint box is cleared when some reduction ``r`` of degree <= 2 has ``D_r``
    and the leading coefficient ``L_r`` of ``G_r`` both proved non-zero on it:
    there ``G_r`` has exactly its degree, so every joint point has at most two
    DKP solutions and no three meet. What is left is split; a cluster left at
    the finest width is a *degenerate point* when (i) Krawczyk proves that the
    ``D_r`` have exactly one common zero ``q*`` in it and (ii) each ``L_r`` is
    proved, exactly, to be a rational multiple of ``sum_r D_r^2`` (then every
    other point of the cluster is cleared by some ``r``). ``q*`` is no cusp
    either: every other joint point near it has at most two solutions, while
    three real solutions exist arbitrarily near a cusp. Returns the number of
    boxes examined.
    """
    d = derive(m)
    reds = [r for r in d.reductions if r.degree <= 2]
    free = [v.name for v in m.joints if fixed is None or v.name != fixed[0]]
    named = {}
    for k, r in enumerate(reds):
        named[f"D{k}"] = scaled(r.D)
        named[f"L{k}"] = scaled(r.coeffs[-1])
    square = len(reds) == len(free)
    if square:
        for k in range(len(reds)):
            for j, u in enumerate(free):
                named[f"JD{k}{j}"] = trig(diff(named[f"D{k}"], m, u), m)
    P = pack_forms(m, free, named, [f"D{k}" for k in range(len(reds))], fixed)
    # (ii), exactly: L_r = c_r * sum D_r^2 with c_r rational
    total = sum((r.D * r.D for r in reds), m.ring.constant(0))
    total = trig(total, m)
    identity = square and all(
        _proportional(trig(r.coeffs[-1], m), total) for r in reds)
    ks = np.array([P.forms[f"{t}{k}"] for k in range(len(reds)) for t in "DL"],
                  dtype=np.int64)
    span = P.hi - P.lo
    boxes = _domain_box(P)
    small, examined = [], 0
    while boxes.shape[0]:
        if examined + boxes.shape[0] > max_boxes:
            undecided.append({"box": {n: [float(boxes[:, 2 * j].min()),
                                          float(boxes[:, 2 * j + 1].max())]
                                      for j, n in enumerate(P.names)},
                              "boxes": int(boxes.shape[0]), "reason": "box budget"})
            break
        examined += boxes.shape[0]
        ex = np.empty((boxes.shape[0], ks.size), dtype=np.bool_)
        _excludes(boxes, P.bk, ks, P.unknowns, P.roles, P.owner, P.V0, P.M0, P.B0, False,
                  ex)
        cleared = np.zeros(boxes.shape[0], dtype=bool)
        for k in range(len(reds)):
            cleared |= ex[:, 2 * k] & ex[:, 2 * k + 1]
        done, boxes = _split(boxes[~cleared], span, LOW_DEGREE_WIDTH)
        small.append(done)
    small = np.concatenate(small) if small else np.empty((0, 2 * len(free)))
    n = len(free)
    eq = [f"D{k}" for k in range(len(reds))]
    jk = [f"JD{k}{j}" for k in range(len(reds)) for j in range(n)]

    def fj(X):
        mp = midpoint(X)
        Fm = enclose_forms(P, eq, [(v, v) for v in mp])
        J = enclose_forms(P, jk, X)
        return Fm, [J[n * k:n * k + n] for k in range(len(reds))]

    for cl in touching_clusters(small):
        X = _inflate(cl, P)
        ok, box = krawczyk(fj, X, tol) if square else (False, X)
        if ok and identity:
            degenerate.append({"joints": _named(P, box), "boxes": int(cl.shape[0]),
                               "reason": "every reduction's D vanishes here (the legs' "
                                         "linear combination vanishes identically); "
                                         "every other joint point near it has at most "
                                         "two DKP solutions, so it is no cusp"})
            continue
        undecided.append({"box": _named(P, X), "boxes": int(cl.shape[0]),
                          "reason": "every reduction may degenerate here"})
    return examined


def _proportional(p, q) -> bool:
    """Is ``p`` a non-zero rational multiple of ``q`` (exactly)?"""
    if p.is_zero() or q.is_zero():
        return False
    c = p.leading_coefficient() / q.leading_coefficient()
    return p == q * c

"""Rigorous box tests for any mechanism, from its derived polynomials.

Every polynomial of a :class:`~certify.derive.Derivation` lives in one ring,
the mechanism's (a variable per length, ``cos_v, sin_v`` per angle), so one
array of variable enclosures ``V`` (``nv x 2``) serves them all: a box of the
joint space or of the workspace fills the rows of its variables, the inverse
kinematics fills the joint rows of a workspace box, and a piece of the reduced
DKP variable fills the rest. Every enclosure is outward rounded
(:mod:`certify.intervals`) and every coefficient enclosed
(:class:`certify.algebra.PolyBank`).

The DKP count test (the *fibre test*)
-------------------------------------
The number of real DKP solutions is constant on a connected set of joint
values if no joint point of it has a real double root of the reduced DKP
polynomial ``G`` (and, for a reduced length variable on a bounded domain, no
root reaches an end of the domain). A box Q passes when the range of the
reduced variable is covered by pieces I on each of which ``G(I x Q)`` or
``dG(I x Q)`` excludes 0: a double root would need both to vanish at one
point. Deciding the real fibre instead of the sign of the discriminant also
accepts boxes where the discriminant vanishes without a real double root
(two complex roots meeting), which no discriminant sign test can. On each
piece with a root (``dG`` excludes 0) the solution's det A does not vanish:
for a *definite* reduction (:class:`certify.derive.Reduction`) ``G' = +-D det A``
at a root and a root with ``D = 0`` is double; otherwise, and for the leg signs
``dF_i/dq_i`` of a mechanism whose working mode depends on the pose, the pose
of the piece is enclosed and det A and the leg signs are proved non-zero. So
the counts per det A sign (and per mode) are constant too, as proved, not
assumed. Pieces near a zero of D, where G can have double roots that are no
solutions, are decided from the equations themselves
(:func:`no_singular_solution`).

Before the fibre test, a joint box tries the factors of the DKP discriminant
and a workspace box the characteristic surfaces, where the derivation gives
them (:func:`disc_test`, :func:`sc_test`). Enclosures are the natural
extension intersected with the centred form on the box of the mechanism's
variables (:func:`centred`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numba.extending import overload

from . import intervals as ia
from . import univariate as uv
from .algebra import PolyBank
from .derive import Derivation, diff, var_names
from .jit import JIT_OPTIONS, jit
from .mechanism import cos_name, sin_name

#: ring-variable roles
ROLE_LENGTH, ROLE_COS, ROLE_SIN = 0, 1, 2
#: evaluations of the fibre test per box before it gives up (undecided)
FIBRE_BUDGET = 400
#: the same where a derived test (discriminant factors, characteristic
#: surfaces) came first and failed: the box then most likely meets a true
#: boundary, where no budget helps (the fibre test still accepts the boxes
#: where a complex pair meets, if it can do so quickly)
FIBRE_FALLBACK_BUDGET = 32
#: initial pieces of the reduced variable's range
FIBRE_PIECES = 16
#: smallest piece, as a fraction of the range
FIBRE_MIN_WIDTH = 2.0 ** -18


@dataclass(frozen=True)
class Kernels:
    """A derivation packed for the Numba kernels.

    Attributes
    ----------
    bank : PolyBank
        Every polynomial, in the mechanism's ring.
    index : dict
        Name -> polynomial number in ``bank``.
    ints : (K,) int64
        The integer description read by the kernels (:func:`pack`).
    roles, owner : (nv,) int64
        Per ring variable: its role (length, cos, sin) and the index of its
        mechanism variable (pose first, then joints).
    """

    bank: PolyBank
    index: dict
    ints: np.ndarray
    roles: np.ndarray
    owner: np.ndarray
    lo: np.ndarray
    hi: np.ndarray


# ints layout: fixed header, then per reduction, then per leg
H_DOF, H_NRED, H_NLEG, H_DETA, H_JMODES, H_NDISC, H_DISC, H_F, H_NSC, H_SC, H_RED = \
    0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10
R_STRIDE = 13    # var_owner, G, dG, D, num_x, num_y, definite, D_joint, co_start, degree,
#                  co_grad (or -1), the two equations linear in (x, y) (or -1)
# the gradient rows of G (then of dG) follow the coefficient rows: co_start + degree + 1;
# co_grad: the gradient rows of each coefficient (nvar a coefficient), for
# tan_half_test; -1 where a coefficient holds a pose variable (not a family in
# the joints alone) or the degree exceeds univariate.MAX_COEFFS - 1
L_STRIDE = 9     # kind, joint_owner, p0, p1, p2, dq, nbranch, two_branch_pos, dF/dX rows


def pack(d: Derivation, disc_factors=(), sc_factors=()) -> Kernels:
    """Pack a derivation's polynomials and structure for the kernels.

    ``disc_factors``: the factors of the DKP discriminant in the joints
    (:func:`certify.derive.discriminant_factors`), for the discriminant test
    that :func:`disc_test` runs before the fibre test; empty to use the fibre
    test alone. ``sc_factors``: the characteristic surfaces in the
    mechanism's ring (:func:`certify.derive.characteristic_surfaces_trig`),
    for the workspace test of :func:`sc_test`.
    """
    m = d.mechanism
    R = m.ring
    names = R.names()
    variables = m.variables
    roles = np.zeros(len(names), dtype=np.int64)
    owner = np.zeros(len(names), dtype=np.int64)
    for k, v in enumerate(variables):
        for n in var_names(m, v):
            i = names.index(n)
            owner[i] = k
            roles[i] = ROLE_COS if n == cos_name(v.name) and v.is_angle else \
                ROLE_SIN if n == sin_name(v.name) and v.is_angle else ROLE_LENGTH
    polys, index = [], {}

    def add(key, p):
        index[key] = len(polys)
        polys.append(p)
        return index[key]

    ints = [0] * H_RED
    ints[H_DOF] = m.dof
    ints[H_NRED] = len(d.reductions)
    ints[H_NLEG] = len(d.legs)
    ints[H_DETA] = add("det_a", d.det_a)
    for v in variables:                     # its gradient, for the centred form
        add(f"det_a_{v.name}", diff(d.det_a, m, v.name))
    ints[H_JMODES] = 1 if d.joint_modes else 0
    ints[H_F] = len(polys)
    for i, f in enumerate(m.polynomials):
        add(f"F{i}", f)
    pose_names = [v.name for v in m.pose]
    red_rows = []
    for r, red in enumerate(d.reductions):
        row = [0] * R_STRIDE
        row[0] = pose_names.index(red.var)
        row[1] = add(f"G{r}", red.G)
        row[2] = add(f"dG{r}", red.dG)
        row[3] = add(f"D{r}", red.D)
        ix, iy = names.index("x"), names.index("y")
        row[4] = add(f"nx{r}", red.num[ix]) if ix in red.num else -1
        row[5] = add(f"ny{r}", red.num[iy]) if iy in red.num else -1
        row[6] = 1 if red.definite else 0
        row[7] = 1 if red.D_joint else 0
        # coefficients of G in the reduced variable (t = tan(phi/2) for phi), in
        # the mechanism ring (t-contexts are projected: they hold no t)
        row[8] = len(polys)
        for k, c in enumerate(red.coeffs):
            add(f"co{r}_{k}", c.project_to_context(R) if c.context() is not R else c)
        row[9] = red.degree
        # centred form: gradients of G and dG in every mechanism variable
        for key, poly in (("G", red.G), ("dG", red.dG)):
            index[f"grad_{key}{r}"] = len(polys)
            for v in variables:
                add(f"d{key}{r}_{v.name}", diff(poly, m, v.name))
        # the coefficients' gradients (tan_half_test), when the coefficients
        # are functions of the joints alone
        cos_ = [c.project_to_context(R) if c.context() is not R else c for c in red.coeffs]
        pose_rows = {i for v in m.pose for n in var_names(m, v) for i in [names.index(n)]}
        joint_only = all(not any(e[i] for e in c.monoms() for i in pose_rows) for c in cos_)
        row[10] = -1
        # the charts take t = tan(phi/2) of an angle for 3 DOF, the variable
        # itself for a length of a 2-DOF mechanism (as the point labels do)
        kind_ok = m.variable(red.var).is_angle == (m.dof == 3)
        if joint_only and kind_ok and red.degree + 1 <= uv.MAX_COEFFS:
            row[10] = len(polys)
            for k, c in enumerate(cos_):
                for v in variables:
                    add(f"dco{r}_{k}_{v.name}", diff(c, m, v.name))
        row[11] = row[12] = -1
        for j, e in enumerate(red.linear):
            row[11 + j] = add(f"lin{r}_{j}", e)
        red_rows.extend(row)
    leg_rows = []
    two = 0
    for i, l in enumerate(d.legs):
        row = [0] * L_STRIDE
        row[0] = 0 if l.kind == "length" else 1
        row[1] = [v.name for v in variables].index(l.joint.name)
        for j, p in enumerate(l.coeffs):
            row[2 + j] = add(f"leg{i}_{j}", p)
        row[5] = add(f"dq{i}", l.dq)
        row[6] = len(l.branches)
        row[7] = two if len(l.branches) == 2 else -1
        two += len(l.branches) == 2
        row[8] = len(polys)
        for v in m.pose:
            add(f"dF{i}_{v.name}", diff(l.F, m, v.name))
        leg_rows.extend(row)
    ints[H_NDISC] = len(disc_factors)
    ints[H_DISC] = len(polys)
    for k, f in enumerate(disc_factors):
        # scaled by its largest coefficient (exact): the raw coefficients of the
        # 3-RPR's discriminant overflow a double
        big = max(abs(c) for c in f.coeffs())
        f = f.project_to_context(R) * (1 / big)
        add(f"disc{k}", f)
        for v in variables:
            add(f"disc{k}_{v.name}", diff(f, m, v.name))
    ints[H_NSC] = len(sc_factors)
    ints[H_SC] = len(polys)
    for k, f in enumerate(sc_factors):
        big = max(abs(c) for c in f.coeffs())
        f = f * (1 / big)
        add(f"sc{k}", f)
        for v in variables:
            add(f"sc{k}_{v.name}", diff(f, m, v.name))
    ints = ints + red_rows + leg_rows
    bank = PolyBank.from_flint(polys, names)
    lo = np.array([m.domain(v.name)[0] for v in variables])
    hi = np.array([m.domain(v.name)[1] for v in variables])
    return Kernels(bank=bank, index=index, ints=np.array(ints, dtype=np.int64),
                   roles=roles, owner=owner, lo=lo, hi=hi)


# --- interval evaluation --------------------------------------------------------
@jit
def enclose(bank_e, bank_lo, bank_hi, offs, k, V, plo, phi, dmax):
    """Natural enclosure of bank polynomial ``k`` over the variable box ``V``."""
    ia.power_table(V[:, 0], V[:, 1], dmax, plo, phi)
    return ia.poly_enclose_table(bank_e, bank_lo, bank_hi, offs[k], offs[k + 1], plo, phi)


@jit
def set_variable(V, roles, owner, var, lo, hi):
    """Fill the rows of mechanism variable ``var`` from its interval [lo, hi]."""
    for i in range(roles.shape[0]):
        if owner[i] != var:
            continue
        if roles[i] == ROLE_LENGTH:
            V[i, 0], V[i, 1] = lo, hi
        elif roles[i] == ROLE_COS:
            c = ia.cos((lo, hi))
            V[i, 0], V[i, 1] = c[0], c[1]
        else:
            s = ia.sin((lo, hi))
            V[i, 0], V[i, 1] = s[0], s[1]


@jit
def role_row(roles, owner, var, role):
    for i in range(roles.shape[0]):
        if owner[i] == var and roles[i] == role:
            return i
    return -1


#: banks of at most this many terms get compiled row kernels (bank_args); a
#: larger one is interpreted: Numba compiles about 0.1 s per term (the 3-RPR's
#: fibre bank, 419 terms, took 51 s), once per machine, against a gain of
#: about 1.6 on the fibre test of the RPR-2PRR (87 terms)
ROW_KERNEL_TERMS = 160


#: the signature of a compiled row kernel (:func:`certify.codegen.compile_rows`)
ROW_SIGNATURE = numba.types.int64(numba.types.int64, numba.types.float64[:, ::1],
                                  numba.types.float64[::1], numba.types.float64[::1])


@numba.cfunc(ROW_SIGNATURE, cache=True, error_model=JIT_OPTIONS["error_model"])
def _no_row_kernel(k, V, cf, out):
    """The row-kernel slot of an interpreted bank (never called: ``bk[8] == 0``)."""
    return 1


_NO_CF = np.zeros(1)


def bank_args(bank):
    """``bk``, a bank as the kernels of this module take it.

    ``(exps, clo, chi, offsets, dmax, coef, row, cf, compiled)``: the terms for
    the interpreter (a power table per box, then a term loop) and, where
    ``compiled == 1``, the bank's compiled row kernel and its coefficients
    (:func:`certify.codegen.compile_rows`), used instead. Compiled when the bank
    has at most :data:`ROW_KERNEL_TERMS` terms.

    Every bank gives a tuple of the same Numba type (an interpreted bank fills
    the row slot with a C callback of the same signature that is never called):
    the kernels taking ``bk`` are compiled once for every mechanism. Dispatching
    on the tuple's length at compile time, the rejected alternative, compiled
    each of them twice (``octree.generic._classify`` alone 70 s a time, measured)
    as soon as a process met a small bank and a large one.
    """
    base = (bank.exps, bank.clo, bank.chi, bank.offsets, max(int(bank.dmax), 1), bank.coef)
    if int(bank.offsets[-1]) > ROW_KERNEL_TERMS:
        return base + (_no_row_kernel, _NO_CF, 0)
    from .codegen import compile_rows
    rk = compile_rows(bank)
    return base + (rk.kernel, rk.cf, 1)


def _prepare(bk, V, plo, phi):
    """Make ``plo, phi`` ready for :func:`_value` over the box ``V``: the power
    table for an interpreted bank, nothing for a compiled one."""
    raise NotImplementedError("called from kernels only")


def _value(bk, k, V, plo, phi):
    """Enclosure of polynomial ``k`` of ``bk`` over ``V`` (after :func:`_prepare`)."""
    raise NotImplementedError("called from kernels only")


def _mid_tables(bk, plo, phi, nv):
    """Scratch for a second box's :func:`_prepare` (the midpoint's tables): rows
    ``nv:`` of tables from :func:`power_tables`, new arrays for smaller ones."""
    raise NotImplementedError("called from kernels only")


@overload(_prepare, jit_options=JIT_OPTIONS, inline="always")
def _prepare_impl(bk, V, plo, phi):
    def impl(bk, V, plo, phi):
        if bk[8] == 0:
            ia.power_table(V[:, 0], V[:, 1], bk[4], plo, phi)
    return impl


@overload(_value, jit_options=JIT_OPTIONS, inline="always")
def _value_impl(bk, k, V, plo, phi):
    # a compiled row kernel's result goes through row 0 of the scratch. A box
    # outside its fast path (non-finite, reversed or huge ends) gets the whole
    # line, which decides nothing: the rejected alternative, the interpreter
    # as a fallback there, cost 130 ns on every call (its argument handling,
    # even where it is not taken)
    def impl(bk, k, V, plo, phi):
        if bk[8] != 0:
            out = plo[0]
            if bk[6](k, V, bk[7], out) != 0:
                return (-math.inf, math.inf)
            return (out[0], out[1])
        return ia.poly_enclose_table(bk[0], bk[1], bk[2], bk[3][k], bk[3][k + 1], plo, phi)
    return impl


@overload(_mid_tables, jit_options=JIT_OPTIONS, inline="always")
def _mid_tables_impl(bk, plo, phi, nv):
    def impl(bk, plo, phi, nv):
        if bk[8] != 0 or plo.shape[0] < 2 * nv:
            return (plo, phi) if bk[8] != 0 else (np.empty_like(plo), np.empty_like(phi))
        return plo[nv:], phi[nv:]
    return impl


@jit
def power_tables(nv, dmax):
    """Scratch ``(plo, phi)`` of the enclosures over ``nv`` variables of a bank
    of degree ``dmax`` (:func:`bank_value`): power tables of a box in rows ``:nv`` (or
    the compiled row kernel's result in row 0), and in rows ``nv:`` the
    midpoint's of :func:`centred_form`, which would otherwise allocate them per
    call for an interpreted bank."""
    return np.empty((2 * nv, dmax + 1)), np.empty((2 * nv, dmax + 1))


# inlined (Numba IR), as are the overloads above: a call passing the bank tuple
# cost 40-160 ns, more than the row kernel's 30-60 ns (measured)
@numba.njit(inline="always", **JIT_OPTIONS)
def bank_value(bk, k, V, plo, phi):
    """Enclosure of polynomial ``k`` of ``bk`` over ``V`` (:func:`bank_args`)."""
    _prepare(bk, V, plo, phi)
    return _value(bk, k, V, plo, phi)


@jit
def leg_solve(bk, ints, o, V, plo, phi, beta):
    """Enclose one leg's IK solution over ``V``: (status, q, cos q, sin q).

    status: 1 the leg closes on the whole box, 0 undecided, -1 nowhere.
    A length leg ``a q^2 + b q + c = 0`` takes the root with ``dF/dq = 2 a q + b``
    of sign beta; an angle leg ``P cos q + Q sin q + R0 = 0`` takes
    ``(cos, sin) = (P R + beta Q w, Q R - beta P w) / N`` with ``R = -R0``,
    ``N = P^2 + Q^2``, ``w = sqrt(N - R^2)``; there ``dF/dq = -P sin q + Q cos q``
    has the sign of beta (:class:`certify.derive.Leg` names the branches so).
    """
    a = bank_value(bk, ints[o + 2], V, plo, phi)
    b = bank_value(bk, ints[o + 3], V, plo, phi)
    c = bank_value(bk, ints[o + 4], V, plo, phi)
    status = 1
    nothing = (math.nan, math.nan)
    if ints[o] == 0:
        if a[0] == 0.0 and a[1] == 0.0:
            q = ia.div(ia.neg(c), b)
        else:
            disc = ia.sub(ia.sqr(b), ia.scale(4.0, ia.mul(a, c)))
            if disc[1] < 0.0:
                return -1, nothing, nothing, nothing
            if not disc[0] > 0.0:
                status = 0
            q = ia.div(ia.add(ia.neg(b), ia.scale(beta, ia.sqrt(disc))), ia.scale(2.0, a))
        return status, q, nothing, nothing
    Rr = ia.neg(c)
    N = ia.add(ia.sqr(a), ia.sqr(b))
    w2 = ia.sub(N, ia.sqr(Rr))
    if w2[1] < 0.0:
        return -1, nothing, nothing, nothing
    if not w2[0] > 0.0:
        status = 0
    w = ia.sqrt(w2)
    cq = ia.intersect(ia.div(ia.add(ia.mul(a, Rr), ia.scale(beta, ia.mul(b, w))), N),
                      (-1.0, 1.0))
    sq = ia.intersect(ia.div(ia.sub(ia.mul(b, Rr), ia.scale(beta, ia.mul(a, w))), N),
                      (-1.0, 1.0))
    return status, nothing, cq, sq


@jit
def _angle_of(cq, sq):
    """An enclosure of the angle whose (cos, sin) lie in the two thin intervals."""
    c = 0.5 * (cq[0] + cq[1])
    s = 0.5 * (sq[0] + sq[1])
    t = math.atan2(s, c)
    # the map (c, s) -> angle is 1/r-Lipschitz near the unit circle (r >= 1/2
    # checked); atan2 errs by a few ulps: widen by both
    r = math.hypot(c, s)
    if r < 0.5:
        return (-math.inf, math.inf)
    e = 2.0 * ((cq[1] - cq[0]) + (sq[1] - sq[0])) / r + 4e-16 * (1.0 + abs(t))
    return (t - e, t + e)


@jit
def ik_box(bk, ints, roles, owner, lo, hi, branches, V, plo, phi, X, Q, M):
    """Enclose the joints of a working mode over the pose box in ``V``.

    ``branches[i]`` is the sign of ``dF_i/dq_i`` of leg ``i`` in the mode.
    ``X`` (dof x 2) is the pose box. Fills the joint rows of ``V`` and ``Q``
    (the joint variables' intervals, angles as angles); returns +1 if every leg has its solution inside its
    domain over the whole box, -1 if some leg has none anywhere, 0 if undecided.
    ``M`` (as ``V``) is scratch: the box's centre.

    The closed-form enclosure over the whole box is wide (the formulas repeat
    the pose variables); where every leg closes on the box it is intersected
    with the mean-value form of the implicit function,
    ``q(m) + sum_j dq/dX_j (X_j - m_j)`` with ``dq/dX_j = -(dF/dX_j) / (dF/dq)``
    enclosed over the box and ``q(m)`` from the formulas at the centre.
    """
    dof = ints[H_DOF]
    base = H_RED + ints[H_NRED] * R_STRIDE
    verdict = 1
    M[:, :] = V
    for j in range(dof):
        m = 0.5 * (X[j, 0] + X[j, 1])
        set_variable(M, roles, owner, j, m, m)
    for i in range(ints[H_NLEG]):
        o = base + i * L_STRIDE
        var = ints[o + 1]
        beta = float(branches[i])
        st, q, cq, sq = leg_solve(bk, ints, o, V, plo, phi, beta)
        if st == -1:
            return -1
        if st == 0:
            verdict = 0
        if ints[o] == 0:
            if math.isnan(q[0]):
                return 0
            if q[1] < lo[var] or q[0] > hi[var]:
                return -1      # wherever the leg closes, its joint is out of its domain
            if not (q[0] >= lo[var] and q[1] <= hi[var]):
                verdict = 0
            Q[var - dof, 0], Q[var - dof, 1] = q[0], q[1]
            r = role_row(roles, owner, var, ROLE_LENGTH)
            V[r, 0], V[r, 1] = q[0], q[1]
        else:
            if math.isnan(cq[0]) or math.isnan(sq[0]):
                return 0
            Q[var - dof, 0], Q[var - dof, 1] = -math.inf, math.inf
            V[role_row(roles, owner, var, ROLE_COS), 0] = cq[0]
            V[role_row(roles, owner, var, ROLE_COS), 1] = cq[1]
            V[role_row(roles, owner, var, ROLE_SIN), 0] = sq[0]
            V[role_row(roles, owner, var, ROLE_SIN), 1] = sq[1]
    if verdict != 1:
        return verdict
    # mean-value refinement, leg by leg (the legs are decoupled)
    for i in range(ints[H_NLEG]):
        o = base + i * L_STRIDE
        var = ints[o + 1]
        rc = role_row(roles, owner, var, ROLE_COS)
        rs = role_row(roles, owner, var, ROLE_SIN)
        rq = role_row(roles, owner, var, ROLE_LENGTH)
        if ints[o] == 0:
            acc = (V[rq, 0], V[rq, 1])
        else:
            # the closed form's angle, when its cos and sin are narrow enough
            acc = _angle_of((V[rc, 0], V[rc, 1]), (V[rs, 0], V[rs, 1])) \
                if (V[rc, 1] - V[rc, 0]) + (V[rs, 1] - V[rs, 0]) < 0.25 else (-math.inf, math.inf)
        st, qm, cm, sm = leg_solve(bk, ints, o, M, plo, phi, float(branches[i]))
        dq = bank_value(bk, ints[o + 5], V, plo, phi)
        if st == 1 and (dq[0] > 0.0 or dq[1] < 0.0):
            mv = qm if ints[o] == 0 else _angle_of(cm, sm)
            for j in range(dof):
                lo_j, hi_j = X[j, 0], X[j, 1]
                if lo_j == hi_j:
                    continue
                mj = 0.5 * (lo_j + hi_j)
                g = bank_value(bk, ints[o + 8] + j, V, plo, phi)
                mv = ia.add(mv, ia.mul(ia.neg(ia.div(g, dq)), ia.sub((lo_j, hi_j), (mj, mj))))
            if ints[o] == 0:
                acc = ia.intersect(acc, mv)
            elif mv[1] - mv[0] < acc[1] - acc[0]:
                acc = mv
        if math.isnan(acc[0]) or not (math.isfinite(acc[0]) and math.isfinite(acc[1])):
            continue
        Q[var - dof, 0], Q[var - dof, 1] = acc[0], acc[1]
        if ints[o] == 0:
            V[rq, 0], V[rq, 1] = acc[0], acc[1]
        else:
            # cos and sin of the whole angle interval, not intersected with the
            # closed form: the centred form takes gradients on segments of it
            cq, sq = ia.cos(acc), ia.sin(acc)
            V[rc, 0], V[rc, 1] = cq[0], cq[1]
            V[rs, 0], V[rs, 1] = sq[0], sq[1]
    return verdict


@jit
def centred_form(bk, k, grad, V, M, B, plo, phi):
    """Natural enclosure of polynomial ``k`` intersected with its centred form.

    ``P(m) + sum_j dP/dv_j(box) (v_j - m_j)`` over the mechanism variables:
    ``M`` holds the enclosures at the midpoint, ``B`` (nvar x 2) the box of
    each mechanism variable (a thin row is skipped), ``grad`` the first of
    the gradient rows. The rejected alternative, natural evaluation alone,
    fails on most boxes of the 3-RPR: its terms cancel by many orders of
    magnitude, and the cos/sin rows of an angle are treated as independent.
    """
    # one preparation (the power table, if interpreted) of the box for the value
    # and every gradient row, one of the midpoint (a table per row cost more
    # than the rows themselves)
    _prepare(bk, V, plo, phi)
    nat = _value(bk, k, V, plo, phi)
    if nat[0] > 0.0 or nat[1] < 0.0:
        return nat
    mlo, mhi = _mid_tables(bk, plo, phi, V.shape[0])
    _prepare(bk, M, mlo, mhi)
    mv = _value(bk, k, M, mlo, mhi)
    for j in range(B.shape[0]):
        if B[j, 0] == B[j, 1]:
            continue
        mid = 0.5 * (B[j, 0] + B[j, 1])
        dj = ia.sub((B[j, 0], B[j, 1]), (mid, mid))
        g = _value(bk, grad + j, V, plo, phi)
        mv = ia.add(mv, ia.mul(g, dj))
    return ia.intersect(nat, mv)


@jit
def _pose_from_piece(bk, ints, roles, owner, r, V, plo, phi):
    """Enclose the eliminated pose variables on a piece: ``num / D``. False if D may vanish."""
    o = H_RED + r * R_STRIDE
    D = bank_value(bk, ints[o + 3], V, plo, phi)
    if not (D[0] > 0.0 or D[1] < 0.0):
        return False
    for j in range(2):
        k = ints[o + 4 + j]
        if k >= 0:
            q = ia.div(bank_value(bk, k, V, plo, phi), D)
            row = role_row(roles, owner, j, ROLE_LENGTH)
            V[row, 0], V[row, 1] = q[0], q[1]
    return True


@jit
def _piece_ok(bk, ints, roles, owner, r, V, plo, phi, check_modes, M, B, centred, W):
    """One piece of the fibre test: 1 proved (no root, or one simple root with
    det A and the leg signs proved non-zero), 0 split it, 2 split it or ask the
    equations (:func:`no_singular_solution`): D may vanish on it. ``W`` (as
    ``V``) is scratch: the pose on the piece."""
    # Rejected (measured on the RPR-2PRR's depth-7 joint boxes that reach the test):
    # piece forms (G and dG grouped by the reduced variable's monomials, their
    # coefficients enclosed once per box, tried before the centred form) and a
    # critical-point test where dG straddles 0 (one interval Newton step on dG
    # where d2G excludes 0, then G on the Newton interval). They proved boxes in
    # fewer pieces (18,408 boxes within 16 pieces, against 8,616) but cost more per
    # piece: 37.2 us per box against 33.3 us for this test alone.
    o = H_RED + r * R_STRIDE
    gstart = ints[o + 8] + ints[o + 9] + 1
    nvar = B.shape[0]
    g = centred_form(bk, ints[o + 1], gstart, V, M, B, plo, phi) if centred else \
        bank_value(bk, ints[o + 1], V, plo, phi)
    if g[0] > 0.0 or g[1] < 0.0:
        return 1
    dg = centred_form(bk, ints[o + 2], gstart + nvar, V, M, B, plo, phi) if centred else \
        bank_value(bk, ints[o + 2], V, plo, phi)
    if not (dg[0] > 0.0 or dg[1] < 0.0):
        D = bank_value(bk, ints[o + 3], V, plo, phi)
        if ints[H_DOF] == 3 and not (D[0] > 0.0 or D[1] < 0.0) and not check_modes:
            # near a zero of D, G may have a double root that is no solution (the
            # square factor of the 3-RPR's discriminant): ask the equations
            return 2
        return 0
    # a simple root may lie here. For a definite reduction det A is non-zero at
    # it: with L the linear equations and E the remaining one, row operations
    # with constant coefficients and a Schur complement give
    # G' = D^2 dE/dvar = +-D det A at a root, and a root with D = 0 is double
    # (G = Nx^2 + Ny^2 there). So det A keeps its sign along the root over the box.
    if ints[o + 6] == 1 and not check_modes:
        return 1
    W[:, :] = V
    if not _pose_from_piece(bk, ints, roles, owner, r, W, plo, phi):
        return 0
    da = bank_value(bk, ints[H_DETA], W, plo, phi)
    if not (da[0] > 0.0 or da[1] < 0.0):
        return 0
    if check_modes and not _legs_proved(bk, ints, W, plo, phi):
        return 0
    return 1


@jit
def _all_nonzero(bk, first, count, V, M, B, plo, phi):
    """Do ``count`` bank polynomials from ``first`` (each followed by its gradient
    rows) all exclude 0 in the centred form? False when there are none."""
    if count == 0:
        return False
    nvar = B.shape[0]
    for k in range(count):
        f = first + k * (1 + nvar)
        e = centred_form(bk, f, f + 1, V, M, B, plo, phi)
        if not (e[0] > 0.0 or e[1] < 0.0):
            return False
    return True


@jit
def det_a_over_pose(bk, ints, roles, owner, lo, hi, branches, V, plo, phi, X, B, fw):
    """Reach and det A over the pose box ``X`` (dof x 2) in a working mode.

    Fills the pose and joint rows of ``V`` (the joints from :func:`ik_box`) and
    ``B`` (the box of every mechanism variable). Returns ``(reach, da, finite,
    M)``: the :func:`ik_box` verdict, the enclosure of det A (centred when the
    joints' intervals are finite, natural otherwise; NaN when not reached),
    whether they are, and the midpoint enclosures ``M`` of the centred form
    (an array of the scratch ``fw``, :func:`fibre_work`).
    """
    dof = ints[H_DOF]
    Q, M = fw[7], fw[8]
    for j in range(dof):
        set_variable(V, roles, owner, j, X[j, 0], X[j, 1])
    B[:, :] = 0.0
    for j in range(dof):
        B[j, 0], B[j, 1] = X[j, 0], X[j, 1]
    M[:, :] = V
    reach = ik_box(bk, ints, roles, owner, lo, hi, branches, V, plo, phi, X, Q, fw[6])
    if reach != 1:
        return reach, (math.nan, math.nan), False, M
    # the joints' box from the inverse kinematics: the centred form needs finite
    # intervals of every joint variable
    finite = True
    for j in range(dof):
        B[dof + j, 0], B[dof + j, 1] = Q[j, 0], Q[j, 1]
        if not (math.isfinite(Q[j, 0]) and math.isfinite(Q[j, 1])):
            finite = False
    M[:, :] = V
    if finite:
        for j in range(2 * dof):
            mid = 0.5 * (B[j, 0] + B[j, 1])
            set_variable(M, roles, owner, j, mid, mid)
        da = centred_form(bk, ints[H_DETA], ints[H_DETA] + 1, V, M, B, plo, phi)
    else:
        da = bank_value(bk, ints[H_DETA], V, plo, phi)
    return reach, da, finite, M


@jit
def sc_test(bk, ints, V, M, B, plo, phi):
    """Does every characteristic surface exclude 0 over the pose box?

    With det A proved non-zero on the box, this proves the DKP count and the
    counts per det A sign constant on it: the discriminant composed with the
    IK is S_P^2 S_C up to factors without real zeros (the derivation divides
    them out), so it does not vanish (the RPR-2PRR's fact 3, here derived for
    the mechanism at hand).
    """
    return _all_nonzero(bk, ints[H_SC], ints[H_NSC], V, M, B, plo, phi)


@jit
def disc_test(bk, ints, V, M, B, plo, phi):
    """Does every factor of the DKP discriminant exclude 0 over the joint box?

    Valid where the reductions are ``definite`` (checked by the caller at
    packing): off the discriminant the real roots of G are simple, a root with
    D = 0 of a definite reduction is a double root, so every root is a
    solution and det A does not vanish at it (a singular solution is a double
    root of G where D is non-zero): dkp, dkp_pos and dkp_neg are constant.
    """
    return _all_nonzero(bk, ints[H_DISC], ints[H_NDISC], V, M, B, plo, phi)


#: a piece of phi that the reduced polynomial leaves undecided is handed to
#: the equations (:func:`no_singular_solution`) when this narrow (a fraction
#: of the circle)
FULL_SYSTEM_WIDTH = 2.0 ** -9
#: cells of the quick test's hand-overs (``full = 0``): pieces where D may vanish
FULL_SYSTEM_QUICK = 3000
#: cells of the (x, y, phi) subdivision of one such piece. Measured on the
#: 3-RPR's joint slice rho1 = 17 (two simple roots 0.003 rad apart next to the
#: angle where the elimination degenerates, joint boxes of the depth-10 map),
#: pieces of 0.003-0.01 rad take 1,300-1,900 cells (about 1.5 us a cell); a box
#: that holds a true singular solution (a real double root) spends it all
FULL_SYSTEM_BUDGET = 3000


@jit
def no_singular_solution(bk, ints, roles, owner, lo, hi, V, r, p0, p1, plo, phi, W, stack,
                         budget):
    """Prove that the equations have no singular solution (det A = 0) with the
    pose in the (x, y) domain, reduction ``r``'s angle in ``[p0, p1]`` and the
    joints of ``V``.

    Subdivides (x, y, phi): a cell is done when one equation F_i excludes 0 on
    it (no solution) or det A does (no singular one). This decides the pieces the
    reduced polynomial cannot: where D vanishes, G has double roots that are
    not solutions, and where D is small two simple roots of G lie closer than
    a joint box moves them (G' = +-D det A at a root), while the mechanism's
    count changes only at a singular solution (its solutions move
    continuously otherwise, and stay in the bounded pose domain). A cell is
    split along its widest side, phi's width counted as an arc of radius
    ``(hi[0] - lo[0]) / 20`` (at least 1): the rejected alternative, (x, y)
    alone with phi kept whole, failed on pieces of 0.01 rad of the 3-RPR
    (each F_i's zero set thickened by the piece, det A vanishing inside).
    Where D excludes 0 on a cell's phi, the cell's (x, y) is first cut to
    the enclosure of ``num / D`` (Cramer's rule on the linear equations,
    which every solution satisfies): an empty cut is a cell without solution.
    The linear equations are tried before the mechanism's own: a cell off
    either thick line is done at once.
    ``W`` (as ``V``) and ``stack`` (at least 2 x 6: its depth bounds the
    search) are scratch; ``budget`` bounds the cells.
    """
    o = H_RED + r * R_STRIDE
    var = ints[o]
    W[:, :] = V
    stack[0, 0], stack[0, 1], stack[0, 2], stack[0, 3] = lo[0], hi[0], lo[1], hi[1]
    stack[0, 4], stack[0, 5] = p0, p1
    # an interpreted bank's power table once a cell and only to the degree of
    # these polynomials (the equations and det A): bank_value would build it
    # to the bank's degree (24 for the 3-RPR) for each of them
    dloc = 0
    for k in range(ints[H_DOF] + 6):
        if k < ints[H_DOF]:
            kk = ints[H_F] + k
        elif k == ints[H_DOF]:
            kk = ints[H_DETA]
        elif k < ints[H_DOF] + 4:
            kk = ints[o + 3 + k - ints[H_DOF] - 1]    # D, num_x, num_y
        else:
            kk = ints[o + 11 + k - ints[H_DOF] - 4]   # the linear equations
        if kk < 0:
            continue
        for t in range(bk[3][kk], bk[3][kk + 1]):
            for j in range(bk[0].shape[1]):
                dloc = max(dloc, bk[0][t, j])
    n = 1
    used = 0
    rx = role_row(roles, owner, 0, ROLE_LENGTH)
    ry = role_row(roles, owner, 1, ROLE_LENGTH)
    # no cell narrower than a sixteenth of the joint box's widest side: the
    # equations' zero sets are that thick over the joints, so a finer cell
    # decides nothing a coarser one did not (it only spent the budget of a
    # box that holds a singular solution)
    wq = 0.0
    for j in range(ints[H_DOF], 2 * ints[H_DOF]):
        rr = role_row(roles, owner, j, ROLE_LENGTH)
        if rr >= 0:
            wq = max(wq, V[rr, 1] - V[rr, 0])
    wmin = max((hi[0] - lo[0]) * 2.0 ** -20, wq / 16.0)
    scale = max(1.0, (hi[0] - lo[0]) / 20.0)
    while n > 0:
        n -= 1
        x0, x1, y0, y1 = stack[n, 0], stack[n, 1], stack[n, 2], stack[n, 3]
        a0, a1 = stack[n, 4], stack[n, 5]
        used += 1
        if used > budget:
            return False
        W[rx, 0], W[rx, 1] = x0, x1
        W[ry, 0], W[ry, 1] = y0, y1
        set_variable(W, roles, owner, var, a0, a1)
        if bk[8] == 0:
            ia.power_table(W[:, 0], W[:, 1], dloc, plo, phi)
        D = _value(bk, ints[o + 3], W, plo, phi)
        if D[0] > 0.0 or D[1] < 0.0:
            for j in range(2):
                if ints[o + 4 + j] < 0:
                    continue
                e = ia.div(_value(bk, ints[o + 4 + j], W, plo, phi), D)
                rr = rx if j == 0 else ry
                W[rr, 0], W[rr, 1] = max(W[rr, 0], e[0]), min(W[rr, 1], e[1])
            if W[rx, 0] > W[rx, 1] or W[ry, 0] > W[ry, 1]:
                continue
            if W[rx, 0] > x0 or W[rx, 1] < x1 or W[ry, 0] > y0 or W[ry, 1] < y1:
                x0, x1, y0, y1 = W[rx, 0], W[rx, 1], W[ry, 0], W[ry, 1]
                stack[n, 0], stack[n, 1], stack[n, 2], stack[n, 3] = x0, x1, y0, y1
                if bk[8] == 0:
                    ia.power_table(W[:, 0], W[:, 1], dloc, plo, phi)
        done = False
        # the linear equations first: their enclosure over a cell is tight
        # (no repeated variable), a cell off either thick line has no solution
        for i in range(ints[H_DOF] + 2):
            kk = ints[o + 11 + i] if i < 2 else ints[H_F] + i - 2
            if kk < 0:
                continue
            f = _value(bk, kk, W, plo, phi)
            if f[0] > 0.0 or f[1] < 0.0:
                done = True
                break
        if not done:
            da = _value(bk, ints[H_DETA], W, plo, phi)
            done = da[0] > 0.0 or da[1] < 0.0
        if done:
            continue
        wx, wy, wa = x1 - x0, y1 - y0, (a1 - a0) * scale
        if max(wx, wy) < wmin or n + 2 > stack.shape[0]:
            return False
        if wa >= wx and wa >= wy:
            m = 0.5 * (a0 + a1)
            stack[n, 4], stack[n, 5] = a0, m
            stack[n + 1, :4] = stack[n, :4]
            stack[n + 1, 4], stack[n + 1, 5] = m, a1
        elif wx >= wy:
            m = 0.5 * (x0 + x1)
            stack[n, 1] = m
            stack[n + 1, :] = stack[n, :]
            stack[n + 1, 0], stack[n + 1, 1] = m, x1
        else:
            m = 0.5 * (y0 + y1)
            stack[n, 3] = m
            stack[n + 1, :] = stack[n, :]
            stack[n + 1, 2], stack[n + 1, 3] = m, y1
        n += 2
    return True


@jit
def fibre_test(bk, ints, roles, owner, lo, hi, V, plo, phi, check_modes, budget, B, full):
    """Is the DKP count (per det A sign, and per mode) constant over the joint box in V?

    Tries each admissible reduction: one whose degeneracy factor D is
    joint-free (pieces handle it) or proved non-zero over the box. ``B``
    (nvar x 2) is the box of every mechanism variable when the joints are
    known as a box (the centred form is then used), or has a NaN first row
    when the joints come from the inverse kinematics (natural form only).
    ``full``: the cells each hand-over to the equations may take
    (:func:`no_singular_solution`); 0 for the quick test, which hands over only
    the pieces where D may vanish (with :data:`FULL_SYSTEM_QUICK` cells) and
    refuses the others at once.
    """
    return fibre_test_in(bk, ints, roles, owner, lo, hi, V, plo, phi, check_modes, budget, B,
                         fibre_work(V, B), full)


@jit
def fibre_work(V, B):
    """Scratch of the box tests of this module for boxes of ``V``'s and ``B``'s
    shapes, built once per block of boxes (no allocation per box):

    0-3. :func:`fibre_test_in`'s box (as ``B``), midpoint and piece (as ``V``)
         and its stack of pieces;
    4-5. the pose on a piece (as ``V``; :func:`_piece_ok`, then
         :func:`no_singular_solution`) and the latter's stack of (x, y, phi)
         cells;
    6-8. :func:`det_a_over_pose`'s: the pose box's centre (:func:`ik_box`), the
         joints' box (dof x 2) and the midpoint enclosures it returns;
    9-14. :func:`tan_half_test`'s coefficient rows (two charts), directions,
          pieces left to the trivariate test and pieces that may hold a root;
          the box and centre of :func:`_det_a_nonzero`.
    """
    return (np.empty_like(B), np.empty_like(V), np.empty_like(V),
            np.empty((64 + FIBRE_PIECES, 2)), np.empty_like(V), np.empty((64, 6)),
            np.empty_like(V), np.empty((B.shape[0] // 2, 2)), np.empty_like(V),
            np.zeros((2, 3 + 2 * B.shape[0], uv.MAX_COEFFS, 2)), np.empty((B.shape[0], 2)),
            np.empty((TAN_HALF_LEFTOVERS, 2)), np.empty((TAN_HALF_ROOTS, 2)),
            np.empty_like(B), np.empty_like(V))


@jit
def fibre_test_in(bk, ints, roles, owner, lo, hi, V, plo, phi, check_modes, budget, B, fw,
                  full):
    """:func:`fibre_test` with its scratch ``fw`` (:func:`fibre_work`) given,
    for a caller that tests many boxes (no allocation per box)."""
    for r in range(ints[H_NRED]):
        o = H_RED + r * R_STRIDE
        if ints[o + 7] == 1:
            D = bank_value(bk, ints[o + 3], V, plo, phi)
            if not (D[0] > 0.0 or D[1] < 0.0):
                continue
        if _fibre_one(bk, ints, roles, owner, lo, hi, V, plo, phi, check_modes, budget, r, B,
                      fw, full):
            return True
    return False


#: pieces of each chart (or of a length's domain) that tan_half_test starts from
TAN_HALF_PIECES = 8
#: pieces of t narrower than this and still undecided are handed to the
#: trivariate test near a zero of D (tan_half_test), at most this many
TAN_HALF_LEFTOVER = 2.0 ** -9
TAN_HALF_LEFTOVERS = 4
#: pieces that may hold a root, kept to prove det A there (indefinite reductions)
TAN_HALF_ROOTS = 32


@jit
def tan_half_test(bk, ints, roles, owner, lo, hi, r, V, M, B, plo, phi, budget, fw, full):
    """The fibre test in the reduced variable alone: no real double root of G.

    Reduction ``r``'s coefficients ``c_k`` (of ``t = tan(phi/2)``, or of the
    reduced length) are functions of the joints alone (``co_grad >= 0``,
    :func:`pack`). They are enclosed once for the box: at its centre ``M``
    (thin rows) with their gradients over the box ``V`` (the centred form in
    the joints, when ``B`` has finite rows), or over ``V`` (natural form,
    ``B[0, 0]`` NaN). Then :func:`certify.univariate.no_double_root` proves
    that no polynomial of the family has a double root: in the two charts
    ``|t| <= 1`` and ``|1/t| <= 1`` (the reversed coefficients; ``1/t = 0`` is
    phi = pi, where the degree drops) for an angle, which together cover the
    circle, or on the length's domain ``[lo, hi]`` with both ends proved no
    root. ``H(phi) = cos(phi/2)^n P(tan(phi/2)) = sin(phi/2)^n R(cot(phi/2))``
    differs from each chart's polynomial by a factor that does not vanish in
    it, so a simple root of the chart is a simple root of ``H``: the real
    roots on the circle are simple for every joint point of the box, and
    their number is constant on it (the box is connected). These are the
    roots the point labels count (:func:`octree.generic._solutions`, the
    root at infinity included). For a definite reduction a simple root is a
    solution with det A non-zero (:func:`_piece_ok`); otherwise each piece
    that may hold a root is turned into its range of the variable, where the
    pose (``num / D``, D proved non-zero) and det A must exclude 0, as in
    :func:`_piece_ok`; a piece where they do not is split by the trivariate
    pieces (:func:`_pieces`). ``budget`` bounds the pieces of t (a box that
    truly straddles a boundary fails after as many as the trivariate test
    allowed) and, apart, the trivariate pieces of the hand-overs. The working mode is not checked
    here: the caller (:func:`_fibre_one`) does not use this test where it is.

    Near a zero of the elimination's degeneracy factor D the reduced
    polynomial can have a double root that is no solution (the 3-RPR's
    square factor of its discriminant), or two close roots that no joint box
    of the map separates. The pieces of ``t`` that stay undecided down to
    :data:`TAN_HALF_LEFTOVER` are kept (at most :data:`TAN_HALF_LEFTOVERS`):
    each is turned into its range of the reduced variable and handed to the
    trivariate pieces and the equations (:func:`_pieces`) with the rest of
    ``budget``, also where D excludes 0 on it: the rejected alternative,
    refusing those at once as "most likely a true boundary", left a band of
    the 3-RPR's slice rho1 = 17 unproved at every depth (rho2 in
    [15.55, 15.87] at rho3 = 3, two roots 0.002-0.01 rad apart by phi =
    0.034, where D vanishes, with no label change). The proofs
    combine: every point of the circle lies in a piece where G has no root,
    one simple root, or no singular solution. ``fw``: :func:`fibre_work`.
    """
    o = H_RED + r * R_STRIDE
    cg = ints[o + 10]
    n = ints[o + 9]
    if cg < 0 or n < 1:
        return False
    co = ints[o + 8]
    var = ints[o]
    C, dq, stack, left = fw[9], fw[10], fw[3], fw[11]
    nvar = B.shape[0]
    centred = not math.isnan(B[0, 0])
    q = 0
    if centred:
        mlo, mhi = _mid_tables(bk, plo, phi, V.shape[0])
        _prepare(bk, M, mlo, mhi)
        for k in range(n + 1):
            e = _value(bk, co + k, M, mlo, mhi)
            C[0, 0, k, 0], C[0, 0, k, 1] = e[0], e[1]
        _prepare(bk, V, plo, phi)
        for j in range(nvar):
            if j == var or B[j, 0] == B[j, 1]:
                continue
            mid = 0.5 * (B[j, 0] + B[j, 1])
            d = ia.sub((B[j, 0], B[j, 1]), (mid, mid))
            dq[q, 0], dq[q, 1] = d[0], d[1]
            for k in range(n + 1):
                e = _value(bk, cg + k * nvar + j, V, plo, phi)
                C[0, 3 + 2 * q, k, 0], C[0, 3 + 2 * q, k, 1] = e[0], e[1]
            q += 1
    else:
        _prepare(bk, V, plo, phi)
        for k in range(n + 1):
            e = _value(bk, co + k, V, plo, phi)
            C[0, 0, k, 0], C[0, 0, k, 1] = e[0], e[1]
    uv.prepare(C[0], n, q)
    minw = 2.0 ** -24
    # root pieces are needed where a simple root must also be shown to carry
    # det A away from 0: an indefinite reduction
    roots = fw[12] if ints[o + 6] == 0 else fw[12][:0]
    nleft = 0
    nroot = 0
    used = 0
    if ints[H_DOF] == 3:
        for chart in range(2):
            if chart == 1:
                uv.reverse(C[0, 0], n, C[1, 0])
                for j in range(q):
                    uv.reverse(C[0, 3 + 2 * j], n, C[1, 3 + 2 * j])
                uv.prepare(C[1], n, q)
            u, k, nr = uv.no_double_root(C[chart], n, q, dq, -1.0, 1.0, TAN_HALF_PIECES,
                                         budget - used, minw, TAN_HALF_LEFTOVER,
                                         stack, left[nleft:], roots[nroot:])
            if u < 0:
                return False
            _chart_angles(left, nleft, nleft + k, chart)
            _chart_angles(roots, nroot, nroot + nr, chart)
            used += u
            nleft += k
            nroot += nr
    else:
        a, b = lo[var], hi[var]
        for e in (a, b):
            g = uv.centred_poly(C[0], n, q, dq, (e, e), False)
            if not (g[0] > 0.0 or g[1] < 0.0):
                return False
        used, nleft, nroot = uv.no_double_root(C[0], n, q, dq, a, b, TAN_HALF_PIECES,
                                               budget, minw * (b - a),
                                               TAN_HALF_LEFTOVER * (b - a), stack, left, roots)
        if used < 0:
            return False
    W = fw[2]
    for e in range(nroot):
        # the pose of the one root the piece may hold, and its det A;
        # where they are not proved on the whole piece, the trivariate pieces
        # split it (:func:`_pieces`, which prove the same of each part)
        W[:, :] = V
        set_variable(W, roles, owner, var, roots[e, 0], roots[e, 1])
        if _pose_from_piece(bk, ints, roles, owner, r, W, plo, phi) and \
                _det_a_nonzero(bk, ints, roles, owner, var, roots[e, 0], roots[e, 1], V, B, W,
                               plo, phi, fw[13], fw[14]):
            continue
        u = _pieces(bk, ints, roles, owner, lo, hi, r, V, plo, phi, False, centred, fw,
                    roots[e, 0], roots[e, 1], 2, hi[var] - lo[var], budget, full)
        if u < 0:
            return False
        budget -= u
    if nleft == 0:
        return True
    if full == 0:
        # the quick test: a leftover where D excludes 0 is refused at once
        W[:, :] = V
        for e in range(nleft):
            set_variable(W, roles, owner, var, left[e, 0], left[e, 1])
            D = bank_value(bk, ints[o + 3], W, plo, phi)
            if D[0] > 0.0 or D[1] < 0.0:
                return False
    for e in range(nleft):
        u = _pieces(bk, ints, roles, owner, lo, hi, r, V, plo, phi, False, centred, fw,
                    left[e, 0], left[e, 1], 2, hi[var] - lo[var], budget, full)
        if u < 0:
            return False
        budget -= u
    return True


@jit
def _det_a_nonzero(bk, ints, roles, owner, var, p0, p1, V, B, W, plo, phi, Bc, Mc):
    """Does det A exclude 0 over the piece's pose ``W`` (the reduced variable in
    ``[p0, p1]``, the others from ``num / D``) and the joints of ``V``?

    The natural enclosure, intersected with the centred form over the box of
    every variable (the pose rows' hulls, the piece, the joints' box ``B``)
    when the joints' box is known: the rejected alternative, the natural form
    alone, left most of a long-railed 3-PRR's joint slice undecided (the
    pose's enclosure repeats the joints).
    """
    nat = bank_value(bk, ints[H_DETA], W, plo, phi)
    if nat[0] > 0.0 or nat[1] < 0.0:
        return True
    if math.isnan(B[0, 0]):
        return False
    dof = ints[H_DOF]
    Bc[:, :] = B
    for j in range(dof):
        if j == var:
            Bc[j, 0], Bc[j, 1] = p0, p1
        else:
            rr = role_row(roles, owner, j, ROLE_LENGTH)
            if rr < 0:
                return False
            Bc[j, 0], Bc[j, 1] = W[rr, 0], W[rr, 1]
        if not (math.isfinite(Bc[j, 0]) and math.isfinite(Bc[j, 1])):
            return False
    Mc[:, :] = W
    for j in range(Bc.shape[0]):
        mid = 0.5 * (Bc[j, 0] + Bc[j, 1])
        set_variable(Mc, roles, owner, j, mid, mid)
    da = centred_form(bk, ints[H_DETA], ints[H_DETA] + 1, W, Mc, Bc, plo, phi)
    return da[0] > 0.0 or da[1] < 0.0


@jit
def _chart_angles(rows, start, stop, chart):
    """Turn rows ``start:stop`` of chart pieces into angle ranges, rounded
    outwards: phi = 2 atan(t) in the first chart (|t| <= 1), 2 atan2(1, u)
    (in [pi/2, 3 pi/2]) in the second (u = 1/t, |u| <= 1). A 3-DOF
    mechanism's only: a 2-DOF reduction's pieces are of the length itself."""
    for e in range(start, stop):
        if chart == 0:
            p0, p1 = 2.0 * math.atan(rows[e, 0]), 2.0 * math.atan(rows[e, 1])
        else:
            p0, p1 = 2.0 * math.atan2(1.0, rows[e, 1]), 2.0 * math.atan2(1.0, rows[e, 0])
        rows[e, 0] = p0 - 1e-15 * (1.0 + abs(p0))
        rows[e, 1] = p1 + 1e-15 * (1.0 + abs(p1))


@jit
def _legs_proved(bk, ints, W, plo, phi):
    """Do the two-branch legs' signs dF_i/dq_i exclude 0 over ``W``?"""
    base = H_RED + ints[H_NRED] * R_STRIDE
    for i in range(ints[H_NLEG]):
        lo_ = base + i * L_STRIDE
        if ints[lo_ + 6] == 2:
            s = bank_value(bk, ints[lo_ + 5], W, plo, phi)
            if not (s[0] > 0.0 or s[1] < 0.0):
                return False
    return True


@jit
def _fibre_one(bk, ints, roles, owner, lo, hi, V, plo, phi, check_modes, budget, r, B, fw,
               full):
    o = H_RED + r * R_STRIDE
    var = ints[o]
    centred = not math.isnan(B[0, 0])
    Bw, M, W = fw[0], fw[1], fw[2]
    Bw[:, :] = B
    M[:, :] = V
    if centred:
        for j in range(B.shape[0]):
            if j != var:
                mid = 0.5 * (B[j, 0] + B[j, 1])
                set_variable(M, roles, owner, j, mid, mid)
    a, b = lo[var], hi[var]
    # not where the working mode is checked (a workspace whose labels depend on
    # the mode): there the leg signs fail near the other assembly mode's serial
    # singularities, and the trivariate pieces, which split where they fail,
    # gave the five-bar's workspace the joins its aspects need (measured: with
    # this test its mode (+,+) kept more proved leaves but two regions apart)
    if ints[o + 10] >= 0 and not check_modes:
        return tan_half_test(bk, ints, roles, owner, lo, hi, r, V, M, B, plo, phi, budget, fw,
                             full)
    W[:, :] = V
    if ints[H_DOF] == 2:
        # a length: no root may reach the ends of its domain
        for e in (a, b):
            set_variable(W, roles, owner, var, e, e)
            g = bank_value(bk, ints[o + 1], W, plo, phi)
            if not (g[0] > 0.0 or g[1] < 0.0):
                return False
    return _pieces(bk, ints, roles, owner, lo, hi, r, V, plo, phi, check_modes, centred, fw,
                   a, b, FIBRE_PIECES, b - a, budget, full) >= 0


@jit
def _pieces(bk, ints, roles, owner, lo, hi, r, V, plo, phi, check_modes, centred, fw, a, b,
            npieces, span, budget, full):
    """The fibre test's pieces of the reduced variable over ``[a, b]``
    (:func:`_piece_ok`, then the equations near a zero of D): the pieces used,
    negative when it failed. ``span`` is the variable's whole range (the
    relative widths are of it); ``fw[0]`` and ``fw[1]`` hold the box and the
    centre of every variable but the reduced one (:func:`_fibre_one`)."""
    o = H_RED + r * R_STRIDE
    var = ints[o]
    Bw, M, W, stack = fw[0], fw[1], fw[2], fw[3]
    W[:, :] = V
    n = 0
    for k in range(npieces):
        stack[n, 0] = a + (b - a) * k / npieces
        stack[n, 1] = a + (b - a) * (k + 1) / npieces
        n += 1
    stack[npieces - 1, 1] = b
    used = 0
    while n > 0:
        n -= 1
        p0, p1 = stack[n, 0], stack[n, 1]
        used += 1
        if used > budget:
            return -used
        set_variable(W, roles, owner, var, p0, p1)
        if centred:
            Bw[var, 0], Bw[var, 1] = p0, p1
            pm = 0.5 * (p0 + p1)
            set_variable(M, roles, owner, var, pm, pm)
        verdict = _piece_ok(bk, ints, roles, owner, r, W, plo, phi, check_modes, M, Bw,
                            centred, fw[4])
        if verdict == 1:
            continue
        if p1 - p0 < FULL_SYSTEM_WIDTH * span and (verdict == 2 or full > 0) and \
                ints[H_DOF] == 3 and not check_modes:
            # the reduced polynomial cannot decide this piece: a zero of D
            # (verdict 2), or two simple roots closer than the joint box moves
            # them; the equations can (:func:`no_singular_solution`)
            if no_singular_solution(bk, ints, roles, owner, lo, hi, W, r, p0, p1, plo, phi,
                                    fw[4], fw[5], full if full > 0 else FULL_SYSTEM_QUICK):
                continue
            return -used
        if p1 - p0 < FIBRE_MIN_WIDTH * span or n + 2 > stack.shape[0]:
            return -used
        mid = 0.5 * (p0 + p1)
        stack[n, 0], stack[n, 1] = mid, p1
        stack[n + 1, 0], stack[n + 1, 1] = p0, mid
        n += 2
    return used


@jit
def joint_box_fibre(bk, ints, roles, owner, dlo, dhi, budget, blo, bhi, V, B, plo, phi, fw,
                    full):
    """The fibre test (:func:`fibre_test`) over the joint box ``[blo, bhi]``.

    ``bk, ints, roles, owner``: a mechanism's packed kernels (:func:`pack`,
    ``bk`` as :func:`certify.generic_maps._args` gives it); ``dlo, dhi`` the
    domains, the reduced angle's rounded outwards; ``budget`` the evaluations
    allowed; ``blo, bhi`` the joints in the mechanism's order;
    ``V`` (nv x 2), ``B`` (2 dof x 2), ``plo, phi`` (nv x dmax + 1), ``fw``
    (:func:`fibre_work`) scratch.
    True when the DKP count, and its split by the sign of det A, is proved
    constant on the closed box (module notes, "The DKP count test"). This is
    the entry point for a prover that knows its joint box but not the
    mechanism's leaves: the RPR-2PRR's (:func:`certify.maps.jt_box_signs`),
    where the sign of its discriminant (eq. 11) is not decided.
    """
    ndof = ints[H_DOF]
    V[:, :] = 0.0
    B[:, :] = 0.0
    for j in range(ndof):
        set_variable(V, roles, owner, ndof + j, blo[j], bhi[j])
        B[ndof + j, 0], B[ndof + j, 1] = blo[j], bhi[j]
    return fibre_test_in(bk, ints, roles, owner, dlo, dhi, V, plo, phi, False, budget, B, fw,
                         full)

"""Fast maps of any mechanism given by its constraint equations.

The mechanism (:mod:`certify.mechanism`) is derived exactly
(:mod:`certify.derive`) and packed for the kernels (:func:`certify.fibre.pack`);
this module labels points from the derived polynomials, subdivides the joint
space or the workspace (one working mode at a time, or all at once when the
derivation proved the workspace the same in every mode) with the rigorous box
test of :mod:`certify.fibre`, and joins leaves into regions and aspects.

Labels
------
* workspace X (in a working mode): ``reachable``, ``sp_sign`` (sign of
  det A at X and its joints), ``dkp`` (real DKP solutions of the joint point),
  ``dkp_in_aspect`` (those with X's sign of det A and X's working mode),
  every one computed from the solutions, none assumed.
* joint q: ``dkp``, ``dkp_pos``, ``dkp_neg`` (solutions by det A sign) and
  ``mode`` (signs of the legs' factors of det B, when they depend on the
  joints alone; otherwise ``[]``).
"""
from __future__ import annotations

from functools import lru_cache

import math

import numpy as np
from numba import prange

from certify import fibre as fb
from certify.derive import characteristic_surfaces_trig, derive, discriminant_factors
from certify.errors import InputError
from certify.expressions import parse_value, split_slice
from certify.geometry import Geometry
from certify.jit import jit, pjit
from certify.mechanism import DEFAULT, Mechanism, load

from certify.labels import J_DKP, J_FULL, J_MODE, W_FULL, W_REACH, W_SP, decode, mode_bit

from .labels import box_at, add_distinct, corner
from .design import Design, n_mode_bits
from .maps import Map
from .roots import poly_roots, roots_work
from .spaces import JOINT, WORKSPACE, Region, make_region
from .subdivision import check_depth, subdivide

MAX_ROOTS = 16


# --- float point labels (pictures and centre labels, never proofs) -----------
@jit
def _pval(bk, k, v):
    e, c, offs = bk[0], bk[5], bk[3]
    s = 0.0
    for i in range(offs[k], offs[k + 1]):
        t = c[i]
        for j in range(e.shape[1]):
            if e[i, j] > 0:
                t *= v[j] ** e[i, j]
        s += t
    return s


@jit
def fill_point(v, roles, owner, var, value):
    for i in range(roles.shape[0]):
        if owner[i] == var:
            if roles[i] == fb.ROLE_LENGTH:
                v[i] = value
            elif roles[i] == fb.ROLE_COS:
                v[i] = math.cos(value)
            else:
                v[i] = math.sin(value)


@jit
def point_work(ints, nv):
    """Scratch of the point labels (:func:`_point_code`), built once per block of
    points: the variables' values at the point and at a solution (``nv``), the
    reduced polynomial's coefficients and roots with :func:`octree.roots.roots_work`,
    the real roots kept, and each solution's det A sign, leg signs and pose."""
    deg = 1
    for k in range(ints[fb.H_NRED]):
        deg = max(deg, ints[fb.H_RED + k * fb.R_STRIDE + 9])
    return (np.zeros(nv), np.zeros(nv), np.zeros(deg + 1), np.zeros(deg, dtype=np.complex128),
            roots_work(deg), np.zeros(MAX_ROOTS), np.zeros(MAX_ROOTS, dtype=np.int64),
            np.zeros((MAX_ROOTS, max(ints[fb.H_NLEG], 1)), dtype=np.int64),
            np.zeros((MAX_ROOTS, ints[fb.H_DOF])))


@jit
def value_of(v, roles, owner, var):
    """The value of mechanism variable ``var`` in the ring values ``v`` (an
    angle from its cos and sin rows)."""
    c = 0.0
    s = 0.0
    for i in range(roles.shape[0]):
        if owner[i] == var:
            if roles[i] == fb.ROLE_LENGTH:
                return v[i]
            if roles[i] == fb.ROLE_COS:
                c = v[i]
            else:
                s = v[i]
    return math.atan2(s, c)


@jit
def _in_mode(ints, legs, k, branches):
    """Are solution ``k``'s signs of the two-branch legs (``legs[k]``) those of
    the working mode ``branches``?"""
    base = fb.H_RED + ints[fb.H_NRED] * fb.R_STRIDE
    for i in range(ints[fb.H_NLEG]):
        if ints[base + i * fb.L_STRIDE + 6] == 2 and legs[k, i] != branches[i]:
            return False
    return True


@jit
def _solutions(bk, ints, roles, owner, lo, hi, v, pw):
    """DKP solutions of the joint point in ``v``: their count; det A sign, leg
    signs and pose of each in ``pw[6]``, ``pw[7]``, ``pw[8]`` (``pw``:
    :func:`point_work`)."""
    w, c, zs, rw, values, sign_out, legs_out = pw[1], pw[2], pw[3], pw[4], pw[5], pw[6], pw[7]
    poses = pw[8]
    dof = ints[fb.H_DOF]
    nred = ints[fb.H_NRED]
    # the reduction with the largest |D| here (joint-free D: the first)
    r = 0
    best = -1.0
    for k in range(nred):
        o = fb.H_RED + k * fb.R_STRIDE
        if ints[o + 7] == 1:
            dv = abs(_pval(bk, ints[o + 3], v))
            if dv > best:
                best, r = dv, k
    o = fb.H_RED + r * fb.R_STRIDE
    var, co, deg = ints[o], ints[o + 8], ints[o + 9]
    for k in range(deg + 1):
        c[k] = _pval(bk, co + k, v)
    scale = 0.0
    for k in range(deg + 1):
        scale = max(scale, abs(c[k]))
    top = deg
    while top > 0 and abs(c[top]) <= 1e-14 * scale:
        top -= 1
    n = 0
    if top > 0:
        for i in range(poly_roots(c, top, zs, rw)):
            z = zs[i]
            if abs(z.imag) <= 1e-7 * (1.0 + abs(z.real)):
                val = 2.0 * math.atan(z.real) if dof == 3 else z.real
                if n < MAX_ROOTS:
                    values[n] = val
                    n += 1
    if dof == 3 and top < deg and n < MAX_ROOTS:
        values[n] = math.pi   # the degree dropped: a root at t = infinity
        n += 1
    w[:] = v
    count = 0
    nleg = ints[fb.H_NLEG]
    base = fb.H_RED + nred * fb.R_STRIDE
    for k in range(n):
        val = values[k]
        if dof == 2 and not (lo[var] <= val <= hi[var]):
            continue
        fill_point(w, roles, owner, var, val)
        D = _pval(bk, ints[o + 3], w)
        if D == 0.0:
            continue
        for j in range(2):
            kk = ints[o + 4 + j]
            if kk >= 0:
                fill_point(w, roles, owner, j, _pval(bk, kk, w) / D)
        if dof == 3 and not (lo[0] <= w[_row0(roles, owner, 0)] <= hi[0]
                             and lo[1] <= w[_row0(roles, owner, 1)] <= hi[1]):
            continue
        for j in range(dof):
            poses[count, j] = val if j == var else value_of(w, roles, owner, j)
        da = _pval(bk, ints[fb.H_DETA], w)
        sign_out[count] = 1 if da > 0 else -1
        for i in range(nleg):
            s = _pval(bk, ints[base + i * fb.L_STRIDE + 5], w)
            legs_out[count, i] = 1 if s > 0 else -1
        count += 1
    return count


@jit
def _row0(roles, owner, var):
    for i in range(roles.shape[0]):
        if owner[i] == var:
            return i
    return -1


@jit
def _joint_code(bk, ints, roles, owner, lo, hi, msign, q, ndof, pw):
    v = pw[0]
    v[:] = 0.0
    for j in range(ndof):
        fill_point(v, roles, owner, ndof + j, q[j])
    n = _solutions(bk, ints, roles, owner, lo, hi, v, pw)
    signs = pw[6]
    pos = 0
    for k in range(n):
        if signs[k] > 0:
            pos += 1
    # the bit layout of certify.labels (3 bits a count: a planar mechanism has
    # at most 6 assembly modes); mode bits 0, 1 and 11
    code = (min(n, 7) << 2) | (min(pos, 7) << 5) | (min(n - pos, 7) << 8)
    if ints[fb.H_JMODES] == 1:
        base = fb.H_RED + ints[fb.H_NRED] * fb.R_STRIDE
        for i in range(ints[fb.H_NLEG]):
            o = base + i * fb.L_STRIDE
            if ints[o + 6] == 2:
                s = _pval(bk, ints[o + 5], v) * msign[i]
                if s > 0:
                    k = ints[o + 7]
                    code |= 1 << mode_bit(k)
    return code


@jit
def ik_point(bk, ints, roles, owner, lo, hi, branches, v):
    """Joints of the working mode at the pose in ``v`` (filled in place); False if unreachable."""
    base = fb.H_RED + ints[fb.H_NRED] * fb.R_STRIDE
    for i in range(ints[fb.H_NLEG]):
        o = base + i * fb.L_STRIDE
        kind, var = ints[o], ints[o + 1]
        a = _pval(bk, ints[o + 2], v)
        b = _pval(bk, ints[o + 3], v)
        c = _pval(bk, ints[o + 4], v)
        beta = float(branches[i])
        if kind == 0:
            if a == 0.0:
                q = -c / b
            else:
                disc = b * b - 4.0 * a * c
                if disc < 0.0:
                    return False
                q = (-b + beta * math.sqrt(disc)) / (2.0 * a)
            if not (lo[var] <= q <= hi[var]):
                return False
            v[_row0(roles, owner, var)] = q
        else:
            Rr = -c
            N = a * a + b * b
            w2 = N - Rr * Rr
            if w2 < 0.0 or N == 0.0:
                return False
            w = math.sqrt(w2)
            cq = (a * Rr + beta * b * w) / N
            sq = (b * Rr - beta * a * w) / N
            for j in range(roles.shape[0]):
                if owner[j] == var:
                    v[j] = cq if roles[j] == fb.ROLE_COS else sq
    return True


@jit
def _ws_code(bk, ints, roles, owner, lo, hi, branches, X, ndof, pw):
    v = pw[0]
    v[:] = 0.0
    for j in range(ndof):
        fill_point(v, roles, owner, j, X[j])
    if not ik_point(bk, ints, roles, owner, lo, hi, branches, v):
        return 0
    da = _pval(bk, ints[fb.H_DETA], v)
    sp = 1 if da > 0 else -1
    n = _solutions(bk, ints, roles, owner, lo, hi, v, pw)
    signs, legs = pw[6], pw[7]
    inside = 0
    for k in range(n):
        if signs[k] == sp and _in_mode(ints, legs, k, branches):
            inside += 1
    return 1 | ((1 if sp > 0 else 0) << 1) | (min(n, 7) << 2) | (min(inside, 7) << 5)


@jit
def _point_code(space, bk, ints, roles, owner, lo, hi, branches, msign, p, ndof, pw):
    """Label code of the point ``p`` (``pw``: :func:`point_work`)."""
    if space == WORKSPACE:
        return _ws_code(bk, ints, roles, owner, lo, hi, branches, p, ndof, pw)
    return _joint_code(bk, ints, roles, owner, lo, hi, msign, p, ndof, pw)


# --- box classification --------------------------------------------------------
@jit
def _box_bits(space, bk, ints, roles, owner, lo, hi, branches, blo, bhi, ndof, V, plo, phi,
              B, X, M, fw, pw, q, long):
    """The proven bits of one box; ``X`` (ndof x 2), ``M`` (as ``V``), ``fw``
    (:func:`certify.fibre.fibre_work`), ``pw`` (:func:`point_work`) and ``q``
    (ndof) scratch. A joint box the quick fibre test leaves open gets the long
    one (its hand-overs to the equations, ``long`` cells: :func:`long_budget`)
    where a grid of its points has one DKP count (:func:`_counts_agree`)."""
    if space == WORKSPACE:
        for j in range(ndof):
            X[j, 0], X[j, 1] = blo[j], bhi[j]
        reach, da, finite, M = fb.det_a_over_pose(bk, ints, roles, owner, lo, hi, branches,
                                                  V, plo, phi, X, B, fw)
        if reach == -1:
            return W_FULL
        if reach == 0:
            return 0
        if not (da[0] > 0.0 or da[1] < 0.0):
            return W_REACH
        if finite and fb.sc_test(bk, ints, V, M, B, plo, phi):
            return W_FULL
        if not finite:
            B[0, 0] = math.nan   # natural form only
        budget = fb.FIBRE_FALLBACK_BUDGET if ints[fb.H_NSC] > 0 else fb.FIBRE_BUDGET
        if fb.fibre_test_in(bk, ints, roles, owner, lo, hi, V, plo, phi,
                            ints[fb.H_JMODES] == 0, budget, B, fw, 0):
            return W_FULL
        return W_REACH | W_SP
    for j in range(ndof):
        fb.set_variable(V, roles, owner, ndof + j, blo[j], bhi[j])
    B[:, :] = 0.0
    for j in range(ndof):
        B[ndof + j, 0], B[ndof + j, 1] = blo[j], bhi[j]
    bits = J_MODE
    M[:, :] = V
    for j in range(ndof):
        mid = 0.5 * (blo[j] + bhi[j])
        fb.set_variable(M, roles, owner, ndof + j, mid, mid)
    if not _modes_ok(bk, ints, V, plo, phi):
        bits = 0
    # the fibre test alone: the discriminant factors (fb.disc_test), tried
    # before the t-test on the 3-RPR's slice, saved 1.4 % of the level-7
    # boxes at 8 % more time a box (measured there only); the certifier still
    # tries them first
    if fb.fibre_test_in(bk, ints, roles, owner, lo, hi, V, plo, phi, False, fb.FIBRE_BUDGET, B,
                        fw, 0):
        bits |= J_DKP
    elif long > 0 and _counts_agree(bk, ints, roles, owner, lo, hi, blo, bhi, ndof, pw, q) \
            and fb.fibre_test_in(bk, ints, roles, owner, lo, hi, V, plo, phi, False,
                                 fb.FIBRE_BUDGET, B, fw, long):
        bits |= J_DKP
    return bits


@jit
def _counts_agree(bk, ints, roles, owner, lo, hi, blo, bhi, ndof, pw, q):
    """Do the points of a 3 x 3 (x 3) grid over the box (corners, edge and face
    midpoints, centre) have one DKP count (float point labels)?

    Decides only whether the fibre test gets its long hand-overs to the
    equations (``full`` of :func:`certify.fibre.fibre_test`), never a proof:
    a box where the quick test failed and these counts differ holds a true
    boundary, where the long test would spend its whole budget. The corners
    alone let through the boxes that a thin lobe crosses twice (measured on
    the 3-RPR's slice rho1 = 17: 1,079 long tests failed at depth 10, 6.7 ms
    each, most of them on the thin lobes by (5, 5)).
    """
    v = pw[0]
    first = -1
    for p_ in range(3 ** ndof):
        code = p_
        dup = False
        for j in range(ndof):
            k = code % 3
            code //= 3
            if k > 0 and blo[j] == bhi[j]:
                dup = True
            q[j] = blo[j] + 0.5 * k * (bhi[j] - blo[j])
        if dup:
            continue
        v[:] = 0.0
        for j in range(ndof):
            fill_point(v, roles, owner, ndof + j, q[j])
        n = _solutions(bk, ints, roles, owner, lo, hi, v, pw)
        if first < 0:
            first = n
        elif n != first:
            return False
    return True


@jit
def _modes_ok(bk, ints, V, plo, phi):
    """Is the working mode (signs of the legs' factors of det B) proved on the joint box?"""
    if ints[fb.H_JMODES] == 1:
        base = fb.H_RED + ints[fb.H_NRED] * fb.R_STRIDE
        for i in range(ints[fb.H_NLEG]):
            o = base + i * fb.L_STRIDE
            if ints[o + 6] == 2:
                s = fb.bank_value(bk, ints[o + 5], V, plo, phi)
                if not (s[0] > 0.0 or s[1] < 0.0):
                    return False
    return True


@pjit
def _classify(coords, level, rlo, rhi, axes, fixed, space, bk, ints, roles, owner, lo, hi,
              branches, ndof, long, proven):
    n = coords.shape[0]
    nv = roles.shape[0]
    for blk in prange((n + 255) // 256):
        blo = np.empty(3)
        bhi = np.empty(3)
        c = np.empty(3)
        V = np.zeros((nv, 2))
        plo, phi = fb.power_tables(nv, bk[4])
        B = np.zeros((2 * ndof, 2))
        X = np.empty((ndof, 2))
        M = np.empty((nv, 2))
        fw = fb.fibre_work(V, B)
        pw = point_work(ints, nv)
        q = np.empty(ndof)
        for i in range(blk * 256, min(n, (blk + 1) * 256)):
            box_at(coords, i, level, rlo, rhi, axes, fixed, blo, bhi, c)
            proven[i] = _box_bits(space, bk, ints, roles, owner, lo, hi, branches, blo, bhi,
                                  ndof, V, plo, phi, B, X, M, fw, pw, q, long)


@pjit
def _codes(coords, level, rlo, rhi, axes, fixed, space, bk, ints, roles, owner, lo, hi,
           branches, msign, ndof, corners, out):
    """Centre label of each box (``corners``: also its 2^n corners, distinct, -1 padded)."""
    nax = axes.shape[0]
    nb = coords.shape[0]
    for blk in prange((nb + 255) // 256):
        blo = np.empty(3)
        bhi = np.empty(3)
        c = np.empty(3)
        p = np.empty(3)
        pw = point_work(ints, roles.shape[0])
        for i in range(blk * 256, min(nb, (blk + 1) * 256)):
            box_at(coords, i, level, rlo, rhi, axes, fixed, blo, bhi, c)
            out[i, :] = -1
            out[i, 0] = _point_code(space, bk, ints, roles, owner, lo, hi, branches, msign, c,
                                    ndof, pw)
            if not corners:
                continue
            m = 1
            for k in range(2 ** nax):
                corner(c, blo, bhi, axes, k, p)
                m = add_distinct(out[i], m, _point_code(space, bk, ints, roles, owner, lo, hi,
                                                        branches, msign, p, ndof, pw))


#: cells of the long fibre test on a box above a map's last level
LONG_ABOVE_LAST = 300


def long_budget(level: int, depth: int | None) -> int:
    """Cells of the long fibre test (``full`` of :func:`certify.fibre.fibre_test`)
    on a box at ``level`` of a map whose last level is ``depth``.

    A box above the last level that the test leaves open is split, and its
    children are tested again at half its width, where the test succeeds more
    often and costs less; a box of the last level left open stays an unproved
    leaf. So the whole budget (:data:`certify.fibre.FULL_SYSTEM_BUDGET`) goes
    to the last level (and to every box when ``depth`` is None: refinements
    and joins), and :data:`LONG_ABOVE_LAST` to the boxes above it. On the
    3-RPR's joint slice rho1 = 17 the map takes 8-12 % less time with 12-15 %
    more leaves and the same unproved leaves at the last level
    (``benchmarks/bench_long_budget.py``). Most of what is left is the last
    level's boxes whose count is constant but which the long test cannot
    prove, each spending the whole budget: at depth 10, 1,842 boxes whose
    17 x 17 grid of float counts has one count, most of them within 5 of the
    edges rho2 = 0 and rho3 = 0 of that slice.
    """
    if depth is None or level >= depth:
        return fb.FULL_SYSTEM_BUDGET
    return LONG_ABOVE_LAST


#: the kernels every fast map of a mechanism calls (the CLI says it compiles them
#: when their cache is cold: :func:`octree.subdivision.announce_compile`)
MAP_KERNELS = (_classify, _codes)


@pjit
def dkp_points(Q, bk, ints, roles, owner, lo, hi, branches, ndof, count, poses, signs,
               inmode):
    """The real DKP solutions of each joint point of ``Q`` (N, ndof), as the
    labels count them (:func:`_solutions`): ``count`` (N,), ``poses`` (N, K,
    >= ndof), det A ``signs`` (N, K) and ``inmode`` (N, K): the legs' signs are
    those of the working mode ``branches``; entries past the count untouched."""
    n = Q.shape[0]
    for blk in prange((n + 255) // 256):
        pw = point_work(ints, roles.shape[0])
        for i in range(blk * 256, min(n, (blk + 1) * 256)):
            v = pw[0]
            v[:] = 0.0
            for j in range(ndof):
                fill_point(v, roles, owner, ndof + j, Q[i, j])
            k = _solutions(bk, ints, roles, owner, lo, hi, v, pw)
            count[i] = k
            for s in range(k):
                for j in range(ndof):
                    poses[i, s, j] = pw[8][s, j]
                signs[i, s] = pw[6][s]
                inmode[i, s] = _in_mode(ints, pw[7], s, branches)


@pjit
def _codes_at(P, space, bk, ints, roles, owner, lo, hi, branches, msign, ndof, out):
    """Label code of each point of ``P`` (N, ndof): the centre label :func:`_codes`
    gives a zero-width box at the point (the same floats: ``p + 0.5 * (p - p)``,
    a 2-DOF point padded with 0), in one kernel over all points."""
    n = P.shape[0]
    for blk in prange((n + 255) // 256):
        c = np.zeros(3)
        pw = point_work(ints, roles.shape[0])
        for i in range(blk * 256, min(n, (blk + 1) * 256)):
            for j in range(ndof):
                c[j] = P[i, j] + 0.5 * (P[i, j] - P[i, j])
            out[i] = _point_code(space, bk, ints, roles, owner, lo, hi, branches, msign, c,
                                 ndof, pw)


# --- the Python face -------------------------------------------------------------
class Pipeline:
    """A mechanism's derivation, kernels and working modes, ready to map."""

    def __init__(self, mech: Mechanism):
        self.mechanism = mech
        self.derivation = derive(mech)
        self.kernels = fb.pack(self.derivation)
        self._packed = {(): self.kernels}
        self.msign = np.array([l.mode_sign for l in self.derivation.legs], dtype=np.int64)

    def kernels_for(self, region: Region) -> fb.Kernels:
        """Kernels with the discriminant test when it applies to the region.

        A joint map whose slice fixes a length joint at a rational value (or
        no slice) gets the factors of the DKP discriminant
        (:func:`certify.derive.discriminant_factors`), a workspace map the
        characteristic surfaces where they are derived
        (:func:`certify.derive.characteristic_surfaces_trig`); the fibre test
        decides what these do not.
        """
        if region.space != JOINT:
            if "sc" not in self._packed:
                self._packed["sc"] = fb.pack(self.derivation, (),
                                             characteristic_surfaces_trig(self.mechanism))
            return self._packed["sc"]
        fixed = ()
        if region.slice_name is not None:
            from certify.generic_maps import slice_value
            v = self.mechanism.variable(region.slice_name)
            # the certifier's exact value (certify.generic_maps.region_kernels)
            value = slice_value(region.slice_text, v.is_angle)[0]
            if value is None:
                return self.kernels
            fixed = ((v.name, value),)
        if fixed not in self._packed:
            self._packed[fixed] = fb.pack(self.derivation,
                                          discriminant_factors(self.mechanism, fixed))
        return self._packed[fixed]

    def branches(self, mode: int) -> np.ndarray:
        modes = self.derivation.modes
        if not 0 <= mode < len(modes):
            raise InputError(f"{self.mechanism.name} has {len(modes)} working mode(s); "
                             f"--mode takes 0 to {len(modes) - 1}")
        return np.array(modes[mode], dtype=np.int64)

    def args(self, mode: int, kernels: fb.Kernels | None = None):
        k = kernels or self.kernels
        b = k.bank
        bk = fb.bank_args(b)
        return (bk, k.ints, k.roles, k.owner, k.lo, k.hi, self.branches(mode))

    # ---- points ----
    def point_labels(self, space: str, P, mode: int = 0) -> np.ndarray:
        """Label codes of points (N, dof) of a space ("workspace" or "joint")."""
        sp = WORKSPACE if space == "workspace" else JOINT
        P = np.ascontiguousarray(np.atleast_2d(P), dtype=np.float64)
        n = self.mechanism.dof
        if P.shape[1] != n:
            raise InputError(f"points must have {n} coordinates")
        out = np.empty(P.shape[0], dtype=np.int16)
        _codes_at(P, sp, *self.args(mode), self.msign, n, out)
        return out

    def region(self, space: str, slice_text: str | None) -> Region:
        """The box domain of a space, sliced by ``name=value`` for a 3-DOF mechanism."""
        m = self.mechanism
        if space not in ("workspace", "joint"):
            raise InputError(f"unknown space {space!r}; choose workspace or joint")
        sp = WORKSPACE if space == "workspace" else JOINT
        vars_ = m.pose if sp == WORKSPACE else m.joints
        lo = np.array([m.domain(v.name)[0] for v in vars_])
        hi = np.array([m.domain(v.name)[1] for v in vars_])
        fixed = 0.5 * (lo + hi)
        keep = list(range(len(vars_)))
        name = value = None
        if slice_text is not None:
            if m.dof == 2:
                raise InputError(f"{m.name} has 2 degrees of freedom: its spaces are 2D, "
                                 "map them without --slice")
            name, expr = split_slice(slice_text)
            names = [v.name for v in vars_]
            if name not in names:
                raise InputError(f"cannot slice the {space} of {m.name} at {name!r}; its "
                                 f"coordinates are {', '.join(names)}")
            j = names.index(name)
            value = parse_value(expr, angle=vars_[j].is_angle)
            if not vars_[j].is_angle and not lo[j] <= value <= hi[j]:
                raise InputError(f"slice {name}={value:g} lies outside the domain "
                                 f"[{lo[j]:g}, {hi[j]:g}] of {name}")
            fixed[j] = value
            keep = [k for k in keep if k != j]
        axes = tuple(vars_[k].name for k in keep)
        full_fixed = np.zeros(3)
        full_fixed[:len(vars_)] = fixed
        return Region(space=sp, axes=axes, lo=lo[keep].copy(), hi=hi[keep].copy(),
                      periodic=tuple(vars_[k].is_angle for k in keep),
                      axis_index=np.array(keep, dtype=np.int64), fixed=full_fixed,
                      slice_text=slice_text, slice_name=name, slice_value=value)

    # ---- maps ----
    def box_test(self, region: Region, mode: int = 0, depth: int | None = None):
        """``(classify, label, full)``: the fast map's box test of a region in a
        working mode, as :func:`octree.subdivision.subdivide` takes it.

        ``classify(boxes, level)`` gives the proven bits of each box (integer
        coordinates at ``level``), ``label(boxes, level, uniform, k_seen)``
        the (label, seen) of leaf boxes, and a box whose bits equal ``full``
        is uniform. The map, its refinement (:mod:`octree.refine`) and the
        proved joins of its regions (:mod:`octree.joins`) all use it. With
        ``depth`` (a map's last level), boxes above it get the long fibre
        test's smaller budget (:func:`long_budget`); without, every box the
        whole one.
        """
        args = self.args(mode, self.kernels_for(region))
        ndof = self.mechanism.dof
        full = W_FULL if region.space == WORKSPACE else J_FULL
        geo = (region.lo, region.hi, region.axis_index, region.fixed, region.space)

        def classify(boxes, level):
            proven = np.empty(boxes.shape[0], dtype=np.uint8)
            _classify(boxes, level, *geo, *args, ndof, long_budget(level, depth), proven)
            return proven

        def label(boxes, level, uniform, k_seen):
            seen = np.full((boxes.shape[0], k_seen), -1, dtype=np.int16)
            _codes(boxes, level, *geo, *args, self.msign, ndof, False, seen)
            lab = np.where(uniform, seen[:, 0], -1).astype(np.int16)
            mixed = lab < 0
            if mixed.any():
                s = np.full((int(mixed.sum()), k_seen), -1, dtype=np.int16)
                _codes(boxes[mixed], level, *geo, *args, self.msign, ndof, True, s)
                seen[mixed] = s
            return lab, seen

        return classify, label, full

    def build_map(self, space: str, slice_text: str | None = None, *, depth: int = 10,
                  min_depth: int | None = None, mode: int = 0, quiet: bool = True) -> Map:
        """Subdivide a space (or slice) of the mechanism and label its leaves."""
        region = self.region(space, slice_text)
        n = region.ndim
        if min_depth is None:
            min_depth = min(4, depth)
        check_depth(n, depth, min_depth)
        classify, label, full = self.box_test(region, mode, depth)
        cat, seconds = subdivide(region, depth, min_depth, full, classify, label, quiet,
                                 f"{self.mechanism.name} {space} map")
        mp = Map(region=region, geom=Design(self.mechanism, mode), depth=depth,
                 min_depth=min_depth, level=cat["level"], coords=cat["coords"],
                 label=cat["label"], proven=cat["proven"], seen=cat["seen"],
                 seconds=seconds)
        mp.extra["mechanism"] = self.mechanism.name
        mp.extra["mechanism_source"] = self.mechanism.source
        mp.extra["mode"] = mode
        return mp

    # ---- labels and regions ----
    def decode(self, space: int, code: int) -> dict:
        """Label fields of a code (:func:`certify.labels.decode`'s layout); a
        joint label's ``mode`` has one sign per two-branch leg whose sign is a
        function of the joints (``[]`` when the mode depends on the pose)."""
        return decode(space, code, self.n_mode_bits)

    @property
    def n_mode_bits(self) -> int:
        return n_mode_bits(self.derivation)


#: pipelines kept per process (an atlas worker sees thousands of designs, each
#: used once; a session works on a few mechanisms at a time)
PIPELINE_CACHE = 8


@lru_cache(maxsize=PIPELINE_CACHE)
def pipeline(mech: Mechanism) -> Pipeline:
    """The (cached) pipeline of a mechanism.

    Cached by the mechanism itself (field-wise equality decides, the hash only
    buckets), at most :data:`PIPELINE_CACHE` of them, least recently used out.
    """
    return Pipeline(mech)


def _resolve(meta):
    extra = meta.get("extra", {})
    if extra.get("mechanism", DEFAULT) == DEFAULT:
        return None
    try:
        mech = load(extra["mechanism_source"]).with_params(meta["geometry"])
    except KeyError:
        raise InputError("the map names a mechanism but not where it came from")
    pipe = pipeline(mech)
    return Design(mech, int(extra.get("mode", 0))), pipe.region(meta["space"], meta["slice"])


def load_map(path) -> Map:
    """Read any map file: the RPR-2PRR's, or one of a mechanism (its description is
    loaded again from the built-in or the .toml file it was made from)."""
    def resolve(meta):
        out = _resolve(meta)
        if out is None:
            geom = Geometry(**meta["geometry"])
            return geom, make_region(meta["space"], meta["slice"], geom)
        return out
    return Map.load(path, resolve=resolve)

"""Certified maps: every leaf of a fast map proved, refuted or left undecided.

For each leaf box ``B`` of a map (:class:`octree.maps.Map`, or anything with
its attributes):

1. :mod:`certify.boxes` proves signs over ``B`` with outward-rounded
   intervals: reachability and S_P, S_C (workspace), or the mode signs and
   eq. (11) (joint); :func:`box_signs_block` adds the joint decisions of
   :func:`jt_box_signs` (below).
2. Where the DKP discriminant is proved non-zero on ``B`` (workspace: S_P and
   S_C both non-zero on a reachable box, since disc = const (1+T^2)^k S_P^2 S_C,
   docs/model.md fact 3; joint: eq. 11 non-zero), the four roots of the DKP quartic
   stay simple on ``B``, so the number of real ones is constant on ``B`` (the
   discriminant of the binary quartic, so a root through ``phi = pi`` is no
   exception). Where the sign of eq. (11) is not decided on a joint box, the
   fibre test decides the count instead (:func:`jt_box_signs`): no joint
   point of ``B`` has a real double root, so the real roots stay simple and
   their number is constant on ``B``, even where eq. (11) vanishes at a
   complex double root. (A workspace box needs no such test: its pose is a
   real solution, so a double root of its joint point is real and lies on
   S_P or S_C.) Leaves proved so, sharing a face, form a connected closed set
   on which no real root is double: the count is constant on each
   such component and is proved once, at one rational point, by exact root
   counting (:mod:`certify.exact`).
3. By the identity det A = -df/dphi (checked exactly by ``verify-paper``),
   simple roots alternate in the sign of det A, so ``dkp_in_aspect``,
   ``dkp_pos`` and ``dkp_neg`` are ``dkp / 2`` wherever ``dkp`` is proved.

A leaf is then CERTIFIED (every field of its label proved equal to the
map's, on the closed box; the mode sign of ``sin alpha3`` on the box minus a
face on ``alpha3 = 0``, the serial singularity where the working mode is not
defined: :func:`sin_open_sign`), CONTRADICTED (a field proved different: a real mistake of the fast
map) or UNDECIDED. A boundary leaf (label -1) is STRADDLE when two of its
points are proved to carry different labels, else UNDECIDED. An undecided box
is never reported as certified.

Rigour at the edges of the domain: the angle domain is ``[-pi_f, pi_f]`` with
the float ``pi_f < pi``, so two boxes glued across the cut do not share a
face exactly. Labels are proved on the map's own closed boxes; the leaves at
a periodic edge are proved again on boxes widened by one ulp (which contain
``+-pi``), and an adjacency across the cut is used (for the count components
and the certified components) only where the widened boxes prove the same
signs, so the glued face is a true common face. The slice coordinate is the exact value of the slice's
expression, enclosed with arb (:func:`certify.exact.slice_enclosure`). A
slice at a non-zero angle that is exactly a float (``alpha2 = 0.5``) holds no
rational point: its counts are proved across a bridge box that reaches off
the slice, proved off the discriminant itself (:func:`_prove_counts`).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import lru_cache

import flint
import numpy as np
from numba import prange
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from . import exact, fibre as fb, intervals as ia
from .adjacency import leaf_graph
from .algebra import reduced_bank, bank_polynomials, kernel_polynomials, slice_bank, to_fmpq
from .boxes import (ANGLES, BLOCK, JOINT, WORKSPACE, box_kernels, jt_signs, jt_signs_block,
                    scratch, ws_signs, ws_signs_block)
from .errors import InputError
from .expressions import split_slice
from .jit import jit, pjit
from .labels import expected_codes, fields
from .leaves import (CERTIFIED, CONTRADICTED, STATUS_NAMES, STRADDLE, UNDECIDED, leaf_box,
                     leaf_problem, refuted, thin_point)


# --- kernels ---------------------------------------------------------------------
@jit
def _cert_box(coords, i, level, lo, hi, axes, flo, fhi, per, blo, bhi, mid):
    """:func:`leaf_box`, and its centre (the fast map's sample point) in ``mid``."""
    leaf_box(coords, i, level, lo, hi, axes, flo, fhi, per, blo, bhi)
    for j in range(3):
        mid[j] = 0.5 * flo[j] + 0.5 * fhi[j]
    for d in range(axes.shape[0]):
        w = (hi[d] - lo[d]) / (2.0 ** level)
        mid[axes[d]] = lo[d] + (coords[i, d] + 0.5) * w


@jit
def _signs(space, blo, bhi, mid, g, kb, work):
    """The signs of :mod:`certify.boxes` (the thin points of the straddle test)."""
    if space == WORKSPACE:
        return ws_signs(blo, bhi, mid, g, kb, work)
    return jt_signs(blo, bhi, mid, g, kb, work)


#: value of the third joint sign where the fibre test, not the sign of eq. (11),
#: proves the DKP count constant on the box (module notes)
FIBRE = 2
#: evaluations of the fibre test per joint box (fast map and certifier alike:
#: a leaf the fast map accepts is one the certifier proves)
JOINT_FIBRE_BUDGET = fb.FIBRE_BUDGET


@jit
def sin_open_sign(A):
    """Sign of ``sin`` on the angle interval ``A`` minus a face at the angle 0.

    ``ia.sign(ia.sin(A))``, except on a box with one end exactly 0 (the float
    0 is the real 0) and the other end in ``(-pi, pi)`` (a float ``<= pi_f <
    pi`` in size): there ``sin`` is non-zero on the box minus that face, with
    the sign of the other end. The face lies on the serial singularity
    ``sin alpha3 = 0``, where the working mode is not defined. A thin interval
    is left as it is (0 at the angle 0).
    """
    s = ia.sign(ia.sin(A))
    if s != 0 or A[0] == A[1]:
        return s
    if A[0] == 0.0 and A[1] <= math.pi:
        return 1
    if A[1] == 0.0 and A[0] >= -math.pi:
        return -1
    return 0


@jit
def jt_box_signs(blo, bhi, mid, g, kb, work, fbk, fints, froles,
                 fowner, fdlo, fdhi, fbudget, fs):
    """The RPR-2PRR's joint box test, of the fast map and of the certifier alike.

    :func:`certify.boxes.jt_signs`, then two decisions it leaves open:

    * the sign of ``sin alpha3`` on a box with a face on ``alpha3 = 0``, from
      the box minus that face (:func:`sin_open_sign`);
    * where the sign of eq. (11) is not decided, the DKP count on the fibre:
      :func:`certify.fibre.joint_box_fibre` proves that no joint point of the
      closed box has a real double root of ``f(phi)`` (the DKP equation of
      docs/model.md, ``phi`` on the whole circle, derived for
      ``certify/mechanisms/rpr2prr.toml``): the real roots then stay simple
      and move continuously on the connected box, so their number is
      constant (and alternates in the sign of det A, fact 6). The third sign
      is then :data:`FIBRE`. This decides the boxes on a curve where eq. (11)
      vanishes at a complex double root (``f`` has no real root there: the
      four roots are ``z, z, conj z, conj z``), or is small without vanishing
      (beyond a cusp), which no sign of the discriminant can.

    The fibre test excludes a real double root piece by piece in ``phi``:
    ``f`` or ``df/dphi`` enclosed away from 0 on each piece (centred form in
    the box's joints). Rejected: an interval Sturm or Descartes count of the
    quartic in ``t = tan(phi/2)``: its sequences divide by interval leading
    coefficients that contain 0 near the root at ``phi = pi`` and widen
    geometrically with the degree on a box, and it needs the separate
    count at ``t = infinity``, while the exclusion on the circle needs
    neither and is already the proof of the generic mechanisms
    (:mod:`certify.fibre`). A real double root in the box (the count may
    change) fails it by design. ``fbk ... fbudget`` are :func:`fibre_kernels`
    (a zero budget skips the fibre test), ``fs`` the scratch of
    :func:`fibre_scratch`.
    """
    s0, s1, s2 = jt_signs(blo, bhi, mid, g, kb, work)
    return _jt_decide(s0, s1, s2, blo, bhi, g, kb, work, fbk, fints, froles, fowner, fdlo,
                      fdhi, fbudget, fs)


@jit
def _jt_decide(s0, s1, s2, blo, bhi, g, kb, work, fbk, fints, froles, fowner, fdlo, fdhi,
               fbudget, fs):
    """The two decisions :func:`jt_box_signs` adds to :func:`certify.boxes.jt_signs`."""
    if s1 == 0:
        s1 = sin_open_sign((blo[2], bhi[2]))
    if s2 == 0 and fbudget > 0 and not _disc_changes(blo, bhi, g, kb, work, fs[4]):
        if fb.joint_box_fibre(fbk, fints, froles, fowner, fdlo, fdhi, fbudget, blo, bhi,
                              fs[0], fs[1], fs[2], fs[3], fs[5], 0):
            s2 = FIBRE
    return s0, s1, s2


@jit
def _disc_changes(blo, bhi, g, kb, work, corners):
    """Does eq. (11) take two proved signs at corners of the joint box?

    The count then differs between two points of the box (disc < 0 is two
    real DKP solutions, disc > 0 none or four) and the fibre test cannot
    pass: skipping it saves its budget on the boxes of a true boundary. An
    order of work, never a proof (a box it skips is left undecided). The
    distinct corners go through :func:`certify.boxes.jt_signs_block` as one
    block (``corners = (P, out)``, 3 x 8 and 8 x 3 scratch): one kernel call
    where a corner at a time cost 8.5 us a box (measured, depth-7 joint boxes).
    """
    P, out = corners
    m = 0
    for k in range(8):
        dup = False
        for j in range(3):
            up = (k >> j) & 1
            if up and blo[j] == bhi[j]:
                dup = True
            P[j, m] = bhi[j] if up else blo[j]
        if not dup:
            m += 1
    jt_signs_block(P, P, P, m, g, kb, work, out)
    pos = False
    neg = False
    for k in range(m):
        pos = pos or out[k, 2] > 0
        neg = neg or out[k, 2] < 0
    return pos and neg


@jit
def fibre_scratch(froles, fints, fdmax):
    """Work arrays of :func:`jt_box_signs`'s fibre test: (V, B, plo, phi,
    corners, fw), ``corners`` those of :func:`_disc_changes`, ``fw`` the
    fibre test's own (:func:`certify.fibre.fibre_work`)."""
    nv = froles.shape[0]
    V = np.zeros((nv, 2))
    B = np.zeros((2 * fints[fb.H_DOF], 2))
    plo, phi = fb.power_tables(nv, fdmax)
    return (V, B, plo, phi, (np.empty((3, 8)), np.empty((8, 3), dtype=np.int64)),
            fb.fibre_work(V, B))


@jit
def box_signs_block(space, BL, BH, BM, n, g, kb, work, fbk, fints, froles, fowner, fdlo,
                    fdhi, fbudget, fs, blo, bhi, out):
    """The three proved signs of boxes ``i < n`` (columns of ``BL``, ``BH``, the
    centres ``BM``) into ``out[i]``: :func:`certify.boxes.ws_signs_block` for
    the workspace; for the joint space :func:`certify.boxes.jt_signs_block`
    and, box by box, the decisions of :func:`jt_box_signs` (``blo``, ``bhi``
    scratch of 3). The one box test of the fast map and of the certifier."""
    if space == WORKSPACE:
        ws_signs_block(BL, BH, BM, n, g, kb, work, out)
        return
    jt_signs_block(BL, BH, BM, n, g, kb, work, out)
    for i in range(n):
        if out[i, 1] != 0 and out[i, 2] != 0:
            continue
        for j in range(3):
            blo[j] = BL[j, i]
            bhi[j] = BH[j, i]
        s = _jt_decide(out[i, 0], out[i, 1], out[i, 2], blo, bhi, g, kb, work, fbk, fints,
                       froles, fowner, fdlo, fdhi, fbudget, fs)
        out[i, 1] = s[1]
        out[i, 2] = s[2]


@jit
def block_scratch():
    """A block's boxes for :func:`box_signs_block`: (BL, BH, BM, blo, bhi, out)."""
    return (np.empty((3, BLOCK)), np.empty((3, BLOCK)), np.empty((3, BLOCK)), np.empty(3),
            np.empty(3), np.empty((BLOCK, 3), dtype=np.int64))


@pjit
def _leaf_signs(levels, coords, lo, hi, axes, flo, fhi, per, space, g, kb, fbk, fints, froles,
                fowner, fdlo, fdhi, fbudget, out):
    """Three proved signs of every leaf box (:func:`box_signs_block`)."""
    n = coords.shape[0]
    for blk in prange((n + BLOCK - 1) // BLOCK):
        blo = np.empty(3)
        bhi = np.empty(3)
        mid = np.empty(3)
        BL, BH, BM, b1, b2, o = block_scratch()
        work = scratch(4 if space == WORKSPACE else 3)
        fs = fibre_scratch(froles, fints, fbk[4])
        a = blk * BLOCK
        m = min(n, a + BLOCK) - a
        for r in range(m):
            _cert_box(coords, a + r, levels[a + r], lo, hi, axes, flo, fhi, per, blo, bhi, mid)
            for j in range(3):
                BL[j, r] = blo[j]
                BH[j, r] = bhi[j]
                BM[j, r] = mid[j]
        box_signs_block(space, BL, BH, BM, m, g, kb, work, fbk, fints, froles, fowner, fdlo,
                        fdhi, fbudget, fs, b1, b2, o)
        for r in range(m):
            out[a + r, 0] = o[r, 0]
            out[a + r, 1] = o[r, 1]
            out[a + r, 2] = o[r, 2]


#: the kernel every certificate of an RPR-2PRR map calls (for the CLI's notice)
PROOF_KERNELS = (_leaf_signs,)


@jit
def _differ(space, a0, a1, a2, b0, b1, b2):
    """Do two points' proved signs prove different labels?"""
    if space == WORKSPACE:
        if a0 != 0 and b0 != 0 and a0 != b0:
            return True     # reachable against unreachable
        if a0 == 1 and b0 == 1:
            return ((a1 != 0 and b1 != 0 and a1 != b1)
                    or (a2 != 0 and b2 != 0 and a2 != b2))
        return False
    return ((a0 != 0 and b0 != 0 and a0 != b0) or (a1 != 0 and b1 != 0 and a1 != b1)
            or (a2 != 0 and b2 != 0 and a2 != b2))


@pjit
def _straddles(levels, coords, lo, hi, axes, flo, fhi, per, space, g, kb, out):
    """``out[i]``: two points of leaf i (its centre and 2^n corners) carry labels
    proved different. Points are tried in turn and the search stops at the
    first such pair. A "point" keeps the slice coordinate's enclosure, so each
    is a thin box holding the exact slice value.
    """
    n = axes.shape[0]
    k = 2 ** n + 1
    nb = coords.shape[0]
    for blk in prange((nb + BLOCK - 1) // BLOCK):
        blo = np.empty(3)
        bhi = np.empty(3)
        mid = np.empty(3)
        plo = np.empty(3)
        phi = np.empty(3)
        seen = np.empty((k, 3), dtype=np.int64)
        work = scratch(4 if space == WORKSPACE else 3)
        for i in range(blk * BLOCK, min(nb, (blk + 1) * BLOCK)):
            _cert_box(coords, i, levels[i], lo, hi, axes, flo, fhi, per, blo, bhi, mid)
            out[i] = False
            for p in range(k):
                thin_point(p, axes, blo, bhi, mid, plo, phi)
                s = _signs(space, plo, phi, plo, g, kb, work)
                found = False
                for q in range(p):
                    if _differ(space, s[0], s[1], s[2], seen[q, 0], seen[q, 1], seen[q, 2]):
                        found = True
                        break
                if found:
                    out[i] = True
                    break
                seen[p, 0] = s[0]
                seen[p, 1] = s[1]
                seen[p, 2] = s[2]


# --- the certificate ---------------------------------------------------------------
@dataclass
class Certificate:
    """Per-leaf verdicts on a map and their summary (see module notes)."""

    status: np.ndarray            # (L,) int8
    signs: np.ndarray             # (L, 3) int8, proved signs of each leaf
    count: np.ndarray             # (L,) int8, proved DKP count (-1: not proved)
    components: int               # components of leaves with disc != 0 proved
    counted: int                  # of which the count was proved
    seconds: float
    reasons: list = field(default_factory=list)   # contradicted leaves: (index, why)
    graph: tuple = ()   # adjacency pairs usable in proofs (glued faces proved)
    detail: np.ndarray | None = None   # (L, 2) the prover's other proved counts
    notes: list = field(default_factory=list)   # what the proofs could not do

    def summary(self, m) -> dict:
        meas = m.measures()
        total = float(meas.sum())
        st = self.status
        out = {"leaves": int(st.size)}
        for k, name in STATUS_NAMES.items():
            out[name] = int((st == k).sum())
        out["certified_measure_fraction"] = float(meas[st == CERTIFIED].sum() / total)
        out["straddle_measure_fraction"] = float(meas[st == STRADDLE].sum() / total)
        out["undecided_measure_fraction"] = float(meas[st == UNDECIDED].sum() / total)
        out["count_components"] = self.components
        out["count_components_proved"] = self.counted
        out["contradictions"] = [{"leaf": int(i), "why": w} for i, w in self.reasons[:50]]
        out["seconds"] = self.seconds
        if self.notes:
            out["notes"] = list(self.notes)
        return out


def fixed_enclosure(region):
    """Enclosures (flo, fhi) of the three coordinates' fixed values."""
    flo = region.fixed.astype(np.float64).copy()
    fhi = flo.copy()
    if region.slice_text is not None:
        name, expr = split_slice(region.slice_text)
        j = [k for k in range(3) if k not in region.axis_index][0]
        flo[j], fhi[j] = exact.slice_enclosure(expr, name in ANGLES)
    return flo, fhi


def map_bank(m):
    """The polynomial bank of a map's region (:func:`certify.algebra.slice_bank`)."""
    return slice_bank(m.region.space, m.region.slice_text, m.geom)


def _kernel_args(m, levels=None, coords=None, widen=False, bank=None, fixed=None):
    r = m.region
    flo, fhi = fixed_enclosure(r) if fixed is None else fixed
    bank = map_bank(m) if bank is None else bank
    return ((m.level if levels is None else levels).astype(np.int64),
            m.coords if coords is None else coords, r.lo, r.hi, r.axis_index, flo, fhi,
            np.array(r.periodic, dtype=np.bool_) & widen, r.space, m.geom.as_array(),
            box_kernels(bank, r.space))


def fibre_kernels(geom, budget: int = JOINT_FIBRE_BUDGET):
    """The fibre test's kernels for a geometry: the arguments ``fbk, fints, froles,
    fowner, fdlo, fdhi, fbudget`` of :func:`jt_box_signs`, as a tuple.

    The DKP equation is the generic derivation's (:func:`certify.derive.derive`)
    of the built-in ``rpr2prr`` with the geometry's exact rationals; ``phi``
    runs over ``[-pi, pi]`` rounded outwards (the float domain misses
    ``(pi_f, pi]``). Cached per geometry. ``budget=0``: the box test without
    the fibre test.
    """
    return _fibre_kernels(tuple(geom.as_fractions())) + (np.int64(budget),)


@lru_cache(maxsize=32)
def _fibre_kernels(key):
    from .derive import derive
    from .geometry import NAMES
    from .mechanism import load
    mech = load("rpr2prr").with_params({n: str(v) for n, v in zip(NAMES, key)})
    k = fb.pack(derive(mech))
    lo, hi = k.lo.copy(), k.hi.copy()
    for j, v in enumerate(mech.variables):
        if v.is_angle:
            lo[j], hi[j] = ia.round_down(-math.pi), ia.round_up(math.pi)
    b = k.bank
    return (fb.bank_args(b), k.ints, k.roles, k.owner,
            lo, hi)


def leaf_signs(m, levels=None, coords=None, widen=False, *, bank=None,
               fixed=None, fibre: bool = True) -> np.ndarray:
    """(L, 3) proved signs of the leaves of ``m`` (or of the given boxes).

    The box test is :func:`box_signs_block`: a joint box's third sign is the sign of
    eq. (11), or :data:`FIBRE` where the fibre test proves the DKP count
    constant instead (``fibre=False``: the discriminant's sign only).

    ``widen``: widen the boxes at the ends of periodic axes by one ulp.
    ``bank``: another polynomial bank than the map's own :func:`map_bank`
    (the benchmarks compare enclosures with it).
    ``fixed``: enclosures ``(flo, fhi)`` of the three coordinates' fixed values
    instead of :func:`fixed_enclosure` (a bank that holds for them must come
    with them: the map's own may have the slice value substituted).
    """
    args = _kernel_args(m, levels, coords, widen, bank, fixed)
    out = np.empty((args[1].shape[0], 3), dtype=np.int8)
    _leaf_signs(*args, *fibre_kernels(m.geom, JOINT_FIBRE_BUDGET if fibre else 0), out)
    return out


def disc_nonzero(space: int, signs: np.ndarray) -> np.ndarray:
    """Leaves on which the DKP count is proved constant: the DKP discriminant
    proved non-zero, or (joint) the fibre test passed (:data:`FIBRE`)."""
    if space == WORKSPACE:
        return (signs[:, 0] == 1) & (signs[:, 1] != 0) & (signs[:, 2] != 0)
    return signs[:, 2] != 0


def periodic_edges(m):
    """(edge leaves, cut) : leaves touching a periodic end, and for each pair of
    :func:`certify.adjacency.leaf_graph` whether it is glued across the cut."""
    r = m.region
    size = np.int64(1) << m.level.astype(np.int64)
    lo_end = np.zeros((m.n_leaves, r.ndim), dtype=bool)
    hi_end = np.zeros_like(lo_end)
    for d in range(r.ndim):
        if r.periodic[d]:
            lo_end[:, d] = m.coords[:, d] == 0
            hi_end[:, d] = m.coords[:, d] == size - 1
    return lo_end.any(1) | hi_end.any(1), lo_end, hi_end


def _cut_mask(graph, lo_end, hi_end):
    src, nb = graph
    return ((lo_end[src] & hi_end[nb]) | (hi_end[src] & lo_end[nb])).any(axis=1)


def bridge_slab(region, flo, fhi):
    """``(j, lo, hi)``: the slab on which counts of a thin angle slice are proved,
    or None when the slice's own enclosure holds rational points.

    A slice whose value is exactly a float gives a thin enclosure. A thin
    length (``y = 0.5``, ``rho1 = 1.75``: a float is a rational) or the thin
    angle 0 (``T = 0``) holds rational points; a thin non-zero angle holds
    none (:mod:`certify.exact`).
    """
    if region.slice_text is None:
        return None
    j = [k for k in range(3) if k not in region.axis_index][0]
    name = split_slice(region.slice_text)[0]
    if name not in ANGLES or flo[j] != fhi[j] or exact.angle_point(flo[j], fhi[j]) is not None:
        return None
    return (j, *exact.slab(float(flo[j]), angle=True))


def _bridge_ok(m, leaves, flo, fhi, bridge):
    """Leaves whose box times the bridge slab is proved off the discriminant.

    The box test runs on the slab with a bank that holds on the slab
    (:func:`slab_bank`), not the map's own: that one may have the slice's thin
    ``y`` substituted, and its signs do not hold off the slice.
    """
    j, slo, shi = bridge
    blo, bhi = flo.copy(), fhi.copy()
    blo[j], bhi[j] = slo, shi
    s = leaf_signs(m, m.level[leaves], m.coords[leaves], bank=slab_bank(m, slo, shi),
                   fixed=(blo, bhi))
    return disc_nonzero(m.region.space, s)


def slab_bank(m, slo, shi):
    """The bank of a box test on the slab ``[slo, shi]`` of the slice coordinate.

    A joint slice in alpha2 gets ``y = l2 sin(alpha2)`` substituted over the
    whole slab (an arb ball of ``l2 sin`` of it), as
    :func:`certify.algebra.slice_bank` substitutes it over the slice's
    enclosure: the unsubstituted bank is valid too, but adds the terms of each
    power of ``y`` apart and is too wide to prove most leaves. Any other slice
    is not substituted (:func:`certify.algebra.slice_bank`): the full bank.
    """
    r = m.region
    name = split_slice(r.slice_text)[0]
    if (r.space, name) != (JOINT, "alpha2"):
        return kernel_polynomials(m.geom)[r.space]
    l2 = to_fmpq(m.geom.as_fractions()[0])
    y = (flint.arb(int(l2.p)) / int(l2.q)) * flint.arb(slo).union(flint.arb(shi)).sin()
    return reduced_bank(*bank_polynomials(m.geom, JOINT), 1, y)


def _prove_counts(m, ok, graph, prover=None, signs=None):
    """Proved DKP count of each leaf in a component of ``ok`` leaves.

    Returns ``(count, detail, components, counted)``: ``count`` the DKP count
    (-1 if not proved) and ``detail`` (L, 2) the prover's other proved counts
    (the RPR-2PRR: ``dkp / 2`` twice; :class:`certify.generic_maps.MechanismProver`:
    its fields). Each component of the leaves with the count proved constant
    is counted once, at a rational point of one of its (largest) leaves
    (``prover.count``); a component whose tries all fail keeps -1.

    For the RPR-2PRR (:class:`PaperProver`), a thin angle slice
    (:func:`bridge_slab`) has no rational point to count at,
    so its counts are proved across a bridge: for a leaf ``B`` of a component
    ``C`` (a connected set of the slice with the discriminant proved non-zero),
    the box ``B' = B x slab`` is proved off the discriminant too by the same
    box test, on ``B'`` itself, and the count is proved exactly at a rational
    point of ``B'``. ``C`` and ``B'`` meet (in ``B``), so ``C u B'`` is connected
    and off the discriminant: the count is constant on it, and the count at the
    point is the count on ``C``. Every other proof (the leaves' signs, the
    straddles) stays on the thin slice itself, so a certified leaf is a claim
    about the exact slice and nothing more. Rejected: certifying the whole
    slab (each leaf's signs on its slab box: they would need a bank substituted
    over the slab, give up the exact thin signs, such as cos alpha2 at a float
    next to pi/2, and part from the fast map's own test, for one point per
    component); counting roots at the irrational point with arb balls (a real
    root of a quartic with ball coefficients is proved only by an isolating
    ball symmetric about the real axis: a second, harder root count, where the
    bridge reuses the exact one). The thin angle 0 needs no bridge: ``T = 0``.
    """
    prover = PaperProver(m) if prover is None else prover
    src, nb = graph
    keep = ok[src] & ok[nb]
    L = m.n_leaves
    adj = coo_matrix((np.ones(int(keep.sum()), dtype=np.int8), (src[keep], nb[keep])),
                     shape=(L, L))
    _, comp = connected_components(adj, directed=False)
    comp = np.where(ok, comp, -1)
    ids = np.unique(comp[ok])
    count_of = {}
    idx = np.flatnonzero(ok)
    # try the largest leaves of each component first (an easy rational point)
    order = idx[np.lexsort((m.level[idx], comp[idx]))]
    starts = np.searchsorted(comp[order], ids)
    ends = np.searchsorted(comp[order], ids, side="right")
    tries = [order[s0:min(e0, s0 + 4)] for s0, e0 in zip(starts, ends)]
    prover.prepare_counts(np.concatenate(tries) if tries else np.zeros(0, np.int64), signs)
    for cid, s0, e0, leaves in zip(ids, starts, ends, tries):
        for leaf in leaves:
            v = prover.count(int(leaf), order[s0:e0])
            if v is not None:
                count_of[int(cid)] = v
                break
    # one pass over the leaves: each component's (count, detail) by its id (a
    # mask per component cost O(components x leaves))
    table = np.full((int(comp.max()) + 2 if L else 1, 3), -1, dtype=np.int8)
    for cid, v in count_of.items():
        n, d = prover.fill(v)
        table[cid, 0] = n
        table[cid, 1:] = d
    row = table[comp]           # comp -1 (not ok) reads the last row: all -1
    return (np.ascontiguousarray(row[:, 0]), np.ascontiguousarray(row[:, 1:]), len(ids),
            len(count_of))


class PaperProver:
    """The RPR-2PRR's proofs (:mod:`certify.boxes`, :mod:`certify.exact`) for the
    skeleton of :func:`certify_map`; :class:`certify.generic_maps.MechanismProver`
    gives the same interface for any mechanism."""

    def __init__(self, m):
        self.m = m
        self.space = m.region.space
        self.notes = []
        self.seam = None     # set by certify_map; this prover's counts do not read it

    def signs(self, levels=None, coords=None, widen=False):
        return leaf_signs(self.m, levels, coords, widen)

    def count_ok(self, signs):
        return disc_nonzero(self.space, signs)

    def uniform(self, signs):
        from .labels import uniform
        return uniform(self.space, signs)

    def proven_bits(self, signs):
        from .labels import proven_bits
        return proven_bits(self.space, signs)

    def prepare_counts(self, leaves, signs=None):
        m, r = self.m, self.m.region
        self._fixed = fixed_enclosure(r)
        self._bridge = bridge_slab(r, *self._fixed)
        self._bridged = set()
        if self._bridge is not None and len(leaves):
            self._bridged = set(leaves[_bridge_ok(m, leaves, *self._fixed,
                                                  self._bridge)].tolist())
        # the bounds of the map's leaves, once (a few per component are counted)
        self._bounds = m.box_bounds()

    def count(self, leaf, members=None):
        m, r = self.m, self.m.region
        lo, hi = self._bounds
        flo, fhi = self._fixed
        blo, bhi = flo.copy(), fhi.copy()
        blo[r.axis_index] = lo[leaf]
        bhi[r.axis_index] = hi[leaf]
        if self._bridge is not None:
            if leaf not in self._bridged:
                return None
            blo[self._bridge[0]], bhi[self._bridge[0]] = self._bridge[1], self._bridge[2]
        fn = exact.workspace_count if r.space == WORKSPACE else exact.joint_count
        n = fn(blo, bhi, m.geom)
        return None if n is None else (n, n // 2, n // 2)

    def fill(self, value):
        n, a, b = value
        return n, (a, b)

    def expected(self, signs, count, detail):
        return expected_codes(self.space, signs, count)

    def contradictions(self, label, signs, count, detail):
        return _contradictions(self.space, label, signs, count)

    def straddles(self, leaves):
        m = self.m
        args = _kernel_args(m, m.level[leaves], m.coords[leaves])
        out = np.empty(len(leaves), dtype=np.bool_)
        _straddles(*args, out)
        return out


def prover_for(m, **options):
    """The proofs for a map: :class:`certify.generic_maps.MechanismProver` for a
    map of a mechanism (``m.geom.mechanism``), else the RPR-2PRR's."""
    if getattr(m.geom, "mechanism", None) is not None:
        from .generic_maps import MechanismProver
        return MechanismProver(m, **options)
    return PaperProver(m)


def _contradictions(space, label, signs, count):
    """(mask, reasons) of labelled leaves that a proved field refutes."""
    f = fields(space, np.maximum(label, 0))
    s0, s1 = signs[:, 0], signs[:, 1]
    has = label >= 0
    n = count.astype(np.int64)
    checks = []
    if space == WORKSPACE:
        reach = f["reachable"]
        checks.append(("proved unreachable, labelled reachable", (s0 == -1) & reach))
        checks.append(("proved reachable, labelled unreachable", (s0 == 1) & ~reach))
        checks.append(("S_P sign proved opposite", (s0 == 1) & reach & (s1 != 0)
                       & (s1 != f["sp_sign"])))
        checks.append(("DKP count proved different", (s0 == 1) & reach & (n >= 0)
                       & ((f["dkp"] != n) | (f["dkp_in_aspect"] != n // 2))))
    else:
        checks.append(("cos alpha2 sign proved opposite", (s0 != 0) & (s0 != f["s2"])))
        checks.append(("sin alpha3 sign proved opposite", (s1 != 0) & (s1 != f["s3"])))
        checks.append(("DKP count proved different", (n >= 0) & (
            (f["dkp"] != n) | (f["dkp_pos"] != n // 2) | (f["dkp_neg"] != n // 2))))
    return refuted(checks, has)


def certify_map(m, graph=None, signs=None, prover=None) -> Certificate:
    """Prove, refute or leave undecided every leaf of ``m`` (module notes).

    Parameters
    ----------
    m : octree.maps.Map
        A map of the RPR-2PRR, or of any mechanism (``m.geom.mechanism``: the
        proofs of :mod:`certify.generic_maps`).
    graph : optional
        A cached :func:`certify.adjacency.leaf_graph` of ``m``.
    signs : optional
        The leaves' proofs (:func:`leaf_signs`, or the prover's ``signs``),
        when already computed.
    prover : optional
        The proofs to use (:func:`prover_for` by default).

    Returns
    -------
    Certificate

    Raises
    ------
    InputError
        A leaf outside the region (:func:`leaf_problem`).
    RoundingModeError
        The process does not round to nearest (:func:`certify.intervals.require_nearest`).
    """
    t0 = time.perf_counter()
    ia.require_nearest()
    why = leaf_problem(m.level, m.coords, m.region.ndim, m.depth, m.min_depth)
    if why is not None:
        raise InputError(f"cannot certify the map: {why}")
    prover = prover_for(m) if prover is None else prover
    signs = prover.signs() if signs is None else signs
    graph = graph if graph is not None else leaf_graph(m)
    edge, lo_end, hi_end = periodic_edges(m)
    wide = signs.copy()
    if edge.any():
        wide[edge] = prover.signs(m.level[edge], m.coords[edge], widen=True)
    same_wide = (wide == signs).all(axis=1)
    prover.seam = (edge, wide)      # counts carried across the cut may need them
    cut = _cut_mask(graph, lo_end, hi_end)
    ok = prover.count_ok(signs)
    okw = prover.count_ok(wide)
    src, nb = graph
    usable = ~cut | (okw[src] & okw[nb])
    count, detail, ncomp, counted = _prove_counts(m, ok, (src[usable], nb[usable]), prover,
                                                  signs)
    expect = prover.expected(signs, count, detail)
    label = m.label.astype(np.int64)
    status = np.full(m.n_leaves, UNDECIDED, dtype=np.int8)
    status[(label >= 0) & (expect == label)] = CERTIFIED
    bad, reasons = prover.contradictions(label, signs, count, detail)
    status[bad] = CONTRADICTED
    bnd = np.flatnonzero(label < 0)
    if bnd.size:
        status[bnd[prover.straddles(bnd)]] = STRADDLE
    glue = ~cut | (same_wide[src] & same_wide[nb])
    return Certificate(status=status, signs=signs, count=count, components=ncomp,
                       counted=counted, seconds=time.perf_counter() - t0, reasons=reasons,
                       graph=(src[glue], nb[glue]), detail=detail,
                       notes=list(prover.notes))

"""Labels of workspace and joint points and the box uniformity test.

Label codes, their fields and the proven bits are laid out in
:mod:`certify.labels`; this module computes the labels of points.

The uniformity test (document of record)
---------------------------------------
A box is *uniform* when every field of its label is proved constant on it by
interval bounds of the model's functions (:mod:`certify.intervals`, outward
rounded, coefficients enclosed), and the label is then the label of its
centre:

* workspace: reachability from ``y`` and ``x + b cos phi`` against
  ``(-l2, l2)`` and ``(-l3, l3)`` (all in or all out); ``sp_sign`` from an
  enclosure of S_P that excludes 0; ``dkp`` and ``dkp_in_aspect`` from an
  enclosure of S_C that excludes 0 (docs/model.md fact 3: off S_P and S_C the DKP
  discriminant keeps its sign, so the count and the det A signs of the
  solutions are constant on the box).
* joint: the mode from ``cos alpha2`` and ``sin alpha3`` excluding 0 (``sin
  alpha3`` on the box minus a face on ``alpha3 = 0``, where the mode is not
  defined); ``dkp``, ``dkp_pos``, ``dkp_neg`` from an enclosure of the joint
  discriminant (eq. 11) excluding 0 or, where it does not, from the fibre
  test: no joint point of the box has a real double DKP root
  (:func:`certify.maps.jt_box_signs`; it accepts the boxes on a curve where
  eq. 11 vanishes at a complex double root, which the sign of eq. 11 cannot).

Point samples alone are not used to accept a box: on the y = 1/2 slice the
four corners and the centre of the root box all have S_C > 0 although
S_C < 0 on a tenth of the reachable area. The test is approximate only in
that the fast map does not re-verify the centre label rigorously (the centre's
DKP roots are floats) and in how boundary leaves are sampled; the certifier
proves each leaf.

Each box also reports which fields were proved (``proven`` bits,
:func:`certify.labels.proven_bits`), so that coarser keys (the aspects) are
known on boxes whose full label is not.
"""
from __future__ import annotations

import math

import numpy as np
from numba import prange

from certify.boxes import BLOCK, JOINT, WORKSPACE, scratch
from certify.geometry import Geometry
from certify.jit import jit, pjit
from certify.labels import jt_code, signs_bits, ws_code
from certify.maps import block_scratch, box_signs_block, fibre_scratch

from .model import (jt_fields, jt_fields_count, label_points, ws_fields, ws_fields_count,
                    ws_fields_count_cs)


@jit
def _point_code(space, p, g):
    """Label code of a point, from DKP root counts (what the maps use)."""
    if space == WORKSPACE:
        return ws_code(ws_fields_count(p[0], p[1], p[2], g))
    return jt_code(jt_fields_count(p[0], p[1], p[2], g))


@jit
def _point_code_ref(space, p, g):
    """Label code of a point, every DKP root solved and its det A sign taken."""
    if space == WORKSPACE:
        return ws_code(ws_fields(p[0], p[1], p[2], g))
    return jt_code(jt_fields(p[0], p[1], p[2], g))


def mode_index(s2, s3):
    """Index of a working mode in :data:`octree.model.MODES`."""
    return (np.asarray(s2) < 0) * 2 + (np.asarray(s3) < 0)


# --- boxes ---------------------------------------------------------------------
@jit
def box_at(coords, i, level, lo, hi, axes, fixed, blo, bhi, centre):
    """Full 3D bounds and centre of box ``i`` at ``level``.

    Box bounds are ``lo + k * w`` with ``w = (hi - lo) / 2**level``; a face
    shared by two boxes of any levels is the same float in both (the dyadic
    products are equal reals, rounded once).
    """
    for j in range(3):
        blo[j] = fixed[j]
        bhi[j] = fixed[j]
        centre[j] = fixed[j]
    for d in range(axes.shape[0]):
        w = (hi[d] - lo[d]) / (2.0 ** level)
        k = coords[i, d]
        blo[axes[d]] = lo[d] + k * w
        bhi[axes[d]] = lo[d] + (k + 1) * w
        centre[axes[d]] = lo[d] + (k + 0.5) * w


@pjit
def classify_boxes(coords, level, lo, hi, axes, fixed, space, g, kb, fbk, fints, froles, fowner,
              fdlo, fdhi, fbudget, proven):
    """Uniformity bits of every box of one level (parallel over boxes).

    ``kb`` are the compiled forms of S_P and S_C for the workspace, of the
    joint discriminant for the joint space (:func:`certify.boxes.box_kernels`
    of :func:`certify.algebra.kernel_polynomials`); ``fbk ... fbudget`` are the
    fibre test's kernels (:func:`certify.maps.fibre_kernels`). The box test is
    the certifier's (:func:`certify.maps.box_signs_block`).
    """
    n = coords.shape[0]
    for blk in prange((n + BLOCK - 1) // BLOCK):
        blo = np.empty(3)
        bhi = np.empty(3)
        c = np.empty(3)
        BL, BH, BM, b1, b2, o = block_scratch()
        work = scratch(4 if space == WORKSPACE else 3)
        fs = fibre_scratch(froles, fints, fbk[4])
        a = blk * BLOCK
        m = min(n, a + BLOCK) - a
        for r in range(m):
            box_at(coords, a + r, level, lo, hi, axes, fixed, blo, bhi, c)
            for j in range(3):
                BL[j, r] = blo[j]
                BH[j, r] = bhi[j]
                BM[j, r] = c[j]
        box_signs_block(space, BL, BH, BM, m, g, kb, work, fbk, fints, froles, fowner, fdlo,
                        fdhi, fbudget, fs, b1, b2, o)
        for r in range(m):
            proven[a + r] = signs_bits(space, o[r, 0], o[r, 1], o[r, 2])


#: the kernel every fast map of the RPR-2PRR calls (for the CLI's notice)
MAP_KERNELS = (classify_boxes,)


@jit
def _code_at(space, p, g, memo):
    """:func:`_point_code` of ``p``, the workspace's cos/sin of phi reused from
    ``memo = [phi, cos phi, sin phi]`` when ``p`` has the same phi (a box's
    centre and corners take two or three values of phi: the trigonometric
    calls were a third of a label's time)."""
    if space != WORKSPACE:
        return _point_code(space, p, g)
    if p[2] != memo[0]:
        memo[0], memo[1], memo[2] = p[2], math.cos(p[2]), math.sin(p[2])
    return ws_code(ws_fields_count_cs(p[0], p[1], memo[1], memo[2], g))


@pjit
def leaf_codes(coords, level, lo, hi, axes, fixed, space, g, uniform, seen):
    """Labels seen in each leaf box: ``seen[i, 0]`` the label of its centre;
    for a box that is not uniform, the distinct labels of its centre and its
    2^n corners, -1 padded (parallel over blocks of boxes, scratch per block).

    Corners on a periodic upper end are evaluated there (the same pose as the
    lower end); corners are moved inwards by 1e-9 of the box width so that a
    corner exactly on a singular curve does not decide the label.
    """
    n = axes.shape[0]
    nb = coords.shape[0]
    for blk in prange((nb + BLOCK - 1) // BLOCK):
        blo = np.empty(3)
        bhi = np.empty(3)
        c = np.empty(3)
        p = np.empty(3)
        memo = np.full(3, np.nan)
        for i in range(blk * BLOCK, min(nb, (blk + 1) * BLOCK)):
            box_at(coords, i, level, lo, hi, axes, fixed, blo, bhi, c)
            seen[i, :] = -1
            seen[i, 0] = _code_at(space, c, g, memo)
            if uniform[i]:
                continue
            m = 1
            for k in range(2 ** n):
                corner(c, blo, bhi, axes, k, p)
                m = add_distinct(seen[i], m, _code_at(space, p, g, memo))


@jit
def corner(c, blo, bhi, axes, k, p):
    """Corner ``k`` (bit d: upper end of axis d) of a box into ``p``, the other
    coordinates those of its centre ``c``; moved inwards by 1e-9 of the width."""
    for j in range(3):
        p[j] = c[j]
    for d in range(axes.shape[0]):
        ax = axes[d]
        eps = 1e-9 * (bhi[ax] - blo[ax])
        p[ax] = bhi[ax] - eps if (k >> d) & 1 else blo[ax] + eps


@jit
def add_distinct(row, m, code):
    """Append ``code`` to the first ``m`` entries of ``row`` unless present; new ``m``."""
    for k in range(m):
        if row[k] == code:
            return m
    row[m] = code
    return m + 1


@pjit
def _codes_batch(space, P, g, reference, out):
    for i in prange(P.shape[0]):
        if reference:
            out[i] = _point_code_ref(space, P[i], g)
        else:
            out[i] = _point_code(space, P[i], g)


def point_labels(space, P, /, *, geom=None, reference=False) -> np.ndarray:
    """Label codes of points (N, 3) of a space ("workspace" or "joint").

    This is the brute-force reference of the maps: a label per point, no
    boxes. Decode with :func:`certify.labels.fields` or
    :func:`certify.labels.decode`. With ``reference=True`` every DKP solution is computed and the numbers of
    solutions in each aspect are counted from their det A signs, instead of
    taken as half the root count (the theorem the maps rely on).
    """
    sp = {"workspace": WORKSPACE, "joint": JOINT}.get(space, space)
    P = label_points(P, "P")
    out = np.empty(P.shape[0], dtype=np.int16)
    _codes_batch(sp, P, (geom or Geometry()).as_array(), bool(reference), out)
    return out

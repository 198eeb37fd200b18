"""Interval polynomials in one variable, and a proof that one has no double root.

A polynomial here is an array ``c`` of shape ``(K, 2)``: row ``k`` encloses the
coefficient of ``t**k`` (lowest power first), the degree ``n`` is passed
beside it. Every operation is outward rounded (:mod:`certify.intervals`), so
each result encloses the value of every polynomial whose coefficients lie in
the rows.

Used by :func:`certify.fibre.tan_half_test`: the reduced DKP polynomial of a
mechanism, written in its one pose variable (``t = tan(phi/2)`` for an angle),
has coefficients that are polynomials in the joints. Enclosing them once per
joint box and then working in ``t`` alone costs a few Horner steps per piece of
the ``t`` range, where the trivariate form (:func:`certify.fibre._piece_ok`)
evaluates every term of the whole polynomial and its gradient on each piece.

Tightness over the joint box comes from a centred form in the joints (the
caller's ``G`` rows, see :func:`no_double_root`), tightness over a piece of
``t`` from the mean-value form ``P(m) + P'(T) (T - m)`` intersected with
Horner's enclosure. The rejected alternative, independent coefficient
intervals ``c_k(Q)`` in Horner's scheme alone, loses the dependence between the
coefficients: on the 3-RPR's joint slice rho1 = 17 it proved fewer boxes than
the trivariate test it was meant to replace.

Examples
--------
>>> import numpy as np
>>> c = np.array([[-1.0, -1.0], [0.0, 0.0], [1.0, 1.0]])      # t^2 - 1
>>> lo, hi = horner(c, 2, (2.0, 3.0))
>>> lo <= 3.0 and 8.0 <= hi
True
"""
from __future__ import annotations

import math


from . import intervals as ia
from .jit import jit

#: coefficient rows a polynomial may have (degree 31 at most)
MAX_COEFFS = 32


@jit
def horner(c, n, T):
    """Enclosure of ``sum_k c[k] T^k`` (``k <= n``) over the interval ``T``."""
    acc = (c[n, 0], c[n, 1])
    for k in range(n - 1, -1, -1):
        acc = ia.add(ia.mul(acc, T), (c[k, 0], c[k, 1]))
    return acc


@jit
def derivative(c, n, out):
    """Rows of the derivative of the degree-``n`` polynomial ``c`` into ``out``
    (degree ``n - 1``; a constant's derivative is the zero row)."""
    if n == 0:
        out[0, 0], out[0, 1] = 0.0, 0.0
        return
    for k in range(n):
        d = ia.scale(float(k + 1), (c[k + 1, 0], c[k + 1, 1]))
        out[k, 0], out[k, 1] = d[0], d[1]


@jit
def reverse(c, n, out):
    """Rows of ``t^n c(1/t)`` into ``out`` (exact: a permutation)."""
    for k in range(n + 1):
        out[k, 0], out[k, 1] = c[n - k, 0], c[n - k, 1]


@jit
def mean_value(c, dc, n, T):
    """Enclosure of ``c`` over ``T``: Horner's, intersected with the mean-value
    form ``c(m) + c'(T) (T - m)`` (``dc``: the rows of ``c'``)."""
    nat = horner(c, n, T)
    if n == 0:
        return nat
    m = 0.5 * (T[0] + T[1])
    mv = ia.add(horner(c, n, (m, m)), ia.mul(horner(dc, max(n - 1, 0), T),
                                             ia.sub(T, (m, m))))
    out = ia.intersect(nat, mv)
    # disjoint enclosures cannot both hold; say nothing rather than choose
    return out if not math.isnan(out[0]) else (-math.inf, math.inf)


@jit
def centred_poly(C, n, q, dq, T, deriv):
    """``P(T)`` (or ``P'(T)`` with ``deriv``) over the joint box: the centre's
    polynomial in mean-value form plus ``sum_j G_j(T) dq_j``."""
    if deriv:
        v = mean_value(C[1], C[2], max(n - 1, 0), T)
    else:
        v = mean_value(C[0], C[1], n, T)
    for j in range(q):
        g = horner(C[4 + 2 * j] if deriv else C[3 + 2 * j], max(n - 1, 0) if deriv else n, T)
        v = ia.add(v, ia.mul(g, (dq[j, 0], dq[j, 1])))
    return v


@jit
def prepare(C, n, q):
    """Fill the derivative rows of ``C`` from its value rows: ``C[1] = C[0]'``,
    ``C[2] = C[0]''`` and ``C[4 + 2j] = C[3 + 2j]'`` for the ``q`` directions."""
    derivative(C[0], n, C[1])
    derivative(C[1], max(n - 1, 0), C[2])
    for j in range(q):
        derivative(C[3 + 2 * j], n, C[4 + 2 * j])


@jit
def no_double_root(C, n, q, dq, a, b, pieces, budget, min_width, leftover, stack, left, roots):
    """Prove that no polynomial of the family has a double root in ``[a, b]``.

    The family: ``P(t) = A(t) + sum_j G_j(t) e_j`` with ``e_j`` in ``dq[j]``,
    where ``C[0]`` holds ``A``'s rows (the polynomial at the joint box's
    centre) and ``C[3 + 2j]`` those of ``G_j`` (its partial derivative in
    joint ``j``, enclosed over the box; mean-value theorem), with the
    derivative rows filled by :func:`prepare`. ``[a, b]`` is covered by
    ``pieces`` equal pieces, each split in two until ``P`` or ``P'`` excludes
    0 on it (no root, or at most one simple root), at most ``budget`` pieces
    in all and none narrower than ``min_width``. A piece narrower than
    ``leftover`` that neither test decides is written to ``left`` (for
    another proof, by the caller): it extends the last row when it touches
    it (the pieces are taken from left to right), else takes the next row
    (the proof fails when no row remains). Where ``roots`` has rows, each piece on which ``P'``
    excludes 0 and ``P`` does not (one simple root may lie there) is written
    to it, for a caller that must prove more of the root (the sign of det A).
    ``stack`` (at least ``(64 + pieces, 2)``) is scratch.

    Returns ``(used, k, r)``: the pieces used (negative when the proof
    failed: budget, width, stack, ``left`` or ``roots`` exhausted) and the
    rows of ``left`` and of ``roots`` filled; ``k = 0`` with ``used >= 0``
    proves the claim on all of ``[a, b]``.
    """
    top = 0
    for k in range(pieces):
        stack[top, 0] = a + (b - a) * k / pieces
        stack[top, 1] = a + (b - a) * (k + 1) / pieces
        top += 1
    stack[0, 0] = a
    stack[pieces - 1, 1] = b
    used = 0
    k = 0
    r = 0
    while top > 0:
        top -= 1
        p0, p1 = stack[top, 0], stack[top, 1]
        used += 1
        if used > budget:
            return -used, k, r
        T = (p0, p1)
        g = centred_poly(C, n, q, dq, T, False)
        if g[0] > 0.0 or g[1] < 0.0:
            continue
        dg = centred_poly(C, n, q, dq, T, True)
        if dg[0] > 0.0 or dg[1] < 0.0:
            if roots.shape[0] > 0:
                if r == roots.shape[0]:
                    return -used, k, r
                roots[r, 0], roots[r, 1] = p0, p1
                r += 1
            continue
        if p1 - p0 < leftover:
            # pieces are taken left to right: one that touches the last row extends it
            if k > 0 and left[k - 1, 1] == p0:
                left[k - 1, 1] = p1
                continue
            if k == left.shape[0]:
                # no row left: finer pieces would only spend the budget
                return -used, k, r
            left[k, 0], left[k, 1] = p0, p1
            k += 1
            continue
        if p1 - p0 < min_width or top + 2 > stack.shape[0]:
            return -used, k, r
        mid = 0.5 * (p0 + p1)
        stack[top, 0], stack[top, 1] = mid, p1
        stack[top + 1, 0], stack[top + 1, 1] = p0, mid
        top += 2
    return used, k, r

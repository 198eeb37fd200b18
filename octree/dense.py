"""A dense grid of DKP counts: the independent check of a joint map, and a baseline.

Another method than the map's, on purpose: no subdivision, no interval
arithmetic, no root finder of the kernels. The reduced DKP polynomial's
coefficients (:class:`certify.derive.Reduction`, in ``t = tan(phi/2)`` for a
3-DOF mechanism, in the reduced length for a 2-DOF one) are evaluated with
NumPy at the centre of every cell of an ``n x n`` grid of a joint slice (or of
a 2-DOF joint space), their roots computed as eigenvalues of the companion
matrices (:func:`numpy.linalg.eigvals`, LAPACK's QR algorithm), and the real
ones counted: on the whole circle for an angle (a very large root is phi near
pi), inside the variable's domain for a length. Connected sets of one count
are labelled with :func:`scipy.ndimage.label` (faces only, angle axes
wrapped).

It counts real roots only: it does not split them by the sign of det A nor
check the pose domain, so it compares with the ``dkp`` field of a map's
labels. Its resolution is the grid's: a region thinner than a cell, or two
regions touching at a corner, can be merged or cut, and the cells next to a
count change are as uncertain as the map's boundary leaves.

Examples
--------
>>> from certify.mechanism import load
>>> from octree.generic import pipeline
>>> g = joint_grid(pipeline(load("fivebar")), None, 16)
>>> g.counts.shape
(16, 16)
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from certify.mechanism import cos_name, sin_name

from .regions import label_regions

#: a root is real when its imaginary part is at most this, relative to 1 + |root|
#: (the tolerance of the map's point labels, so that the two count alike where
#: roots are well separated; the root finders differ)
REAL_TOL = 1e-7


@dataclass(frozen=True)
class Grid:
    """Counts on an ``n x n`` grid of cell centres and their connected sets.

    Attributes
    ----------
    counts : (n, n) int
        Real DKP roots at each cell centre (axis 0: the first axis).
    lo, hi : (2,) float
        The grid's domain along the two axes.
    components : (n, n) int
        Connected set of each cell: cells of one count joined across faces
        (and across the domain's edge on angle axes); 0-based ids.
    """

    counts: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    components: np.ndarray

    @property
    def cell_measure(self) -> float:
        n = self.counts.shape[0]
        return float(np.prod((self.hi - self.lo) / n))

    def regions(self):
        """``[(count, measure, cells)]`` of every connected set, largest first."""
        out = []
        for c in range(int(self.components.max()) + 1):
            cells = self.components == c
            k = int(self.counts[cells][0])
            out.append((k, float(cells.sum()) * self.cell_measure, cells))
        return sorted(out, key=lambda r: (r[0], -r[1]))


def _coefficient_values(pipe, reduction, values: dict) -> list:
    """Each coefficient of the reduction evaluated on arrays of the ring's
    variables (``values``: ring name -> array), as floats."""
    ring = pipe.mechanism.ring
    names = ring.names()
    out = []
    for c in reduction.coeffs:
        c = c.project_to_context(ring) if c.context() is not ring else c
        acc = 0.0
        for mon, co in zip(c.monoms(), c.coeffs()):
            term = float(co)
            for i, e in enumerate(mon):
                if e:
                    term = term * values[names[i]] ** int(e)
            acc = acc + term
        out.append(np.broadcast_to(np.asarray(acc, dtype=float), next(iter(values.values())).shape))
    return out


def real_counts(pipe, Q: np.ndarray) -> np.ndarray:
    """Real roots of the reduced DKP polynomial at each joint point of ``Q``
    (N, dof), by companion eigenvalues (module notes)."""
    m = pipe.mechanism
    red = pipe.derivation.reductions[0]
    values = {}
    for j, v in enumerate(m.joints):
        if v.is_angle:
            values[cos_name(v.name)] = np.cos(Q[:, j])
            values[sin_name(v.name)] = np.sin(Q[:, j])
        else:
            values[v.name] = Q[:, j].astype(float)
    cs = np.stack(_coefficient_values(pipe, red, values), axis=1)     # (N, d + 1)
    d = cs.shape[1] - 1
    # scale each polynomial (its roots do not change), trim vanishing tops
    cs = cs / np.abs(cs).max(axis=1, keepdims=True)
    counts = np.zeros(len(Q), dtype=np.int64)
    var = next(v for v in m.pose if v.name == red.var)
    lo, hi = m.domain(var.name)
    for top in range(d, 0, -1):
        # points whose leading coefficient is the one at ``top``
        lead_ok = np.abs(cs[:, top]) > 1e-12
        rest = np.all(np.abs(cs[:, top + 1:]) <= 1e-12, axis=1) if top < d else \
            np.ones(len(Q), dtype=bool)
        sel = lead_ok & rest
        if not sel.any():
            continue
        c = cs[sel, :top + 1]
        comp = np.zeros((c.shape[0], top, top))
        comp[:, 0, :] = -c[:, top - 1::-1] / c[:, top:top + 1]
        comp[:, np.arange(1, top), np.arange(top - 1)] = 1.0
        z = np.linalg.eigvals(comp)
        real = np.abs(z.imag) <= REAL_TOL * (1.0 + np.abs(z.real))
        if m.dof == 2:
            real &= (z.real >= lo) & (z.real <= hi)
        k = real.sum(axis=1)
        if m.dof == 3:
            k = k + (d - top)          # the degree dropped: roots at t = infinity
        counts[sel] = k
    return counts


def joint_grid(pipe, slice_text: str | None, n: int) -> Grid:
    """The dense grid of a 2D joint slice (or 2-DOF joint space), ``n`` cells a side."""
    region = pipe.region("joint", slice_text)
    lo, hi = np.asarray(region.lo, float), np.asarray(region.hi, float)
    u = lo[0] + (np.arange(n) + 0.5) * (hi[0] - lo[0]) / n
    v = lo[1] + (np.arange(n) + 0.5) * (hi[1] - lo[1]) / n
    U, W = np.meshgrid(u, v, indexing="ij")
    dof = pipe.mechanism.dof
    Q = np.tile(np.asarray(region.fixed[:dof], float), (n * n, 1))
    Q[:, region.axis_index[0]] = U.ravel()
    Q[:, region.axis_index[1]] = W.ravel()
    counts = real_counts(pipe, Q).reshape(n, n)
    return Grid(counts=counts, lo=lo, hi=hi,
                components=_components(counts, region.periodic))


def _components(counts, periodic) -> np.ndarray:
    comp = np.full(counts.shape, -1, dtype=np.int64)
    nxt = 0
    for k in np.unique(counts):
        lab, n = ndimage.label(counts == k)
        cells = lab > 0
        comp[cells] = lab[cells] - 1 + nxt
        nxt += n
    # angle axes: join the sets that meet across the edge (a small union-find)
    parent = np.arange(nxt)

    def find(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a
    for axis, wrap in enumerate(periodic):
        if not wrap:
            continue
        first = np.take(comp, 0, axis=axis)
        last = np.take(comp, -1, axis=axis)
        same = np.take(counts, 0, axis=axis) == np.take(counts, -1, axis=axis)
        for a, b in zip(first[same], last[same]):
            ra, rb = find(a), find(b)
            if ra != rb:
                parent[max(ra, rb)] = min(ra, rb)
    roots = np.array([find(a) for a in range(nxt)], dtype=np.int64)
    _, dense_ids = np.unique(roots, return_inverse=True)
    return dense_ids[comp]


def compare(m, grid: Grid, field=lambda code: (int(code) >> 2) & 7):
    """Hold a joint map against a dense grid of its domain.

    For each proved leaf the grid cells whose centres it holds (a grid of
    ``2**g`` cells a side with ``g`` at least the leaf's level), and for each
    region of the map the grid components its leaves meet.

    Returns ``(cells, mismatched, meets)``: the cells inside proved leaves,
    those whose count differs from the leaf's ``field`` (the DKP count of
    :mod:`certify.labels`' layout by default), and ``{region id: set of
    grid component ids}`` over the regions of :func:`octree.regions.label_regions`.
    """
    n = grid.counts.shape[0]
    g = int(round(np.log2(n)))
    region_of = label_regions(m).component
    cells = mism = 0
    meets: dict = {}
    for i in np.flatnonzero(m.label >= 0):
        L = int(m.level[i])
        if L > g:
            continue
        s = 2 ** (g - L)
        a, b = (int(x) * s for x in m.coords[i])
        block = grid.counts[a:a + s, b:b + s]
        cells += block.size
        mism += int((block != field(m.label[i])).sum())
        if region_of[i] >= 0:
            meets.setdefault(int(region_of[i]), set()).update(
                np.unique(grid.components[a:a + s, b:b + s]).tolist())
    return cells, mism, meets

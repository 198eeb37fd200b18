"""Face adjacency of the leaves of a map (Morton keys, no rasterisation).

Two leaves are adjacent when their boxes share a face of positive measure,
whatever their levels, across periodic axes too. Leaves partition the
domain, so each leaf is a contiguous range of Morton (Z-order) keys at the
finest level; the leaf that holds a finest-grid cell is found by a binary
search over the sorted leaf keys. For every leaf and each of its 2n faces we
locate the leaf holding the first finest cell across the face, at the face's
lowest corner. That finds every neighbour of equal or coarser level; a finer
neighbour finds the leaf from its own side. ``O(L log L)`` for L leaves.

The certifier proves DKP counts once per component of this graph
(:mod:`certify.maps`), so the graph is part of what a certificate rests on;
the fast map's regions (:mod:`octree.regions`) use the same graph. A map is
anything with ``region`` (``ndim``, ``periodic``), ``depth``, ``level``,
``coords`` and ``n_leaves``, such as :class:`octree.maps.Map`.
"""
from __future__ import annotations

import numpy as np
from numba import prange

from .jit import jit, pjit


@jit
def morton_keys(cells, depth):
    """Z-order key of finest-grid cells (n <= 3 coordinates of ``depth`` bits,
    :func:`_morton`)."""
    n = cells.shape[1]
    out = np.zeros(cells.shape[0], dtype=np.uint64)
    for i in range(cells.shape[0]):
        out[i] = _morton(cells[i], n, depth)
    return out


def leaf_graph(m):
    """Face-adjacency pairs (i, j) of a map's leaves (each pair at least once):
    the neighbour across each face of each leaf (:func:`face_table`)."""
    index = sorted_leaf_keys(m.level, m.coords, m.depth)
    # rows in Z-order, as the certifier's components have always numbered them
    nbr = face_table(m.level, m.coords, m.depth, m.region.periodic, index)[index[1]]
    src = np.repeat(index[1], nbr.shape[1])
    nb = nbr.ravel().astype(np.int64)
    keep = nb >= 0
    return src[keep], nb[keep]


# --- connected components without an edge list --------------------------------
# The graph above holds 2n pairs of int64 per leaf (~100 bytes per leaf in 3D
# with its temporaries), which dominated the memory of region building on
# large maps. Components need no edge list: a union-find over the face
# neighbours, either a map's whole face table (2n int32 a leaf, kept by a
# caller that builds several sets of components of one map, such as
# :meth:`octree.maps.Map.faces`) or one found a chunk at a time by the same
# Morton search, holds 4 bytes of parent per leaf beside the sorted keys.

@jit
def _spread2(v):
    """Bits of ``v`` (< 2**32) at the even positions of a uint64."""
    x = np.uint64(v) & np.uint64(0xFFFFFFFF)
    x = (x | (x << np.uint64(16))) & np.uint64(0x0000FFFF0000FFFF)
    x = (x | (x << np.uint64(8))) & np.uint64(0x00FF00FF00FF00FF)
    x = (x | (x << np.uint64(4))) & np.uint64(0x0F0F0F0F0F0F0F0F)
    x = (x | (x << np.uint64(2))) & np.uint64(0x3333333333333333)
    x = (x | (x << np.uint64(1))) & np.uint64(0x5555555555555555)
    return x


@jit
def _spread3(v):
    """Bits of ``v`` (< 2**21) at every third position of a uint64."""
    x = np.uint64(v) & np.uint64(0x1FFFFF)
    x = (x | (x << np.uint64(32))) & np.uint64(0x1F00000000FFFF)
    x = (x | (x << np.uint64(16))) & np.uint64(0x1F0000FF0000FF)
    x = (x | (x << np.uint64(8))) & np.uint64(0x100F00F00F00F00F)
    x = (x | (x << np.uint64(4))) & np.uint64(0x10C30C30C30C30C3)
    x = (x | (x << np.uint64(2))) & np.uint64(0x1249249249249249)
    return x


@jit
def _morton(cell, n, depth):
    """Z-order key of one finest-grid cell (``cell[:n]``), the key of
    :func:`morton_keys` (coordinate 0 the most significant of each group):
    magic-number bit spreading for n = 2, 3 (depth <= 30 and 20), the bit
    loop otherwise."""
    if n == 2:
        return (_spread2(cell[0]) << np.uint64(1)) | _spread2(cell[1])
    if n == 3:
        return ((_spread3(cell[0]) << np.uint64(2)) | (_spread3(cell[1]) << np.uint64(1))
                | _spread3(cell[2]))
    key = np.uint64(0)
    for bit in range(depth - 1, -1, -1):
        for d in range(n):
            key = (key << np.uint64(1)) | np.uint64((cell[d] >> bit) & 1)
    return key


@pjit
def _leaf_keys(coords, level, depth):
    """Morton key of each leaf's lowest finest cell (parallel over blocks)."""
    L, n = coords.shape
    out = np.empty(L, dtype=np.uint64)
    for blk in prange((L + 4095) // 4096):
        cell = np.empty(n, dtype=np.int64)
        for i in range(blk * 4096, min(L, (blk + 1) * 4096)):
            s = depth - np.int64(level[i])
            for d in range(n):
                cell[d] = np.int64(coords[i, d]) << s
            out[i] = _morton(cell, n, depth)
    return out


@jit
def locate_pos(ck, sorted_keys, order, level, n, depth, hint=-1):
    """The Z-order position of the leaf holding the finest cell of key ``ck``,
    or -1 if none of the (possibly partial) leaf set does.

    With a ``hint`` (a position in ``sorted_keys`` near the answer) the search
    gallops out from it: a face neighbour is usually a few positions away in
    Z-order, so this costs O(log distance) instead of O(log L) cache misses.
    """
    N = sorted_keys.shape[0]
    if 0 <= hint < N:
        if sorted_keys[hint] <= ck:        # answer at or after hint
            lo, step = hint, 1
            hi = hint + 1
            while hi < N and sorted_keys[hi] <= ck:
                lo = hi
                hi = hint + 2 * step
                step *= 2
            hi = min(hi, N)
            lo += 1
        else:                              # answer before hint
            hi, step = hint, 1
            lo = hint - 1
            while lo >= 0 and sorted_keys[lo] > ck:
                hi = lo
                lo = hint - 2 * step
                step *= 2
            lo = max(lo, -1) + 1
    else:
        lo, hi = 0, N
    while lo < hi:                         # first position with key > ck
        mid = (lo + hi) >> 1
        if sorted_keys[mid] <= ck:
            lo = mid + 1
        else:
            hi = mid
    pos = lo - 1
    if pos < 0:
        return -1
    span = np.uint64(1) << np.uint64(n * (depth - np.int64(level[order[pos]])))
    if ck - sorted_keys[pos] >= span:      # a gap of a partial leaf set
        return -1
    return pos


@jit
def face_key(coords, level, i, f, depth, periodic, cell):
    """``(inside, key)``: the Morton key of the finest cell across face ``f``
    (axis ``f // 2``, low side if even) of leaf ``i`` at the face's lowest
    corner, wrapped on a periodic axis; ``inside`` False at a domain edge."""
    n = coords.shape[1]
    top = np.int64(1) << depth
    s = depth - np.int64(level[i])
    for d in range(n):
        cell[d] = np.int64(coords[i, d]) << s
    axis = f // 2
    v = cell[axis] - 1 if f % 2 == 0 else cell[axis] + (np.int64(1) << s)
    if v < 0 or v >= top:
        if not periodic[axis]:
            return False, np.uint64(0)
        v = v % top
    cell[axis] = v
    return True, _morton(cell, n, depth)


@jit
def face_neighbour(coords, level, i, f, depth, periodic, sorted_keys, order, cell, hint=-1):
    """The leaf across face ``f`` (axis ``f // 2``, low side if even) of leaf
    ``i`` at the face's lowest corner (:func:`face_key`), or -1 (domain edge,
    or a gap)."""
    inside, ck = face_key(coords, level, i, f, depth, periodic, cell)
    if not inside:
        return -1
    pos = locate_pos(ck, sorted_keys, order, level, coords.shape[1], depth, hint)
    if pos < 0 or order[pos] == i:
        return -1
    return order[pos]


@jit
def find_root(parent, i):
    """Union-find root of ``i`` (path halving)."""
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@pjit
def _face_rows(coords, level, rows, hints, depth, periodic, sorted_keys, order, out):
    """The leaf across each face of each leaf of ``rows`` (-1: none) into
    ``out`` (R, 2n), by :func:`face_neighbour`.

    ``hints[r]`` is the position of ``rows[r]`` in the Z-order: each search
    gallops out from it (:func:`locate_pos`). Parallel over blocks of rows."""
    n = coords.shape[1]
    R = rows.shape[0]
    for blk in prange((R + 1023) // 1024):
        cell = np.empty(n, dtype=np.int64)
        for r in range(blk * 1024, min(R, (blk + 1) * 1024)):
            for f in range(2 * n):
                out[r, f] = face_neighbour(coords, level, rows[r], f, depth, periodic,
                                           sorted_keys, order, cell, hints[r])


@jit
def _off_axis_equal(coords, level, i, j, a, depth):
    """Whether leaves ``i`` and ``j`` have the same lowest finest cell off axis ``a``."""
    si = depth - np.int64(level[i])
    sj = depth - np.int64(level[j])
    for d in range(coords.shape[1]):
        if d != a and (np.int64(coords[i, d]) << si) != (np.int64(coords[j, d]) << sj):
            return False
    return True


@pjit
def _all_faces(coords, level, depth, periodic, sorted_keys, order, out):
    """:func:`face_table` of every leaf, with about half the searches.

    1. The high face of each leaf, searched (leaves in Z-order). The search
       gallops from the leaf's own position or from the last far neighbour
       found on that face, whichever has the nearer key: a leaf whose face
       crosses its parent's finds its neighbour far away in Z-order, near
       where the previous such leaf found its own (on the paper's 3D
       workspace at depth 9: step 1 on one thread 2.36 -> 1.47 s, the whole
       table on two 1.18 -> 1.02 s; starting always from the previous
       neighbour was 8 % slower than always from the leaf itself).
    2. A leaf ``k`` whose high-face neighbour ``j`` is not finer than itself and
       has ``k``'s lowest corner off the axis is ``j``'s low-face neighbour:
       ``k`` holds the cell just below ``j``'s lowest corner. That cell lies in
       one leaf, so each slot is written once.
    3. A low face still open: its neighbour is coarser (or there is none).
       A coarser leaf is possible only where the leaf's coordinate on the axis
       is even: at an odd one the cell below lies in the leaf's own parent,
       whose leaves are not coarser. So search at even coordinates, -1 at odd.
    Searching every face instead (:func:`_face_rows`) gives the same table
    (a test checks); this skips the low-face searches of leaves whose lower
    neighbour is as fine or finer, most of them.
    """
    n = coords.shape[1]
    L = order.shape[0]
    nblk = (L + 1023) // 1024
    for blk in prange(nblk):
        cell = np.empty(n, dtype=np.int64)
        far = np.full(n, blk * 1024, dtype=np.int64)
        for p in range(blk * 1024, min(L, (blk + 1) * 1024)):
            i = order[p]
            for a in range(n):
                out[i, 2 * a] = -2
                inside, ck = face_key(coords, level, i, 2 * a + 1, depth, periodic, cell)
                if not inside:
                    out[i, 2 * a + 1] = -1
                    continue
                # start from the leaf itself or from the last far neighbour on
                # this face, whichever key is nearer (step 1 above)
                h = far[a]
                dp = ck - sorted_keys[p] if ck >= sorted_keys[p] else sorted_keys[p] - ck
                dh = ck - sorted_keys[h] if ck >= sorted_keys[h] else sorted_keys[h] - ck
                q = locate_pos(ck, sorted_keys, order, level, n, depth, h if dh < dp else p)
                out[i, 2 * a + 1] = -1 if q < 0 or order[q] == i else order[q]
                if q >= 0 and (dh < dp or q - p > 64):
                    far[a] = q
    for blk in prange(nblk):
        for p in range(blk * 1024, min(L, (blk + 1) * 1024)):
            k = order[p]
            for a in range(n):
                j = out[k, 2 * a + 1]
                if j >= 0 and level[j] <= level[k] and _off_axis_equal(coords, level, k, j,
                                                                        a, depth):
                    out[j, 2 * a] = k
    for blk in prange(nblk):
        cell = np.empty(n, dtype=np.int64)
        for p in range(blk * 1024, min(L, (blk + 1) * 1024)):
            i = order[p]
            for a in range(n):
                if out[i, 2 * a] == -2:
                    if coords[i, a] % 2 == 0:
                        out[i, 2 * a] = face_neighbour(coords, level, i, 2 * a, depth,
                                                       periodic, sorted_keys, order, cell, p)
                    else:
                        out[i, 2 * a] = -1


def face_table(level, coords, depth, periodic, index=None, positions=None):
    """The leaf across each face of leaves (:func:`face_neighbour`): the
    adjacency as a table, int32 where leaf numbers fit (2n x 4 bytes a leaf).

    Parameters
    ----------
    level, coords, depth, periodic
        As :func:`label_components`.
    index : tuple, optional
        ``sorted_leaf_keys(level, coords, depth)`` if already computed.
    positions : (R,) int array, optional
        Z-order positions of the leaves wanted (their leaves are
        ``index[1][positions]``); default every leaf, rows in leaf order
        (:func:`_all_faces`, which needs about half the searches).

    Returns
    -------
    (R, 2n) int array
        Row ``r``, column ``f``: the leaf across face ``f`` (axis ``f // 2``,
        low side if even) of the r-th leaf wanted, -1 for none (a domain edge or
        a gap of a partial leaf set). A finer neighbour is not in a leaf's row
        (the search stops at the face's lowest corner): it finds the leaf from
        its side, so the rows of all leaves hold every adjacent pair.

    Examples
    --------
    Four leaves of a 2 x 2 grid, ``(x, y)`` in cells; leaf 1 is at x = 1:

    >>> import numpy as np
    >>> lev = np.array([1, 1, 1, 1]); xy = np.array([[0, 0], [1, 0], [0, 1], [1, 1]])
    >>> face_table(lev, xy, 1, (False, False))[1]        # -x, +x, -y, +y
    array([ 0, -1, -1,  3], dtype=int32)
    """
    level = np.ascontiguousarray(level)
    coords = np.ascontiguousarray(coords)
    sk, order = sorted_leaf_keys(level, coords, depth) if index is None else index
    dtype = np.int32 if level.shape[0] < 2**31 else np.int64
    per = np.asarray(periodic, dtype=np.bool_)
    if positions is None:
        out = np.empty((level.shape[0], 2 * coords.shape[1]), dtype=dtype)
        _all_faces(coords, level, depth, per, sk, order, out)
        return out
    hints = np.asarray(positions, dtype=np.int64)
    rows = order[hints]
    out = np.empty((rows.size, 2 * coords.shape[1]), dtype=dtype)
    _face_rows(coords, level, rows, hints, depth, per, sk, order, out)
    return out


@jit
def _union_rows(rows, nbr, key, parent):
    """Union of each leaf of ``rows`` with the leaves of its row of ``nbr``
    that have its key (>= 0); empty ``rows``: row ``r`` is leaf ``r`` (a whole
    :func:`face_table`)."""
    whole = rows.shape[0] == 0
    for r in range(nbr.shape[0]):
        i = r if whole else rows[r]
        if key[i] < 0:
            continue
        for f in range(nbr.shape[1]):
            j = nbr[r, f]
            if j < 0 or key[j] != key[i]:
                continue
            a = find_root(parent, i)
            b = find_root(parent, j)
            if a != b:
                if a < b:
                    parent[b] = a
                else:
                    parent[a] = b


#: leaves whose neighbours are searched at once (in parallel) before their
#: union when no table is given: 2n int32 per leaf of a chunk, 24 MiB in 3D
UNION_CHUNK = 1 << 20


def _union_equal_keys(level, coords, key, depth, periodic, index, parent):
    """Union of face-adjacent leaves of equal key without a whole table: the
    neighbours of the leaves with a key, a chunk of Z-order at a time
    (:func:`face_table`), joined serially (the union-find is the cheap part)."""
    order = index[1]
    for p0 in range(0, level.shape[0], UNION_CHUNK):
        pos = np.arange(p0, min(p0 + UNION_CHUNK, level.shape[0]))
        pos = pos[key[order[pos]] >= 0]
        nbr = face_table(level, coords, depth, periodic, index, pos)
        _union_rows(order[pos], nbr, key, parent)


@jit
def _number_roots(parent, key, out):
    """Component number of each leaf (0, 1, ... in order of first leaf), -1 off."""
    L = parent.shape[0]
    nxt = 0
    for i in range(L):                     # roots are the smallest index of a set
        if key[i] < 0:
            out[i] = -1
        elif parent[i] == i:
            out[i] = nxt
            nxt += 1
    for i in range(L):
        if key[i] >= 0 and parent[i] != i:
            out[i] = out[find_root(parent, i)]
    return nxt


@jit
def component_keys(key, comp):
    """``(ckey, size)``: the key and the number of leaves of each component
    number of ``comp`` (leaves with ``key < 0`` take no part; a number no leaf
    has gets key -1)."""
    k = 0
    for i in range(key.shape[0]):
        if key[i] >= 0 and comp[i] >= k:
            k = comp[i] + 1
    ckey = np.full(k, -1, dtype=np.int64)
    size = np.zeros(k, dtype=np.int64)
    for i in range(key.shape[0]):
        if key[i] >= 0:
            ckey[comp[i]] = key[i]         # a component has one key
            size[comp[i]] += 1
    return ckey, size


def sorted_leaf_keys(level, coords, depth):
    """(sorted Morton keys, order) of a leaf set, the search structure of
    :func:`locate_pos` and :func:`face_neighbour`."""
    keys = _leaf_keys(coords, level, depth)
    # keys are distinct, so every sort gives this order; the stable sort
    # (radix/timsort) takes about 0.6 of the default quicksort's time on a
    # subdivision's leaves, which come in runs of ascending keys
    order = np.argsort(keys, kind="stable")
    return keys[order], order


def label_components(level, coords, key, depth, periodic, index=None, table=None):
    """Connected components of face-adjacent leaves with equal ``key >= 0``.

    The same adjacency as :func:`leaf_graph` (faces of positive measure,
    periodic axes wrapped), for a leaf set that need not cover the domain
    (a partial set's gaps separate). No edge list is built.

    Parameters
    ----------
    level : (L,) int array
    coords : (L, n) int array
        Leaf coordinates at their level.
    key : (L,) int array
        Leaves with ``key < 0`` take no part.
    depth : int
        Finest level (at least ``level.max()``).
    periodic : sequence of bool
    index : tuple, optional
        ``sorted_leaf_keys(level, coords, depth)`` if already computed.
    table : (L, 2n) int array, optional
        :func:`face_table` of every leaf, if already computed (then ``index``
        is not used); without it the neighbours are searched a chunk at a
        time and not kept.

    Returns
    -------
    comp : (L,) int64 array
        Component number of each leaf (``0 .. k-1``, numbered by their first
        leaf), -1 where ``key < 0``.
    k : int
        Number of components.

    Examples
    --------
    >>> import numpy as np
    >>> lev = np.array([1, 1, 1, 1]); xy = np.array([[0, 0], [1, 0], [0, 1], [1, 1]])
    >>> label_components(lev, xy, np.array([5, 5, 7, 5]), 1, (False, False))[0]
    array([0, 0, 1, 0])
    """
    level = np.ascontiguousarray(level)
    coords = np.ascontiguousarray(coords)
    key = np.ascontiguousarray(key, dtype=np.int64)
    parent = np.arange(level.shape[0], dtype=np.int32 if level.shape[0] < 2**31 else np.int64)
    if table is not None:
        _union_rows(np.zeros(0, dtype=np.int64), table, key, parent)
    else:
        index = sorted_leaf_keys(level, coords, depth) if index is None else index
        _union_equal_keys(level, coords, key, depth, periodic, index, parent)
    comp = np.empty(level.shape[0], dtype=np.int64)
    k = _number_roots(parent, key, comp)
    return comp, int(k)

"""Adaptive 2^n-tree subdivision (quadtree for slices, octree for 3D spaces).

The tree is built level by level over flat arrays: the boxes of a level are
an ``(N, n)`` array of integer coordinates, classified by one parallel Numba
kernel (``octree.labels._classify``); boxes that are uniform (and at least
``min_depth`` deep) or at ``depth`` become leaves, the others are split into
their 2^n children by array arithmetic. No Python code runs per box. Only the
leaves are kept (pynndescent's flat-tree idea): level, coordinates, label.
"""
from __future__ import annotations

import os
import sys
import time

import numpy as np
from numba import prange

from certify.algebra import slice_bank
from certify.boxes import box_kernels
from certify.errors import InputError
from certify.geometry import Geometry
from certify.intervals import require_nearest
from certify.jit import pjit
from certify.labels import FULL
from certify.maps import fibre_kernels

from .labels import classify_boxes, leaf_codes
from .maps import Map
from .spaces import Region, make_region

#: deepest level allowed: Morton keys of the region graph use 63 bits
MAX_DEPTH = {2: 30, 3: 20}
#: bytes held per box of a level while it is classified and split
BYTES_PER_BOX = 64
#: leaves of a boundary-dominated map are about C * 2**((n-1) * depth); C
#: measured on the paper's maps is below 8 (2D) and 40 (3D); 64 is the margin
#: used to refuse a depth up front
BOUNDARY_CONSTANT = 64


def available_memory() -> int:
    """Bytes of physical memory available now (Linux), or 8 GiB if unknown."""
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return 8 << 30


def check_depth(ndim: int, depth: int, min_depth: int, memory: bool = True) -> None:
    """Refuse depths that cannot be represented or (with ``memory``) whose map
    would not fit in memory (:func:`octree.refine.refine` estimates its own)."""
    if not isinstance(depth, (int, np.integer)) or depth < 0:
        raise InputError(f"depth must be a whole number >= 0, got {depth!r}")
    if min_depth < 0 or min_depth > depth:
        raise InputError(f"min depth {min_depth} must lie in [0, depth={depth}]")
    if depth > MAX_DEPTH[ndim]:
        raise InputError(f"depth {depth} is too deep for a {ndim}D map "
                         f"(at most {MAX_DEPTH[ndim]}); try --depth 12")
    if not memory:
        return
    estimate = BOUNDARY_CONSTANT * 2.0 ** ((ndim - 1) * depth) * 2 ** ndim * BYTES_PER_BOX
    full = 2.0 ** (ndim * min_depth) * BYTES_PER_BOX
    need = max(min(estimate, 2.0 ** (ndim * depth) * BYTES_PER_BOX), full)
    have = available_memory()
    if need > have:
        raise InputError(f"depth {depth} would need about {need / 2**30:.1f} GiB for its "
                         f"boxes and {have / 2**30:.1f} GiB is available; use a smaller "
                         "--depth")


#: boxes classified per kernel call while a progress bar is shown: the bar moves
#: within a level (the last levels hold most of the work), and a call of 2**16
#: boxes still fills both cores
CHUNK = 1 << 16


def progress(total, quiet, desc, unit="level"):
    """A tqdm bar of ``total`` units on stderr, or None (quiet, or not a terminal)."""
    if quiet or not sys.stderr.isatty():
        return None
    from tqdm import tqdm
    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, leave=False,
                unit_scale=unit != "level", dynamic_ncols=True)


class Steps:
    """Progress of a few named steps on a terminal, e.g. the region building
    after a map (leaf graph, regions, aspects), which has no finer measure.

    Use as ``with Steps(3, quiet, "regions") as step: step("leaf graph"); ...``:
    each call starts a step (and ends the one before). The line shows the step's name and a
    clock that a thread refreshes twice a second (the steps are single
    library calls that report nothing while they run); it appears only when
    the steps last longer than half a second, and never when ``quiet`` or
    when stderr is not a terminal.
    """

    def __init__(self, total: int, quiet: bool, desc: str):
        self.total, self.quiet, self.desc = total, quiet, desc
        self.bar = None

    def __enter__(self):
        import threading
        if not self.quiet and sys.stderr.isatty():
            from tqdm import tqdm
            # no rate or ETA: the steps differ too much in length for one
            self.bar = tqdm(total=self.total, desc=self.desc, file=sys.stderr, leave=False,
                            delay=0.5, dynamic_ncols=True,
                            bar_format="{desc}: step {n_fmt}/{total_fmt}{postfix} "
                                       "[{elapsed}]")
            self._stop = threading.Event()
            self._tick = threading.Thread(target=self._refresh, daemon=True)
            self._tick.start()
        return self

    def _refresh(self):
        while not self._stop.wait(0.5):
            self.bar.refresh()

    def __call__(self, name: str) -> None:
        if self.bar is None:
            return
        # n counts the step now running: "step 1/3, leaf graph"
        self.bar.set_postfix_str(name, refresh=False)
        self.bar.update(1)

    def __exit__(self, *exc):
        if self.bar is not None:
            self._stop.set()
            self._tick.join()
            self.bar.close()
        return False


def kernels_cold(*dispatchers) -> bool:
    """Whether calling these Numba kernels will compile one first.

    A kernel is warm when it is compiled in this process (``signatures``) or
    its cache index is on disk (``cache=True``, :mod:`certify.jit`): Numba
    loads the machine code from the cache then, in well under a second. The
    index file is the cheapest sign (no compile, no unpickling); it misses
    only a call with argument types the cache does not hold, which the
    kernels here never see (their types are fixed). The path comes from
    Numba's ``_cache`` attribute: with another Numba that lacks it, say
    "warm" rather than guess.
    """
    for d in dispatchers:
        if getattr(d, "signatures", None):
            continue
        try:
            index = d._cache._cache_file._index_path
        except AttributeError:
            continue
        if not os.path.exists(index):
            return True
    return False


_announced = False


def announce_compile(dispatchers, quiet: bool) -> None:
    """Say on stderr, once per process, that kernels compile now (cold cache)."""
    global _announced
    if not quiet and not _announced and kernels_cold(*dispatchers):
        _announced = True
        sys.stderr.write("udom: compiling kernels (once; later runs load them from the "
                         "cache)...\n")
        sys.stderr.flush()


def estimated_boxes(done: int, next_boxes: int, levels_left: int, n: int) -> int:
    """Boxes a subdivision will classify in all: those done, and a projection.

    Past the first levels only the boxes on the boundary (a hypersurface) are
    split, so each level holds about ``2**(n - 1)`` times the boxes of the
    one above (``next_boxes`` is the level about to be classified).
    """
    r = 2 ** (n - 1)
    return done + next_boxes * sum(r ** k for k in range(max(levels_left, 0)))


def children(coords, keep=None) -> np.ndarray:
    """The 2^n children of boxes ``(N, n)`` one level down, box by box (child
    ``c`` of a box adds bit ``d`` of ``c`` on axis ``d``); with ``keep``, of
    the boxes where it is true only (one parallel pass: the mask's copy of
    the boxes and the broadcast sum took 0.7 s of a 3D depth-9 map)."""
    coords = np.ascontiguousarray(coords, dtype=np.int64)
    keep = np.ones(coords.shape[0], dtype=np.bool_) if keep is None else \
        np.ascontiguousarray(keep, dtype=np.bool_)
    pos = np.cumsum(keep) - keep                 # rank of each kept box
    out = np.empty((int(keep.sum()) * 2 ** coords.shape[1], coords.shape[1]), dtype=np.int64)
    _children(coords, keep, pos, out)
    return out


@pjit
def _children(coords, keep, pos, out):
    n = coords.shape[1]
    k = 2 ** n
    for i in prange(coords.shape[0]):
        if not keep[i]:
            continue
        base = pos[i] * k
        for c in range(k):
            for d in range(n):
                out[base + c, d] = 2 * coords[i, d] + ((c >> d) & 1)


def label_leaves(region: Region, g, boxes, level: int, uniform, k_seen: int):
    """(label, seen) of leaf boxes of one level.

    A uniform box takes the label of its centre, any other -1; ``seen`` holds
    the centre's label first and, for a box that is not uniform, the distinct
    labels of its centre and corners (``octree.labels._leaf_codes``), -1 padded.
    """
    seen = np.empty((boxes.shape[0], k_seen), dtype=np.int16)
    leaf_codes(boxes, level, region.lo, region.hi, region.axis_index, region.fixed,
                region.space, g, np.ascontiguousarray(uniform), seen)
    label = np.where(uniform, seen[:, 0], -1).astype(np.int16)
    return label, seen


def subdivide(region: Region, depth: int, min_depth: int, full: int, classify, label,
              quiet: bool = True, desc: str = "map"):
    """The level-by-level subdivision, for any box test.

    ``classify(boxes, level) -> proven bits`` and ``label(boxes, level,
    uniform, k_seen) -> (label, seen)`` (see :func:`label_leaves`) are the
    test and the labelling; a box whose bits equal ``full`` (and at least
    ``min_depth`` deep) or at ``depth`` becomes a leaf. Returns the leaf
    arrays (level, coords, label, proven, seen) and the seconds taken. Refuses
    a process that does not round to nearest (the box tests' enclosures assume
    it: :func:`certify.intervals.require_nearest`).
    """
    require_nearest()
    n = region.ndim
    t0 = time.perf_counter()
    boxes = np.zeros((1, n), dtype=np.int64)
    out = {k: [] for k in ("level", "coords", "label", "proven", "seen")}
    k_seen = 2 ** n + 1
    # the bar counts boxes classified, the unit of work (the time per box is
    # about constant): counting levels would sit near the end for most of the
    # run, since the deepest levels hold most of the boxes
    # The bar starts after level 0 (one box): the first kernel call loads the
    # kernels from the cache (or compiles them) and would spoil the rate and ETA.
    show = not quiet and sys.stderr.isatty()
    bar = None
    done, total = 0, estimated_boxes(0, 1, depth + 1, n)
    try:
        for level in range(depth + 1):
            m = boxes.shape[0]
            if show and bar is None and level > 0:
                bar = progress(total, False, desc, unit="box")
                bar.update(done)
            if bar is None:
                proven = classify(boxes, level)
            else:
                proven = np.empty(m, dtype=np.uint8)
                for a in range(0, m, CHUNK):
                    proven[a:a + CHUNK] = classify(boxes[a:a + CHUNK], level)
                    bar.update(min(CHUNK, m - a))
            done += m
            uniform = proven == full
            leaf = uniform if level >= min_depth else np.zeros(m, dtype=bool)
            if level == depth:
                leaf = np.ones(m, dtype=bool)
            if leaf.any():
                lb = boxes if level == depth else boxes[leaf]
                lab, seen = label(lb, level, uniform[leaf], k_seen)
                out["level"].append(np.full(lb.shape[0], level, dtype=np.int8))
                out["coords"].append(lb)
                out["label"].append(lab)
                out["proven"].append(proven[leaf])
                out["seen"].append(seen)
            n_split = m - int(np.count_nonzero(leaf))
            total = estimated_boxes(done, n_split * 2 ** n, depth - level, n)
            if bar is not None:
                bar.total = total
                bar.set_postfix(level=level, leaves=sum(len(v) for v in out["level"]))
            if n_split == 0:
                break
            need = n_split * 2 ** n * BYTES_PER_BOX
            if need > available_memory():
                raise InputError(f"level {level + 1} needs {need / 2**30:.1f} GiB; use a "
                                 "smaller --depth")
            boxes = children(boxes, ~leaf)
    finally:
        if bar is not None:
            bar.close()
    return {k: np.concatenate(v) if v else None for k, v in out.items()}, \
        time.perf_counter() - t0


def box_test(region: Region, geom: Geometry):
    """``(classify, label, full)``: the RPR-2PRR's box test of a region, as
    :func:`subdivide` takes it (the one of :func:`build_map`; for any
    mechanism, :meth:`octree.generic.Pipeline.box_test`).

    ``classify(boxes, level)`` gives the proven bits of each box
    (:func:`octree.labels._classify`: the certifier's box test,
    :func:`certify.maps.box_signs_block`, with the fibre test of
    :func:`certify.maps.fibre_kernels` on joint boxes), ``label`` is
    :func:`label_leaves`, ``full`` the bits of a uniform box.
    """
    kb = box_kernels(slice_bank(region.space, region.slice_text, geom), region.space)
    g = geom.as_array()
    fk = fibre_kernels(geom)

    def classify(boxes, level):
        proven = np.empty(boxes.shape[0], dtype=np.uint8)
        classify_boxes(boxes, level, region.lo, region.hi, region.axis_index, region.fixed,
                  region.space, g, kb, *fk, proven)
        return proven

    def label(boxes, level, uniform, k_seen):
        return label_leaves(region, g, boxes, level, uniform, k_seen)

    return classify, label, FULL[region.space]


def build_map(space, slice_text=None, *, geom: Geometry | None = None, depth: int = 10,
              min_depth: int | None = None, quiet: bool = True) -> Map:
    """Subdivide a space or slice and label its leaves.

    Parameters
    ----------
    space : "workspace" or "joint" (or a :class:`Region`)
    slice_text : str, optional
        ``"y=0.5"``, ``"alpha2=asin(1/6)"``...; ``None`` maps the 3D space.
    geom : Geometry, optional
        Paper geometry by default.
    depth : int
        Maximum level; boundary leaves have side ``(hi - lo) / 2**depth``.
    min_depth : int, optional
        No leaf is accepted above this level (default ``min(4, depth)``): it
        keeps the first, coarse boxes from being accepted on an interval
        bound that is only just decisive.
    quiet : bool
        No progress bar (it is also off when stderr is not a terminal).

    Returns
    -------
    Map
    """
    geom = geom or Geometry()
    region = space if isinstance(space, Region) else make_region(space, slice_text, geom)
    n = region.ndim
    if min_depth is None:
        min_depth = min(4, depth)
    check_depth(n, depth, min_depth)
    announce_compile((classify_boxes, leaf_codes), quiet)
    classify, label, full = box_test(region, geom)
    cat, seconds = subdivide(region, depth, min_depth, full, classify, label,
                             quiet, f"{region.space_name} map")
    return Map(region=region, geom=geom, depth=depth, min_depth=min_depth,
               level=cat["level"], coords=cat["coords"], label=cat["label"],
               proven=cat["proven"], seen=cat["seen"], seconds=seconds)

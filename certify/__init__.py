"""Rigorous checks of the maps (interval arithmetic with outward rounding).

The entry points, importable from here (``from certify import certify_map``):

* :class:`Interval` and :func:`sqr`, :func:`sqrt`, :func:`pown`, :func:`sin`,
  :func:`cos`, :func:`possibly_lt`: IEEE 1788-2015 bare intervals, tightest
  (:mod:`certify.interval`, :mod:`certify.tight`);
* :func:`certify_map` (:class:`Certificate`): prove or refute every leaf of a
  map; :class:`MechanismProver` is its prover for a map of any mechanism;
* :func:`find_cusps`: the certified cusp points of a joint slice of any
  mechanism (triple roots of its derived DKP); :func:`find_cusps_rpr2prr`: the
  RPR-2PRR's own search (Krawczyk on the paper's system, ``udom cusps``);
* :func:`certify_path` (RPR-2PRR: S_P and S_C along a path of a workspace
  slice) and :func:`certify_path_mechanism` (det A of any mechanism);
* :func:`verify_paper`: the paper's printed polynomials checked exactly
  against their derivation (``udom verify-paper``, docs/model.md);
* :func:`load` (a :class:`Mechanism`: built-in name or ``.toml`` file) and
  :func:`derive_mechanism` (its exact :class:`Derivation`; :func:`certify.derive.derive`);
* :class:`Geometry` (the RPR-2PRR's p = (l2, l3, a, b)), :func:`parse_value`
  (safe expressions such as ``pi-asin(1/6)``), :class:`InputError`.

They are imported on first use (:mod:`certify.lazy`): ``import certify`` does
not load Numba. The rest, one module each: :mod:`certify.jit` (Numba options),
:mod:`certify.errors`, :mod:`certify.expressions`, :mod:`certify.angles` (the
one wrap of an angle into ``[-pi, pi)``), :mod:`certify.geometry`,
:mod:`certify.algebra` (exact polynomials S_P, S_C, eq. 11, derived with
python-flint), :mod:`certify.boxes` (signs over boxes, shared with the fast
map), :mod:`certify.labels` (label codes, proven bits),
:mod:`certify.adjacency` (face adjacency of leaves), :mod:`certify.exact`
(rational points, exact root counts, slice enclosures), :mod:`certify.maps`
(leaf certificates), :mod:`certify.cusps` (Krawczyk), :mod:`certify.paths`
(path crossings), :mod:`certify.lift` (certified loop lifts) and
:mod:`certify.paper`; for any mechanism :mod:`certify.mechanism`
(descriptions), :mod:`certify.derive` (exact derivation), :mod:`certify.fibre`
(box tests), :mod:`certify.generic_maps` and :mod:`certify.generic_exact`
(certified maps), :mod:`certify.krawczyk`, :mod:`certify.triple` (cusps) and
:mod:`certify.continuation` (loop lifts).

This package is the bottom layer: it never imports :mod:`octree` (a test in
``tests/test_layering.py`` walks the AST), and :mod:`octree` uses only its public
names.

Examples
--------
>>> import certify
>>> certify.Interval(1, 2) + 1
Interval(2.0, 3.0)
>>> certify.load("fivebar").name
'fivebar'
"""
from .lazy import attach

_EXPORTS = {
    "Interval": ".interval.Interval", "cos": ".interval.cos", "pown": ".interval.pown",
    "possibly_lt": ".interval.possibly_lt", "sin": ".interval.sin", "sqr": ".interval.sqr",
    "sqrt": ".interval.sqrt",
    "InputError": ".errors.InputError", "Geometry": ".geometry.Geometry",
    "parse_value": ".expressions.parse_value",
    "Mechanism": ".mechanism.Mechanism", "load": ".mechanism.load",
    "derive_mechanism": ".derive.derive", "Derivation": ".derive.Derivation",
    "certify_map": ".maps.certify_map", "Certificate": ".maps.Certificate",
    "MechanismProver": ".generic_maps.MechanismProver",
    "find_cusps": ".triple.find_cusps", "find_cusps_rpr2prr": ".cusps.find_cusps",
    "certify_path": ".paths.certify_path",
    "certify_path_mechanism": ".paths.certify_path_mechanism",
    "verify_paper": ".paper.verify_paper",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = attach(__name__, _EXPORTS)

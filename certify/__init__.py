"""Rigorous checks of the maps (interval arithmetic with outward rounding).

Public names: :class:`Interval` and the functions :func:`sqr`, :func:`sqrt`,
:func:`pown`, :func:`sin`, :func:`cos` (IEEE 1788 bare intervals over the
Numba kernels of :mod:`certify.intervals`). The rest, one module each:
:mod:`certify.boxes` (signs over boxes, shared with the fast map),
:mod:`certify.exact` (rational points, exact root counts, slice enclosures),
:mod:`certify.maps` (leaf certificates, ``--refine``), :mod:`certify.cusps`
(Krawczyk), :mod:`certify.paths` (path crossings), :mod:`certify.lift`
(certified loop lifts) and :mod:`certify.paper` (the paper's polynomials,
checked exactly).

This package must never import :mod:`octree` at module level: the fast map
uses :mod:`certify.intervals` and :mod:`certify._jit`.
"""
from .interval import Interval, cos, pown, possibly_lt, sin, sqr, sqrt

__all__ = ["Interval", "cos", "pown", "possibly_lt", "sin", "sqr", "sqrt"]

"""Rigorous checks of the maps (interval arithmetic with outward rounding).

Public names: :class:`Interval` and the functions :func:`sqr`, :func:`sqrt`,
:func:`pown`, :func:`sin`, :func:`cos` (IEEE 1788 bare intervals over the
Numba kernels of :mod:`certify.intervals`). The map certificate, the cusp
certificate, the path certificate and the exact checks of the paper live in
:mod:`certify.maps`, :mod:`certify.cusps`, :mod:`certify.paths` and
:mod:`certify.paper`.

This package must never import :mod:`octree` at module level: the fast map
uses :mod:`certify.intervals` and :mod:`certify._jit`.
"""
from .interval import Interval, cos, pown, possibly_lt, sin, sqr, sqrt

__all__ = ["Interval", "cos", "pown", "possibly_lt", "sin", "sqr", "sqrt"]

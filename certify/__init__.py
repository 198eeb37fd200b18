"""Rigorous checks of the maps (interval arithmetic with outward rounding).

This package must never import :mod:`octree` at module level: the fast map
uses :mod:`certify.intervals` and :mod:`certify._jit`.
"""

"""The two spaces, their domains and 2D slices (paper IV.A, IV.C; docs/model.md)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from certify.boxes import ANGLES, COORDS, JOINT, WORKSPACE
from certify.errors import InputError
from certify.expressions import parse_value, split_slice
from certify.geometry import Geometry

SPACES = {"workspace": WORKSPACE, "joint": JOINT}
UNITS = {"x": "length", "y": "length", "phi": "rad",
         "rho1": "length", "alpha2": "rad", "alpha3": "rad"}
# the slice of each space that the paper draws: fixed coordinate -> plane
SLICE_COORD = {WORKSPACE: "y", JOINT: "alpha2"}


def full_domain(space: int, geom: Geometry):
    """Lower and upper bounds of the 3 coordinates of a space.

    Workspace: ``x in [-(l3 + b), l3 + b]`` (``|x + b cos phi| < l3``),
    ``y in [-l2, l2]``, ``phi in [-pi, pi)``. Joint: ``rho1 in [0, rho_max]``
    (:attr:`Geometry.rho_max`), ``alpha2, alpha3 in [-pi, pi)``.
    """
    if space == WORKSPACE:
        return (np.array([-(geom.l3 + geom.b), -geom.l2, -math.pi]),
                np.array([geom.l3 + geom.b, geom.l2, math.pi]))
    return (np.array([0.0, -math.pi, -math.pi]),
            np.array([geom.rho_max, math.pi, math.pi]))


@dataclass(frozen=True)
class Region:
    """A box domain to subdivide: a whole space or a 2D slice of it.

    Attributes
    ----------
    space : int
        :data:`WORKSPACE` or :data:`JOINT`.
    axes : tuple of str
        The subdivided coordinates (3, or 2 for a slice).
    lo, hi : ndarray
        Bounds along ``axes``.
    periodic : tuple of bool
        Angle axes wrap around.
    axis_index : ndarray of int
        Position of each axis among the space's three coordinates.
    fixed : ndarray (3,)
        Full coordinates; the sliced one holds the slice value.
    slice_text : str or None
        The slice as the user wrote it, e.g. ``"y=0.5"``.
    """

    space: int
    axes: tuple
    lo: np.ndarray
    hi: np.ndarray
    periodic: tuple
    axis_index: np.ndarray
    fixed: np.ndarray
    slice_text: str | None = None
    slice_name: str | None = None
    slice_value: float | None = None

    @property
    def ndim(self) -> int:
        return len(self.axes)

    @property
    def space_name(self) -> str:
        return "workspace" if self.space == WORKSPACE else "joint"


def make_region(space, slice_text: str | None, geom: Geometry) -> Region:
    """The domain of ``space`` ("workspace" or "joint"), sliced by ``"name=value"``."""
    if isinstance(space, str):
        if space not in SPACES:
            raise InputError(f"unknown space {space!r}; choose workspace or joint")
        space = SPACES[space]
    coords = COORDS[space]
    lo, hi = full_domain(space, geom)
    fixed = 0.5 * (lo + hi)
    if slice_text is None:
        keep = [0, 1, 2]
        name = value = None
    else:
        name, expr = split_slice(slice_text)
        if name not in coords:
            raise InputError(f"cannot slice the {'workspace' if space == WORKSPACE else 'joint'}"
                             f" space at {name!r}; its coordinates are {', '.join(coords)}")
        j = coords.index(name)
        # angles are periodic: parse_value brings them into [-pi, pi)
        value = parse_value(expr, angle=name in ANGLES)
        if name not in ANGLES and not lo[j] <= value <= hi[j]:
            raise InputError(f"slice {name}={value:g} lies outside the domain "
                             f"[{lo[j]:g}, {hi[j]:g}] of {name}")
        fixed[j] = value
        keep = [k for k in range(3) if k != j]
    axes = tuple(coords[k] for k in keep)
    return Region(space=space, axes=axes, lo=lo[keep].copy(), hi=hi[keep].copy(),
                  periodic=tuple(a in ANGLES for a in axes),
                  axis_index=np.array(keep, dtype=np.int64), fixed=fixed,
                  slice_text=slice_text, slice_name=name, slice_value=value)

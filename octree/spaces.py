"""The two spaces, their domains and 2D slices (paper IV.A, IV.C; MODEL.md)."""
from __future__ import annotations

import ast
import math
import operator
from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .geometry import Geometry
from .labels import JOINT, WORKSPACE

SPACES = {"workspace": WORKSPACE, "joint": JOINT}
COORDS = {WORKSPACE: ("x", "y", "phi"), JOINT: ("rho1", "alpha2", "alpha3")}
UNITS = {"x": "length", "y": "length", "phi": "rad",
         "rho1": "length", "alpha2": "rad", "alpha3": "rad"}
ANGLES = {"phi", "alpha2", "alpha3"}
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


# --- safe expressions for slice values ---------------------------------------
_NAMES = ("sin", "cos", "tan", "asin", "acos", "atan", "sqrt")
_ALIASES = {"arcsin": "asin", "arccos": "acos", "arctan": "atan"}
_BINOPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv, ast.Pow: operator.pow}


def _float_lib():
    return ({n: getattr(math, n) for n in _NAMES}, {"pi": math.pi, "e": math.e}, float)


def _arb_lib():
    import flint
    funcs = {n: getattr(flint.arb, n) for n in ("sin", "cos", "tan", "atan", "sqrt")}
    funcs["asin"] = flint.arb.asin
    funcs["acos"] = flint.arb.acos

    def number(v):
        # a literal as written: 0.1 is the decimal 1/10, not its float
        from fractions import Fraction
        q = Fraction(repr(v)) if isinstance(v, float) else Fraction(v)
        return flint.arb(q.numerator) / q.denominator
    return funcs, {"pi": flint.arb.pi(), "e": flint.arb(1).exp()}, number


def parse_value(text: str, *, exact: bool = False, angle: bool = False):
    """Evaluate a number written as an expression, e.g. ``pi-asin(1/6)``.

    Only numbers, ``pi``, ``e``, + - * / ** and the functions sin, cos, tan,
    asin, acos, atan, sqrt are accepted: the expression is walked as an AST,
    never passed to ``eval``.

    Parameters
    ----------
    exact : bool
        Return an arb ball that contains the exact value (the certifier's
        enclosure of a slice) instead of a float.
    angle : bool
        Bring the value into ``[-pi, pi)``.
    """
    funcs, consts, number = _arb_lib() if exact else _float_lib()
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError:
        raise InputError(f"cannot read the value {text!r}; write a number or an "
                         "expression such as asin(1/6) or pi-asin(1/6)")

    def ev(node):
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) \
                and not isinstance(node.value, bool):
            return number(node.value)
        if isinstance(node, ast.Name) and node.id in consts:
            return consts[node.id]
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = ev(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            return _BINOPS[type(node.op)](ev(node.left), ev(node.right))
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                and len(node.args) == 1 and not node.keywords:
            name = _ALIASES.get(node.func.id, node.func.id)
            if name in funcs:
                return funcs[name](ev(node.args[0]))
        raise InputError(f"{text!r}: only numbers, pi, + - * / ** and "
                         "sin cos tan asin acos atan sqrt are allowed")

    try:
        value = ev(tree)
    except (ValueError, ZeroDivisionError, OverflowError) as exc:
        raise InputError(f"cannot evaluate {text!r}: {exc}")
    if exact:
        if not value.is_finite():
            raise InputError(f"the value {text!r} is not a finite number")
        if angle:
            k = math.floor((float(value.mid()) + math.pi) / (2 * math.pi))
            value = value - 2 * k * consts["pi"]
        return value
    value = float(value)
    if not math.isfinite(value):
        raise InputError(f"the value {text!r} is not a finite number")
    if angle:
        value = (value + math.pi) % (2 * math.pi) - math.pi
    return value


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
        if "=" not in slice_text:
            raise InputError(f"slice {slice_text!r} must be NAME=VALUE, e.g. y=0.5 "
                             "or alpha2=asin(1/6)")
        name, expr = (s.strip() for s in slice_text.split("=", 1))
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

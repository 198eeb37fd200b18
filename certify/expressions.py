"""Safe evaluation of numbers written as expressions, e.g. ``pi-asin(1/6)``,
and the one reader of a slice ``NAME=VALUE`` (:func:`split_slice`).

Slice values and path points are read with :func:`parse_value`: as floats for
the fast map, or as arb balls that contain the exact value for the certifier.
"""
from __future__ import annotations

import ast
import math
import operator
from fractions import Fraction

import flint

from .angles import wrap_angle
from .errors import InputError

_NAMES = ("sin", "cos", "tan", "asin", "acos", "atan", "sqrt")
_ALIASES = {"arcsin": "asin", "arccos": "acos", "arctan": "atan"}
_BINOPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv, ast.Pow: operator.pow}


def split_slice(text: str) -> tuple[str, str]:
    """``"alpha2 = asin(1/6)"`` -> ``("alpha2", "asin(1/6)")``: a slice's
    coordinate and the expression of its value, as written (stripped).

    >>> split_slice("alpha2=pi - asin(1/6)")
    ('alpha2', 'pi - asin(1/6)')

    Raises
    ------
    InputError
        No ``=``, or nothing on one side of it.
    """
    name, eq, expr = (s.strip() for s in str(text).partition("="))
    if not eq or not name or not expr:
        raise InputError(f"slice {text!r} must be NAME=VALUE, e.g. y=0.5 or "
                         "alpha2=asin(1/6)")
    return name, expr


def _float_lib():
    return ({n: getattr(math, n) for n in _NAMES}, {"pi": math.pi, "e": math.e},
            lambda v, written=None: float(v))


def _arb_lib():
    funcs = {n: getattr(flint.arb, n) for n in ("sin", "cos", "tan", "atan", "sqrt")}
    funcs["asin"] = flint.arb.asin
    funcs["acos"] = flint.arb.acos

    def number(v, written=None):
        # a literal as written: 0.1 is the decimal 1/10, not its float, and
        # 17.5000000000000000001 keeps its last digit (Python's float literal,
        # and its repr, would not); ints are exact as they are
        q = None
        if isinstance(v, float) and written is not None:
            try:
                q = Fraction(written.replace("_", ""))
            except ValueError:
                q = None
        if q is None:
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
    source = text.strip()
    try:
        tree = ast.parse(source, mode="eval")
    except SyntaxError:
        raise InputError(f"cannot read the value {text!r}; write a number or an "
                         "expression such as asin(1/6) or pi-asin(1/6)")

    def ev(node):
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) \
                and not isinstance(node.value, bool):
            return number(node.value, ast.get_source_segment(source, node))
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
        value = wrap_angle(value)
    return value

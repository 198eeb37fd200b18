"""A planar parallel mechanism as data: variables, geometry and constraint equations.

A mechanism is what a user writes in a small TOML file (or takes by name from
the built-ins of :mod:`certify.mechanisms`):

.. code-block:: toml

    name = "3rpr"
    description = "3-RPR of Innocenti and Parenti-Castelli (1992)"
    [params]                       # rational defaults, written exactly
    A2x = "15.91"
    d1 = { value = "17.04", kind = "length" }   # a length: must be positive
    [derived]                      # constants computed from params (exact if rational)
    p3x = "(d1^2 + d3^2 - d2^2) / (2*d1)"
    [pose]                         # x, y [, phi]; lengths need a domain
    x = { kind = "length", domain = ["-40", "40"] }
    y = { kind = "length", domain = ["-40", "40"] }
    phi = { kind = "angle" }
    [joints]                       # actuated joints, one per equation
    rho1 = { kind = "length", domain = ["0", "rho_max"] }
    [equations]
    leg1 = "x^2 + y^2 - rho1^2"

TOML is chosen over a Python module (which would have to be executed) and
over YAML (not in the standard library; TOML is, as :mod:`tomllib`). An
equation is a polynomial in the length variables and in ``cos(v)``,
``sin(v)`` of the angle variables; it is read by walking its Python AST
(:func:`parse_polynomial`), never with ``eval``, into a python-flint
polynomial over Q in which each angle ``v`` stands as the two variables
``cos_v`` and ``sin_v`` (with ``cos_v^2 + sin_v^2 = 1`` understood).

Geometry parameters are exact rationals: ``"15.91"`` is 1591/100, not its
float. A ``[derived]`` parameter may use ``sqrt``, ``cos``... of the others;
its value is computed exactly where it is rational (:func:`exact_eval`: + - * /,
integer powers, square roots of rational squares). An irrational value is
replaced by the nearest rational with a denominator of at most 10^12, recorded
in :attr:`Mechanism.rationalised` with a proved bound on its distance to the
value: the mechanism studied is then the one with that rational parameter,
and every certificate says so (:meth:`Mechanism.rational_note`; it is stated
in ``udom mechanisms`` and ``udom derive``).
"""
from __future__ import annotations

import ast
import math
import operator
import tomllib
from dataclasses import dataclass, replace
from fractions import Fraction
from functools import cached_property
from importlib import resources
from pathlib import Path

import flint

from .errors import InputError

LENGTH, ANGLE = "length", "angle"
#: pose variables a planar mechanism may have, in this order
POSE_2DOF = ("x", "y")
POSE_3DOF = ("x", "y", "phi")
BUILTINS = ("rpr2prr", "3rpr", "fivebar")
DEFAULT = "rpr2prr"


def cos_name(v: str) -> str:
    """Ring variable standing for ``cos(v)`` of an angle ``v``."""
    return f"cos_{v}"


def sin_name(v: str) -> str:
    """Ring variable standing for ``sin(v)`` of an angle ``v``."""
    return f"sin_{v}"


def exact_number(text) -> Fraction:
    """A decimal or fraction written as text (or an int/Fraction), exactly.

    >>> exact_number("15.91")
    Fraction(1591, 100)
    >>> exact_number("1/3")
    Fraction(1, 3)
    """
    if isinstance(text, bool):
        raise InputError(f"{text!r} is not a number")
    if isinstance(text, (int, Fraction)):
        return Fraction(text)
    if isinstance(text, float):
        # a TOML float literal: the decimal the user wrote, not the double
        return Fraction(repr(text))
    try:
        return Fraction(str(text).strip())
    except (ValueError, ZeroDivisionError):
        raise InputError(f"{text!r} is not an exact number; write a decimal such as "
                         "15.91 or a fraction such as 1/3")


# --- safe expressions --------------------------------------------------------
_FLOAT_FUNCS = {"sin": math.sin, "cos": math.cos, "tan": math.tan, "asin": math.asin,
                "acos": math.acos, "atan": math.atan, "sqrt": math.sqrt,
                "hypot": math.hypot, "abs": abs, "min": min, "max": max}
_BINOPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv}


def _parse(text: str, what: str):
    if not isinstance(text, str):
        raise InputError(f"{what} must be a string, got {text!r}")
    try:
        return ast.parse(text.replace("^", "**").strip(), mode="eval").body
    except SyntaxError:
        raise InputError(f"cannot read {what} {text!r}: not an expression")


def eval_number(text: str, names: dict, what: str = "the value") -> float:
    """Float value of an expression in numbers, ``pi`` and the given names.

    Functions: sin cos tan asin acos atan sqrt hypot abs min max; operators
    + - * / and ** (``^`` is read as ``**``). Walked as an AST, never
    passed to ``eval``.

    >>> eval_number("hypot(3, 4) + a", {"a": 1})
    6.0
    """
    def ev(node):
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) \
                and not isinstance(node.value, bool):
            return float(node.value)
        if isinstance(node, ast.Name):
            if node.id == "pi":
                return math.pi
            if node.id in names:
                return float(names[node.id])
            raise InputError(f"{what} {text!r}: unknown name {node.id!r}")
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = ev(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            return _BINOPS[type(node.op)](ev(node.left), ev(node.right))
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
            return ev(node.left) ** ev(node.right)
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                and node.func.id in _FLOAT_FUNCS and not node.keywords:
            return float(_FLOAT_FUNCS[node.func.id](*(ev(a) for a in node.args)))
        raise InputError(f"{what} {text!r}: only numbers, names, + - * / ^ and "
                         f"{' '.join(_FLOAT_FUNCS)} are allowed")

    try:
        value = ev(_parse(text, what))
    except (ValueError, ZeroDivisionError, OverflowError, TypeError) as exc:
        raise InputError(f"cannot evaluate {what} {text!r}: {exc}")
    if not math.isfinite(value):
        raise InputError(f"{what} {text!r} is not a finite number")
    return value


def parse_polynomial(text: str, ring, constants: dict, lengths, angles, what="equation"):
    """An expression as an element of ``ring`` (a python-flint ``fmpq_mpoly``).

    Parameters
    ----------
    text : str
        Polynomial in the ``lengths``, in ``cos(v)`` and ``sin(v)`` of the
        ``angles``, and in the ``constants`` (name -> Fraction); ``+ - *``,
        ``/`` by a non-zero constant, ``^`` or ``**`` with a whole exponent.
    ring : fmpq_mpoly_ctx
        Holds a variable per length and ``cos_v``, ``sin_v`` per angle.

    Examples
    --------
    >>> import flint
    >>> R = flint.fmpq_mpoly_ctx.get(("x", "cos_phi", "sin_phi"), "lex")
    >>> parse_polynomial("(x - a*cos(phi))^2", R, {"a": Fraction(1, 2)}, ["x"], ["phi"])
    x^2 - x*cos_phi + 1/4*cos_phi^2
    """
    lengths, angles = set(lengths), set(angles)

    def const(node):
        p = ev(node)
        if not p.is_constant():
            raise InputError(f"{what} {text!r}: a divisor or exponent must be a constant")
        return Fraction(str(p.leading_coefficient() if not p.is_zero() else 0))

    def ev(node):
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) \
                and not isinstance(node.value, bool):
            q = exact_number(node.value)
            return ring.constant(flint.fmpq(q.numerator, q.denominator))
        if isinstance(node, ast.Name):
            if node.id in lengths:
                return ring.gen(ring.variable_to_index(node.id))
            if node.id in constants:
                q = constants[node.id]
                return ring.constant(flint.fmpq(q.numerator, q.denominator))
            if node.id in angles:
                raise InputError(f"{what} {text!r}: the angle {node.id!r} may appear only "
                                 f"as cos({node.id}) or sin({node.id})")
            raise InputError(f"{what} {text!r}: unknown name {node.id!r}")
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = ev(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.BinOp):
            if isinstance(node.op, (ast.Add, ast.Sub, ast.Mult)):
                return _BINOPS[type(node.op)](ev(node.left), ev(node.right))
            if isinstance(node.op, ast.Div):
                d = const(node.right)
                if d == 0:
                    raise InputError(f"{what} {text!r}: division by zero")
                return ev(node.left) * flint.fmpq(d.denominator, d.numerator)
            if isinstance(node.op, ast.Pow):
                e = const(node.right)
                if e.denominator != 1 or e < 0 or e > 64:
                    raise InputError(f"{what} {text!r}: exponents must be whole numbers "
                                     "from 0 to 64")
                return ev(node.left) ** int(e)
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                and node.func.id in ("cos", "sin") and len(node.args) == 1 \
                and not node.keywords:
            arg = node.args[0]
            if not (isinstance(arg, ast.Name) and arg.id in angles):
                raise InputError(f"{what} {text!r}: cos and sin take one angle variable "
                                 f"({', '.join(sorted(angles)) or 'none declared'}); "
                                 "expand sums of angles with the addition formulas")
            name = cos_name(arg.id) if node.func.id == "cos" else sin_name(arg.id)
            return ring.gen(ring.variable_to_index(name))
        raise InputError(f"{what} {text!r}: only numbers, variables, parameters, "
                         "+ - * / ^ and cos/sin of angles are allowed")

    return ev(_parse(text, what))


def reduce_trig(p, angles, lower="sin"):
    """Normal form modulo ``cos_v^2 + sin_v^2 = 1``: no power of ``sin_v`` above 1
    (of ``cos_v`` with ``lower="cos"``).

    >>> import flint
    >>> R = flint.fmpq_mpoly_ctx.get(("cos_phi", "sin_phi"), "lex")
    >>> c, s = R.gens()
    >>> reduce_trig(c * c + s * s, ["phi"])
    1
    """
    R = p.context()
    for v in angles:
        ic, is_ = R.variable_to_index(cos_name(v)), R.variable_to_index(sin_name(v))
        if lower == "cos":
            ic, is_ = is_, ic
        if p.degrees()[is_] < 2:
            continue
        c = R.gen(ic)
        out = R.constant(0)
        for mon, cf in p.terms():
            k = mon[is_]
            rest = R.from_dict({tuple(k % 2 if i == is_ else e for i, e in enumerate(mon)): cf})
            out += rest * (1 - c * c) ** (k // 2)
        p = out
    return p


# --- the description ---------------------------------------------------------
@dataclass(frozen=True)
class Variable:
    """A pose or joint variable.

    Attributes
    ----------
    name : str
    kind : "length" or "angle"
    domain : (str, str) or None
        Bounds as expressions in the parameters (lengths); angles are
        periodic on ``[-pi, pi)`` and take no domain.
    """

    name: str
    kind: str
    domain: tuple | None = None

    @property
    def is_angle(self) -> bool:
        return self.kind == ANGLE


#: bits of the arb balls of :func:`exact_eval` (a derived parameter's bound)
EXACT_PREC = 256


def _exact_sqrt(q: Fraction):
    """The rational square root of ``q``, or None when it is irrational."""
    if q < 0:
        return None
    a, b = math.isqrt(q.numerator), math.isqrt(q.denominator)
    if a * a == q.numerator and b * b == q.denominator:
        return Fraction(a, b)
    return None


def arb_fraction(x) -> Fraction:
    """The exact value of an arb ball's midpoint (a dyadic number)."""
    man, exp = x.mid().man_exp()
    return Fraction(int(man)) * Fraction(2) ** int(exp)


def _up(b: Fraction) -> str:
    """A decimal of two digits at least ``b > 0`` (a bound stays a bound)."""
    if b <= 0:
        return "0"
    e = math.floor(math.log10(float(b)))
    m = math.ceil(b * Fraction(10) ** (1 - e))
    return f"{m // 10}.{m % 10}e{e}"


def exact_eval(text: str, names: dict, what: str = "the value"):
    """``(q, ball)``: an expression's value, exact where it is rational, and an arb ball
    that contains it.

    The same expressions as :func:`eval_number` (numbers, ``pi``, ``e``, the given
    names, + - * / ^ and sin cos tan asin acos atan sqrt hypot abs min max;
    arcsin arccos arctan as aliases). Each literal is read exactly as written
    (``17.5000000000000000001`` is that decimal, not the float 17.5); ``q`` is
    the exact Fraction where every step is rational (+ - * /, an integer
    power, the square root of a rational square, abs, min, max of rationals),
    else None; ``ball`` (``EXACT_PREC`` bits) contains the exact value
    either way. ``names`` maps names to exact values (Fractions).

    >>> exact_eval("sqrt(9/4) + a^2", {"a": Fraction(1, 3)})[0]
    Fraction(29, 18)
    >>> exact_eval("sqrt(2)", {})[0] is None
    True
    """
    tree = _parse(text, what)
    src = text.replace("^", "**").strip()
    aliases = {"arcsin": "asin", "arccos": "acos", "arctan": "atan"}
    arb_funcs = {"sin": flint.arb.sin, "cos": flint.arb.cos, "tan": flint.arb.tan,
                 "asin": flint.arb.asin, "acos": flint.arb.acos, "atan": flint.arb.atan}

    def ball_of(q):
        return flint.arb(q.numerator) / q.denominator

    def ev(node):
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) \
                and not isinstance(node.value, bool):
            # the literal as written, not its float
            q = Fraction(ast.get_source_segment(src, node).replace("_", ""))
            return q, ball_of(q)
        if isinstance(node, ast.Name):
            if node.id == "pi":
                return None, flint.arb.pi()
            if node.id == "e":
                return None, flint.arb(1).exp()
            if node.id in names:
                q = Fraction(names[node.id])
                return q, ball_of(q)
            raise InputError(f"{what} {text!r}: unknown name {node.id!r}")
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            q, b = ev(node.operand)
            if isinstance(node.op, ast.USub):
                return (None if q is None else -q), -b
            return q, b
        if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            (qa, a), (qb, b) = ev(node.left), ev(node.right)
            op = _BINOPS[type(node.op)]
            if isinstance(node.op, ast.Div) and (qb == 0 or b.contains(0) and qb is None):
                raise ZeroDivisionError("division by zero")
            q = op(qa, qb) if qa is not None and qb is not None else None
            return q, op(a, b)
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
            (qa, a), (qb, b) = ev(node.left), ev(node.right)
            if qb is not None and qb.denominator == 1:
                if qa == 0 and qb < 0:
                    raise ZeroDivisionError("0 to a negative power")
                n = int(qb)
                return (None if qa is None else qa ** n), a ** n
            if qb is not None and qb == Fraction(1, 2):
                return ev_sqrt(qa, a)
            return None, a ** b
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                and not node.keywords:
            name = aliases.get(node.func.id, node.func.id)
            args = [ev(a) for a in node.args]
            qs = [q for q, _ in args]
            exact = all(q is not None for q in qs)
            bs = [b for _, b in args]
            if name == "sqrt" and len(args) == 1:
                return ev_sqrt(qs[0], bs[0])
            if name == "hypot" and len(args) == 2:
                sq = (qs[0] ** 2 + qs[1] ** 2) if exact else None
                return ev_sqrt(sq, bs[0] ** 2 + bs[1] ** 2)
            if name == "abs" and len(args) == 1:
                return (abs(qs[0]) if exact else None), abs(bs[0])
            if name in ("min", "max") and args:
                if exact:
                    q = (min if name == "min" else max)(qs)
                    return q, ball_of(q)
                out = bs[0]
                for b in bs[1:]:
                    # min = (a + b - |a - b|) / 2, max = (a + b + |a - b|) / 2
                    d = abs(out - b)
                    out = (out + b - d) / 2 if name == "min" else (out + b + d) / 2
                return None, out
            if name in arb_funcs and len(args) == 1:
                if qs[0] == 0 and name in ("sin", "tan", "asin", "atan"):
                    return Fraction(0), flint.arb(0)
                if qs[0] == 0 and name == "cos":
                    return Fraction(1), flint.arb(1)
                return None, arb_funcs[name](bs[0])
        raise InputError(f"{what} {text!r}: only numbers, names, + - * / ^ and "
                         f"{' '.join(_FLOAT_FUNCS)} are allowed")

    def ev_sqrt(q, b):
        if q is not None and q < 0 or (q is None and b < 0):
            raise ValueError("square root of a negative number")
        r = None if q is None else _exact_sqrt(q)
        return r, (ball_of(r) if r is not None else b.sqrt())

    old = flint.ctx.prec
    flint.ctx.prec = EXACT_PREC
    try:
        q, ball = ev(tree)
    except (ValueError, ZeroDivisionError, OverflowError, TypeError) as exc:
        raise InputError(f"cannot evaluate {what} {text!r}: {exc}")
    finally:
        flint.ctx.prec = old
    if not ball.is_finite():
        raise InputError(f"{what} {text!r} is not a finite number")
    return q, ball


@dataclass(frozen=True)
class Mechanism:
    """A planar parallel mechanism: the data every derivation starts from.

    Attributes
    ----------
    name, description : str
    pose : tuple of Variable
        ``(x, y)`` for a 2-DOF mechanism, ``(x, y, phi)`` for a 3-DOF one.
    joints : tuple of Variable
        The actuated joints, as many as pose variables.
    params : tuple of (str, Fraction)
        The geometry, exact.
    derived : tuple of (str, str)
        Constants computed from the params (see the module notes).
    equations : tuple of (str, str)
        ``(leg name, expression)``: ``expression = 0`` is the leg's constraint.
    source : str
        Where the description came from (a built-in name or a file).

    Examples
    --------
    >>> m = load("3rpr")
    >>> [v.name for v in m.joints]
    ['rho1', 'rho2', 'rho3']
    >>> float(m.with_params({"d1": "17"}).param_values["d1"])
    17.0
    """

    name: str
    description: str
    pose: tuple
    joints: tuple
    params: tuple
    derived: tuple
    equations: tuple
    source: str = ""
    #: the params that are lengths (``{ value = "...", kind = "length" }``):
    #: each must be positive, checked like the RPR-2PRR's ``--geometry``
    lengths: tuple = ()

    # ---- construction ----
    @classmethod
    def from_dict(cls, data: dict, source: str = "") -> "Mechanism":
        """Build and check a description (the parsed TOML document)."""
        where = source or "mechanism"
        if not isinstance(data, dict):
            raise InputError(f"{where}: not a table")
        unknown = set(data) - {"name", "description", "params", "derived", "pose",
                               "joints", "equations"}
        if unknown:
            raise InputError(f"{where}: unknown key(s) {', '.join(sorted(unknown))}; "
                             "use name, description, params, derived, pose, joints, "
                             "equations")
        name = data.get("name")
        if not isinstance(name, str) or not name.strip():
            raise InputError(f"{where}: give the mechanism a name (name = \"...\")")
        params, lengths = [], []
        for k, v in data.get("params", {}).items():
            if isinstance(v, dict):
                extra = set(v) - {"value", "kind"}
                if extra or "value" not in v or v.get("kind", "real") not in ("real", "length"):
                    raise InputError(f"{where}: parameter {k} is a value or a table "
                                     "{ value = \"...\", kind = \"length\" | \"real\" }")
                if v.get("kind") == "length":
                    lengths.append(str(k))
                v = v["value"]
            params.append((str(k), exact_number(v)))
        params = tuple(params)
        derived = tuple((str(k), str(v)) for k, v in data.get("derived", {}).items())
        pose = tuple(_variable(k, v, f"{where}: pose variable")
                     for k, v in data.get("pose", {}).items())
        joints = tuple(_variable(k, v, f"{where}: joint")
                       for k, v in data.get("joints", {}).items())
        eqs = data.get("equations", {})
        if not isinstance(eqs, dict) or not eqs:
            raise InputError(f"{where}: give the constraint equations as a table "
                             "[equations] leg1 = \"...\"")
        m = cls(name=name.strip(), description=str(data.get("description", "")),
                pose=pose, joints=joints, params=params, derived=derived,
                equations=tuple((str(k), str(v)) for k, v in eqs.items()), source=source,
                lengths=tuple(lengths))
        m._check()
        return m

    def _check(self) -> None:
        where = self.source or self.name
        names = [v.name for v in self.pose]
        if tuple(names) not in (POSE_2DOF, POSE_3DOF):
            raise InputError(f"{where}: the pose must be (x, y) or (x, y, phi) in this "
                             f"order, got ({', '.join(names)})")
        if self.pose[-1].name == "phi" and not self.pose[-1].is_angle:
            raise InputError(f"{where}: phi must be an angle")
        for v in self.pose[:2]:
            if v.is_angle or v.domain is None:
                raise InputError(f"{where}: pose variable {v.name} must be a length with "
                                 "a domain [lo, hi] that holds every assembly mode")
        if len(self.joints) != len(self.pose):
            raise InputError(f"{where}: {len(self.pose)} pose variables need as many "
                             f"actuated joints, got {len(self.joints)}")
        if len(self.equations) != len(self.pose):
            raise InputError(f"{where}: {len(self.pose)} pose variables need as many "
                             f"equations, got {len(self.equations)}")
        seen = set()
        for n in names + [v.name for v in self.joints] + [p for p, _ in self.params] \
                + [p for p, _ in self.derived]:
            if n in seen:
                raise InputError(f"{where}: the name {n!r} is used twice")
            if n in ("pi", "cos", "sin", "sqrt") or n.startswith(("cos_", "sin_")):
                raise InputError(f"{where}: {n!r} is a reserved name")
            seen.add(n)
        for v in self.joints:
            if not v.is_angle and v.domain is None:
                raise InputError(f"{where}: joint {v.name} is a length and needs a domain")
        values = dict(self.params)
        for k in self.lengths:
            if values[k] <= 0:
                raise InputError(f"{where}: parameter {k}={float(values[k]):g} is a length; "
                                 "give a positive value")
        # parse everything once, so that errors come before any computation
        _ = self.polynomials
        for v in self.pose + self.joints:
            self.domain(v.name)

    def with_params(self, values: dict) -> "Mechanism":
        """The same mechanism with some parameters changed (exact values)."""
        known = dict(self.params)
        for k, v in values.items():
            if k not in known:
                raise InputError(f"unknown parameter {k!r} of {self.name}; its "
                                 f"parameters are {', '.join(known) or 'none'}")
            known[k] = exact_number(v)
        m = replace(self, params=tuple(known.items()))
        m._check()
        return m

    # ---- derived views ----
    @cached_property
    def _derived_values(self) -> tuple:
        vals = dict(self.params)
        rationalised = {}
        for k, expr in self.derived:
            q, ball = exact_eval(expr, vals, f"derived parameter {k}")
            if q is None:
                # irrational: a short rational within about 1e-12 of it (exact
                # algebra stays small; the nearest double would bring 2^-52
                # denominators), recorded with a proved bound on the distance
                q = Fraction(float(ball.mid())).limit_denominator(10 ** 12)
                old = flint.ctx.prec
                flint.ctx.prec = EXACT_PREC
                try:
                    dist = (flint.arb(q.numerator) / q.denominator - ball).abs_upper()
                finally:
                    flint.ctx.prec = old
                rationalised[k] = (q, arb_fraction(dist))
            vals[k] = q
        return vals, rationalised

    @property
    def param_values(self) -> dict:
        """Every parameter, derived ones included, as an exact Fraction: a derived
        parameter exactly where its expression is rational (+ - * /, integer
        powers, square roots of rational squares), else the short rational of
        :attr:`rationalised`."""
        return self._derived_values[0]

    @property
    def rationalised(self) -> dict:
        """``{name: (q, bound)}``: the derived parameters whose value is irrational,
        the rational ``q`` used for each and a proved bound (a Fraction, arb at
        ``EXACT_PREC`` bits) on ``|q - value|``, the value being the
        expression's at the parameters used before it. Every result is about
        the mechanism with ``q`` (:meth:`rational_note`)."""
        return self._derived_values[1]

    def rational_note(self) -> str | None:
        """One line for the notes of every certificate of this mechanism: which
        derived parameters are rationals standing for irrational values (None
        when none is)."""
        if not self.rationalised:
            return None
        parts = [f"{k} = {q} (within {_up(b)} of {dict(self.derived)[k]})"
                 for k, (q, b) in self.rationalised.items()]
        return (f"proved for {self.name} with the rational parameter(s) "
                + "; ".join(parts) + ", not the irrational value(s)")

    @property
    def dof(self) -> int:
        return len(self.pose)

    @property
    def variables(self) -> tuple:
        return self.pose + self.joints

    def variable(self, name: str) -> Variable:
        for v in self.variables:
            if v.name == name:
                return v
        raise InputError(f"{self.name} has no variable {name!r}; its variables are "
                         f"{', '.join(v.name for v in self.variables)}")

    def domain(self, name: str) -> tuple:
        """(lo, hi) floats of a variable; ``(-pi, pi)`` for an angle."""
        v = self.variable(name)
        if v.is_angle:
            return (-math.pi, math.pi)
        lo, hi = (eval_number(e, self.param_values, f"domain of {name}") for e in v.domain)
        if not lo < hi:
            raise InputError(f"{self.name}: the domain [{lo:g}, {hi:g}] of {name} is empty")
        return lo, hi

    @cached_property
    def ring_names(self) -> tuple:
        """Ring variables: per pose then joint variable, itself or ``cos_v, sin_v``."""
        out = []
        for v in self.variables:
            out.extend((cos_name(v.name), sin_name(v.name)) if v.is_angle else (v.name,))
        return tuple(out)

    @cached_property
    def ring(self):
        return flint.fmpq_mpoly_ctx.get(self.ring_names, "lex")

    @cached_property
    def polynomials(self) -> tuple:
        """The constraint polynomials F_i over Q, in :attr:`ring`."""
        lengths = [v.name for v in self.variables if not v.is_angle]
        angles = [v.name for v in self.variables if v.is_angle]
        out = []
        for leg, text in self.equations:
            p = parse_polynomial(text, self.ring, self.param_values, lengths, angles,
                                 f"equation {leg}")
            p = reduce_trig(p, angles)
            if p.is_zero():
                raise InputError(f"{self.source or self.name}: equation {leg} is zero")
            out.append(p)
        return tuple(out)

    def as_dict(self) -> dict:
        """Name, variables with domains, and the geometry (floats), for JSON."""
        return {"name": self.name, "description": self.description,
                "pose": [_var_dict(self, v) for v in self.pose],
                "joints": [_var_dict(self, v) for v in self.joints],
                "params": {k: str(v) for k, v in self.params},
                "derived": {k: float(self.param_values[k]) for k, _ in self.derived},
                "rationalised": {k: {"value": str(q), "distance_at_most": float(b)}
                                 for k, (q, b) in self.rationalised.items()},
                "equations": dict(self.equations)}

    def geometry_dict(self) -> dict:
        """The parameters as floats (what a map file records)."""
        return {k: float(v) for k, v in self.params}

    def __hash__(self):
        return hash((self.name, self.params, self.equations, self.pose, self.joints,
                     self.derived))


def _var_dict(m: Mechanism, v: Variable) -> dict:
    lo, hi = m.domain(v.name)
    return {"name": v.name, "kind": v.kind, "domain": [lo, hi], "periodic": v.is_angle}


def _variable(name, spec, what) -> Variable:
    if isinstance(spec, str):
        spec = {"kind": spec}
    if not isinstance(spec, dict):
        raise InputError(f"{what} {name}: write {{ kind = \"length\", domain = [lo, hi] }} "
                         "or { kind = \"angle\" }")
    kind = spec.get("kind")
    if kind not in (LENGTH, ANGLE):
        raise InputError(f"{what} {name}: kind must be \"length\" or \"angle\", got {kind!r}")
    dom = spec.get("domain")
    if dom is not None:
        if kind == ANGLE:
            raise InputError(f"{what} {name}: an angle is periodic on [-pi, pi) and "
                             "takes no domain")
        if not isinstance(dom, list) or len(dom) != 2:
            raise InputError(f"{what} {name}: domain must be [lo, hi]")
        dom = tuple(str(d) for d in dom)
    return Variable(str(name), kind, dom)


# --- loading -----------------------------------------------------------------
def builtin_path(name: str):
    return resources.files("certify").joinpath("mechanisms", f"{name}.toml")


def load(spec: str | None = None) -> Mechanism:
    """A built-in mechanism by name (``rpr2prr``, ``3rpr``, ``fivebar``) or a TOML file.

    >>> load().name
    'rpr2prr'
    """
    spec = DEFAULT if spec is None else str(spec)
    if spec in BUILTINS:
        text = builtin_path(spec).read_text()
        source = spec
    else:
        path = Path(spec)
        if path.suffix != ".toml" or not path.is_file():
            raise InputError(f"unknown mechanism {spec!r}: give a built-in "
                             f"({', '.join(BUILTINS)}) or a .toml file that exists")
        text = path.read_text()
        source = str(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{source}: not valid TOML ({exc})")
    return Mechanism.from_dict(data, source)


def parse_vary_terms(text: str, mech: Mechanism, fixed, fields: int, form: str) -> list:
    """The terms of a ``--vary`` text, ``NAME=F1:...:Fn`` separated by commas:
    ``[(part, name, [field, ...]), ...]``, each name a parameter of ``mech``,
    not in ``fixed`` (the names of ``--param``) and given once; ``form`` (such
    as ``"NAME=LO:HI, e.g. a=0.1:2.2"``) names the shape in the message of a
    malformed term. The one reader of the atlas's grid and of the cells' ranges
    (:func:`octree.atlas.parse_vary`, :func:`certify.cells.parse_ranges`).

    >>> parse_vary_terms("a=1:2", load(), (), 2, "NAME=LO:HI")
    [('a=1:2', 'a', ['1', '2'])]
    """
    known = [k for k, _ in mech.params]
    out = []
    for part in str(text).split(","):
        part = part.strip()
        name, eq, rng = (s.strip() for s in part.partition("="))
        bits = rng.split(":")
        if not eq or not name or len(bits) != fields:
            raise InputError(f"--vary {part!r} is not {form}")
        if name not in known:
            raise InputError(f"--vary: unknown parameter {name!r} of {mech.name}; its "
                             f"parameters are {', '.join(known)}")
        if name in fixed:
            raise InputError(f"--vary {name} and --param {name}: give it once")
        if any(n == name for _, n, _ in out):
            raise InputError(f"--vary names {name} twice")
        out.append((part, name, bits))
    return out


def parse_params(text: str | None) -> dict:
    """``"a=1,b=3/2"`` -> ``{"a": "1", "b": "3/2"}`` (checked by :meth:`Mechanism.with_params`)."""
    out = {}
    if not text or not text.strip():
        return out
    for part in text.split(","):
        if "=" not in part:
            raise InputError(f"parameter {part.strip()!r} is not NAME=VALUE; write e.g. "
                             "--param d1=17,d2=16.5")
        k, v = (s.strip() for s in part.split("=", 1))
        out[k] = v
    return out

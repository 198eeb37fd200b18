"""Certified cells of a design plane: where the cusp count of a joint slice is constant.

For two geometry parameters ``p = (p1, p2)`` of a mechanism varied over a
rectangle, this module derives exactly (python-flint) the curves of the
design plane where the number of cusp points of a joint slice can change,
encloses their real points by certified boxes, and certifies the cusp count
of each connected component of the rest (a *cell*) at one rational design.

The literature does this with computer algebra: Moroz, Chablat, Wenger and
Rouillier [1]_ partition the design parameters of the RPR-2PRR by the number
of cusp points with discriminant varieties, Groebner bases and a cylindrical
algebraic decomposition (CAD); Manubens et al. [2]_ do the same for degenerate
3-RPR manipulators. Here the curves come from resultants and factorisations
over Q, and the decomposition of the plane from exact box bounds instead of
a CAD: a cell is a union of boxes each proved to hold no point of any curve.

The cusp system
---------------
With ``p`` kept as ring variables, the two constraint equations linear in
``(x, y)`` are solved by Cramer's rule (a constant determinant) and put into
the third (the reduction of :mod:`certify.derive` at fixed parameters; a
test checks that both agree at a rational design). The slice joint is then
replaced by its exact sine and cosine (``asin(1/6)``: ``sin = 1/6``; only
rational values that appear are used, :func:`slice_values`). The exact
derivation handles the structure of the RPR-2PRR's slice, and refuses any
other in one line (:class:`~certify.errors.InputError`):

* one free joint ``rho`` is a length entering as ``G = H - k rho^2`` (``k``
  a non-zero rational, ``H`` free of ``rho``) with a domain ``[lo, hi]``,
  ``lo >= 0``: ``rho = sqrt(H / k)``;
* the other free joint ``alpha`` is an angle entering only through
  ``w = cos(alpha)`` (or only ``sin``): ``|w| <= 1``, two joint points for
  ``|w| < 1``, one at ``|w| = 1``.

A cusp is a triple root in the pose angle ``phi`` (the fibre variable):
``G = G_phi = G_phiphi = 0``. ``U = G_phi`` and ``V = G_phiphi`` are free of
``rho``, so the cusps are the real solutions ``(phi, w)`` of ``U = V = 0`` with
``|w| <= 1`` (and ``rho`` from ``G = 0``). The Jacobian determinant of
``(G, U, V)`` with respect to the slice unknowns ``(phi, rho, alpha)`` is,
as a polynomial identity that :func:`cusp_system` checks,

    J3 = -(dG/drho) (dw/dalpha) J2,   J2 = det d(U, V)/d(phi, w),

so the cusp system degenerates exactly where ``rho = 0``, ``w = +-1``
(``dw/dalpha = 0``) or ``J2 = 0``.

The curves
----------
The count of cusps of a design can change only where (i) a solution is
degenerate (``U = V = J2 = 0``: cusps born or merged), (ii) a solution
reaches the edge of the slice's domain (``w = +-1``, i.e. ``alpha`` = 0 or pi,
where pairs of cusps meet; ``rho`` at an end of its domain) or (iii) a
solution passes the chart's point at infinity. With ``t = tan(phi/2)``,
``r = res_w(U, V)`` (the projection on ``phi``), the event polynomials are

* ``degenerate``: ``res_t(f, res_w(U, J2))`` for each factor ``f`` of ``r``;
* ``joint edge``: ``res_t(U(t, w0), V(t, w0))`` for ``w0 = -1, +1``;
* ``domain edge``: ``res_t(f, res_w(U, H - k e^2))`` for each end ``e`` of the
  domain of ``rho`` (``e^2`` a polynomial in ``p``: ``hypot(u, v)^2 = u^2 + v^2``);
* ``fibre chart``: ``res_w(U(pi, w), V(pi, w))``: a solution at ``phi = pi``
  (``t = infinity``, outside the chart of the resultants in ``t``);
* ``projection``: the factors of ``r`` free of ``t``.

Each is a necessary condition (a resultant vanishes at a common root), so
the set of designs where the count changes lies in the union of their real
zeros: the list may hold spurious factors (complex solutions, ``|w| > 1``),
never miss an event. Each event polynomial is factored over Q; its distinct
irreducible factors are the *curves* (:class:`Curve`). On the RPR-2PRR they
take milliseconds (docs/atlas.md lists them).

Boxes and cells
---------------
The rectangle is split as a quadtree down to ``depth`` levels. A box is
*regular* when every curve polynomial has a proved sign on it
(:func:`sign_on_box`: the polynomial shifted exactly to the box's rational
centre, ``|p(c)| > sum |coefficient| r^e``, all in rational arithmetic: no
rounding anywhere), or when no design of the box has a real solution of
``U = V = 0`` at all (the same bound on ``r``'s factors over the box times
``t`` in [-1, 1] and ``1/t`` in [-1, 1], and the fibre chart's polynomial
non-zero): then no design of the box has a cusp. Other boxes are split; at
the last level they are *critical*, and the critical boxes enclose every
real point of every curve in the rectangle. The cells are the connected
components of the regular boxes (boxes sharing an edge; ``scipy.ndimage``
on the finest grid). A closed regular box holds no event, and two boxes
that share an edge share points, so the count is the same at every design
of a cell. It is certified at one rational design per cell (the centre of
its largest box) by :func:`certify.triple.find_cusps` on the mechanism with
those exact parameters (:func:`count_at`), with a proof that no cusp lies
between the search's bound on ``rho`` and the exact end of its domain. A
cell whose count is not certified is ``undecided``, never given a number.

References
----------
.. [1] G. Moroz, D. Chablat, P. Wenger, F. Rouillier, "Cusp points in the
   parameter space of RPR-2PRR parallel manipulators", in New Trends in
   Mechanism Science (EuCoMeS 2010), Springer, 2010, pp. 29-37;
   arXiv:1012.2662.
.. [2] M. Manubens, G. Moroz, D. Chablat, P. Wenger, F. Rouillier, "Cusp
   points in the parameter space of degenerate 3-RPR planar parallel
   manipulators", ASME J. Mechanisms and Robotics 4(4), 2012;
   arXiv:1204.5580.
.. [3] G. E. Collins, "Quantifier elimination for real closed fields by
   cylindrical algebraic decomposition", LNCS 33, 1975 (the CAD).
"""
from __future__ import annotations

import ast
import time
from dataclasses import dataclass, field
from fractions import Fraction

import flint
import numpy as np

from .algebra import ring
from .derive import (coefficients_in, det, diff, derive, factor_text, linear_in,
                     substitute_xy, tan_half, trig, uses)
from .errors import InputError
from .expressions import parse_value, split_slice
from .mechanism import (Mechanism, cos_name, eval_number, exact_number, parse_vary_terms,
                        parse_polynomial, reduce_trig, sin_name)

#: default quadtree depth of the design rectangle (1024 x 1024 finest boxes)
DEFAULT_DEPTH = 10
#: deepest quadtree (the finest grid is held as one array of 4^depth labels)
MAX_DEPTH = 12
#: the test "no real solution on a box" splits t (and 1/t) in [-1, 1] into at
#: most this many pieces per chart before it gives up (the box is then split)
T_PIECES = 64
#: ... and no piece narrower than this
T_MIN_WIDTH = Fraction(1, 64)
#: rational values of t = tan(phi/2) where a sign change proves a real root of
#: the projection for every design of a box (then its sub-boxes skip the test)
T_SAMPLES = tuple(Fraction(n, d) for n, d in ((-4, 1), (-2, 1), (-1, 1), (-1, 2),
                                              (0, 1), (1, 2), (1, 1), (2, 1), (4, 1)))
#: boxes the proof that rho stays inside its domain may use (one design)
RHO_BOXES = 4096


def _fq(q) -> flint.fmpq:
    q = Fraction(q)
    return flint.fmpq(q.numerator, q.denominator)


def _frac(q) -> Fraction:
    return Fraction(int(q.p), int(q.q))


# --- the design rectangle ------------------------------------------------------
@dataclass(frozen=True)
class Range:
    """One varied parameter over ``[lo, hi]`` (exact)."""

    name: str
    lo: Fraction
    hi: Fraction

    def text(self) -> str:
        return f"{self.name}={self.lo}:{self.hi}"


def parse_ranges(text: str, mech: Mechanism, fixed=()) -> tuple:
    """``"a=0.1:2.2,b=0:3.2"`` -> two :class:`Range`, checked against ``mech``.

    Both ends are exact decimals or fractions, ``lo < hi``; each name is a
    parameter of ``mech`` (not a derived one), not also fixed (``fixed``: the
    names of ``--param``); a length's range lies in ``[0, inf)``.

    Examples
    --------
    >>> from certify.mechanism import load
    >>> [r.text() for r in parse_ranges("a=0.1:2.2,b=0:3.2", load("rpr2prr"))]
    ['a=1/10:11/5', 'b=0:16/5']
    """
    if not text or not str(text).strip():
        raise InputError("--vary needs two parameters NAME=LO:HI, e.g. "
                         "--vary a=0.1:2.2,b=0:3.2")
    out = []
    for part, name, bits in parse_vary_terms(text, mech, fixed, 2, "NAME=LO:HI, e.g. a=0.1:2.2"):
        lo, hi = exact_number(bits[0]), exact_number(bits[1])
        if not lo < hi:
            raise InputError(f"--vary {part!r}: the range needs LO < HI")
        if name in mech.lengths and lo < 0:
            raise InputError(f"--vary {part!r}: {name} is a length; its range must lie "
                             "in [0, inf)")
        out.append(Range(name, lo, hi))
    if len(out) != 2:
        raise InputError(f"--vary takes two parameters (a design plane), got {len(out)}")
    return tuple(out)


# --- the slice, exactly --------------------------------------------------------
def _rational_sqrt(q: Fraction):
    """``sqrt(q)`` when it is rational (python-flint's exact square root), else None."""
    if q < 0:
        return None
    try:
        return _frac(_fq(q).sqrt())
    except Exception:      # python-flint's DomainError: q is not a rational square
        return None


def _exact_angle(node, source):
    """``(cos, sin)`` of an angle expression, each a Fraction or None (irrational);
    None for a form not read here."""
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) \
            and not isinstance(node.value, bool):
        # a non-zero rational angle has irrational sine and cosine (Lindemann)
        return (Fraction(1), Fraction(0)) if node.value == 0 else (None, None)
    if isinstance(node, ast.Name) and node.id == "pi":
        return (Fraction(-1), Fraction(0))
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        inner = _exact_angle(node.operand, source)
        return None if inner is None else (inner[0], None if inner[1] is None else -inner[1])
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Div) \
            and isinstance(node.left, ast.Name) and node.left.id == "pi" \
            and isinstance(node.right, ast.Constant) and node.right.value == 2:
        return (Fraction(0), Fraction(1))
    if isinstance(node, ast.BinOp) and isinstance(node.op, (ast.Add, ast.Sub)):
        left_pi = isinstance(node.left, ast.Name) and node.left.id == "pi"
        if left_pi or (isinstance(node.right, ast.Name) and node.right.id == "pi"):
            inner = _exact_angle(node.right if left_pi else node.left, source)
            if inner is None:
                return None
            c, s = inner
            neg = lambda v: None if v is None else -v          # noqa: E731
            if isinstance(node.op, ast.Sub) and left_pi:        # pi - v
                return (neg(c), s)
            return (neg(c), neg(s))                             # v + pi, pi + v, v - pi
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
            and len(node.args) == 1 and not node.keywords:
        fname = {"arcsin": "asin", "arccos": "acos", "arctan": "atan"}.get(
            node.func.id, node.func.id)
        if fname not in ("asin", "acos", "atan"):
            return None
        try:
            q = exact_number(ast.get_source_segment(source, node.args[0]))
        except InputError:
            return None
        if fname in ("asin", "acos") and abs(q) > 1:
            return None
        if fname == "asin":        # in [-pi/2, pi/2]: cos >= 0
            return (_rational_sqrt(1 - q * q), q)
        if fname == "acos":        # in [0, pi]: sin >= 0
            return (q, _rational_sqrt(1 - q * q))
        root = _rational_sqrt(1 + q * q)            # atan: in (-pi/2, pi/2)
        return (None, None) if root is None else (1 / root, q / root)
    return None


def slice_values(m: Mechanism, slice_text: str) -> tuple:
    """The slice joint and the exact values of its ring variables: ``(name, values)``.

    For an angle joint ``values`` is ``{cos_v: c, sin_v: s}`` with each of
    ``c, s`` a Fraction or None (irrational); read exactly from ``asin(q)``,
    ``acos(q)``, ``atan(q)``, ``pi - ...``, ``-...``, ``0``, ``pi``, ``pi/2``.
    For a length joint ``{v: q}`` (the value must be an exact number). Each
    value found is checked to lie in the arb enclosure of the expression
    (:func:`certify.expressions.parse_value`).

    Examples
    --------
    >>> from certify.mechanism import load
    >>> slice_values(load("rpr2prr"), "alpha2=asin(1/6)")
    ('alpha2', {'cos_alpha2': None, 'sin_alpha2': Fraction(1, 6)})
    """
    name, expr = split_slice(slice_text)
    joints = [v.name for v in m.joints]
    if name not in joints:
        raise InputError(f"slice {slice_text!r}: NAME must be a joint of {m.name} "
                         f"({', '.join(joints)})")
    v = m.variable(name)
    if not v.is_angle:
        q = exact_number(expr)
        return name, {name: q}
    try:
        tree = ast.parse(expr, mode="eval").body
    except SyntaxError:
        raise InputError(f"cannot read the slice value {expr!r}")
    found = _exact_angle(tree, expr)
    if found is None:
        raise InputError(f"slice {slice_text!r}: the exact derivation reads an angle "
                         "written as asin(q), acos(q), atan(q), pi - ..., -..., 0, pi or "
                         "pi/2 with q a rational, e.g. alpha2=asin(1/6)")
    ball = parse_value(expr, exact=True, angle=True)
    for value, f in zip(found, (flint.arb.cos, flint.arb.sin)):
        if value is not None and not f(ball).contains(_fq(value)):
            raise InputError(f"slice {slice_text!r}: internal check failed (the exact "
                             "value read is not in the enclosure)")
    return name, {cos_name(name): found[0], sin_name(name): found[1]}


# --- the exact derivation --------------------------------------------------------
@dataclass(frozen=True)
class Curve:
    """One irreducible polynomial of the design plane where the count may change.

    Attributes
    ----------
    polynomial : fmpq_mpoly
        In the two design parameters, integer coefficients, content 1,
        leading coefficient positive.
    events : tuple of str
        The event polynomials it divides (module notes: ``degenerate``,
        ``joint edge w=+1``, ``domain edge rho=hi``, ``fibre chart``, ...).
    """

    polynomial: object
    events: tuple

    @property
    def text(self) -> str:
        return str(self.polynomial)

    @property
    def degree(self) -> int:
        return int(self.polynomial.total_degree())

    @property
    def degrees(self) -> dict:
        names = self.polynomial.context().names()
        return {n: int(d) for n, d in zip(names, self.polynomial.degrees())}

    def as_dict(self) -> dict:
        return {"polynomial": self.text, "degree": self.degree, "degrees": self.degrees,
                "terms": len(self.polynomial), "events": list(self.events)}


@dataclass
class CuspSystem:
    """The exact cusp system of a joint slice with two design parameters kept free
    (module notes). Built by :func:`cusp_system`."""

    mechanism: Mechanism
    slice_text: str
    names: tuple               # the two design parameters
    slice_joint: str
    length_joint: str          # rho
    angle_joint: str           # alpha
    w: str                     # ring variable cos_alpha or sin_alpha
    k: Fraction                # G = H - k rho^2
    R: object                  # ring: the mechanism's variables and the design parameters
    T: object                  # the same with t = tan(phi/2) for cos_phi, sin_phi
    D: object                  # ring of the design parameters
    P: object                  # ring (t, design parameters)
    G: object
    H: object
    U: object
    V: object
    J2: object
    projection: object         # r = res_w(U, V) in T
    roots: tuple               # the factors of r in t that may have real roots, in P
    pi_events: tuple           # polynomials in D: a solution at phi = pi needs each to vanish
    content: tuple             # the factors of r free of t (in D): where one vanishes r = 0
    edges: tuple               # (label, e^2 in R) per end of rho's domain
    curves: tuple
    facts: list = field(default_factory=list)
    dropped: list = field(default_factory=list)
    seconds: float = 0.0
    samples: list = field(default_factory=list)   # per root factor: [(t, poly in D)]

    def summary(self) -> dict:
        return {"mechanism": self.mechanism.name, "slice": self.slice_text,
                "vary": list(self.names), "fibre": "phi", "length_joint": self.length_joint,
                "angle_joint": self.angle_joint, "w": self.w,
                "G": str(self.G), "projection": factor_text(self.projection),
                "curves": [c.as_dict() for c in self.curves], "facts": self.facts,
                "dropped": self.dropped, "seconds": self.seconds}


def _subs(p, values: dict):
    """``p`` with ring variables replaced by exact values ``{name: Fraction or poly}``."""
    R = p.context()
    gens = []
    for i, n in enumerate(R.names()):
        v = values.get(n)
        if v is None:
            gens.append(R.gen(i))
        elif isinstance(v, (Fraction, int)):
            gens.append(R.constant(_fq(v)))
        else:
            gens.append(v)
    return p.compose(*gens, ctx=R)


def _to(p, ctx):
    """``p`` in the ring ``ctx`` (by names); refuses to drop a variable it uses."""
    extra = [n for n in p.context().names() if n not in ctx.names()]
    if extra and uses(p, extra):
        raise AssertionError(f"{p} uses {extra}")
    return p.project_to_context(ctx)


def _integral(p):
    """``p`` scaled to integer coefficients with content 1 and a positive leading
    coefficient (the printed form of a curve)."""
    den = 1
    for c in p.coeffs():
        den = den * int(c.q) // flint.fmpz(den).gcd(int(c.q))
    q = p * den
    g = 0
    for c in q.coeffs():
        g = int(flint.fmpz(g).gcd(int(c.p)))
    q = q * flint.fmpq(1, g)
    return -q if q.leading_coefficient() < 0 else q


def _real_root_free(f, names) -> bool:
    """Is ``f`` (in t alone, the other ``names`` absent) without a real root?
    Exact: arb's root isolation on the integer polynomial (as certify.exact)."""
    if uses(f, names):
        return False
    co = coefficients_in(f, "t")
    num = flint.fmpq_poly([c.leading_coefficient() if not c.is_zero() else 0
                           for c in co]).numer()
    if num.degree() < 1:
        return num != 0
    return not any(r.imag.is_zero() for r, _ in num.complex_roots())


def _strip_rootless(p, names):
    """``p`` without its factors in t alone that have no real root (``1 + t^2``)."""
    if p.is_zero():
        return p, []
    c, fs = p.factor()
    out, gone = p.context().constant(c), []
    for f, e in fs:
        if _real_root_free(f, names):
            gone.append(str(f))
        else:
            out *= f ** e
    return out, gone


def _resultant(p, q, var, what: str):
    """``res_var(p, q)``, refused when it vanishes identically (the elimination
    would say nothing)."""
    r = p.resultant(q, var)
    if r.is_zero():
        raise InputError(f"the exact derivation degenerates: the resultant of {what} "
                         "vanishes identically")
    return r


def _square_of(text: str, m: Mechanism, R, consts: dict, names) -> object:
    """``e^2`` for a domain end ``e`` of a length joint, as a polynomial in the design
    parameters: a number, a polynomial expression, a derived parameter, or
    ``hypot(u, v, ...)`` (its square ``u^2 + v^2 + ...``)."""
    derived = dict(m.derived)
    try:
        node = ast.parse(text.replace("^", "**").strip(), mode="eval").body
    except SyntaxError:
        raise InputError(f"cannot read the domain end {text!r}")
    if isinstance(node, ast.Name) and node.id in derived:
        return _square_of(derived[node.id], m, R, consts, names)
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
            and node.func.id == "hypot" and node.args and not node.keywords:
        out = R.constant(0)
        for arg in node.args:
            e = _square_of(ast.unparse(arg), m, R, consts, names)
            out += e
        return out
    p = parse_polynomial(text, R, consts, list(names), [], f"domain end {text!r}")
    return p * p


def cusp_system(m: Mechanism, slice_text: str, names) -> CuspSystem:
    """Derive the cusp system of a joint slice and its curves, exactly (module notes).

    Parameters
    ----------
    m : Mechanism
        Its parameters other than ``names`` keep their values.
    slice_text : str
        ``"NAME=VALUE"``, a joint and an exact value (:func:`slice_values`).
    names : sequence of two str
        The design parameters kept as variables.

    Raises
    ------
    InputError
        The mechanism, the slice or the structure is not one the exact
        derivation handles (the message says which step).

    Examples
    --------
    >>> from certify.mechanism import load
    >>> s = cusp_system(load("rpr2prr"), "alpha2=asin(1/6)", ("a", "b"))
    >>> [c.text for c in s.curves if c.degree == 2]
    ['4*a*b + a + 2*b^2', '4*a*b - a + 2*b^2']
    """
    t0 = time.perf_counter()
    names = tuple(names)
    where = f"{m.name}, slice {slice_text}"
    if m.dof != 3:
        raise InputError(f"{m.name} has {m.dof} degrees of freedom: the cells of the "
                         "design plane are derived for a joint slice of a 3-DOF mechanism")
    known = [k for k, _ in m.params]
    for n in names:
        if n not in known:
            raise InputError(f"unknown parameter {n!r} of {m.name}")
    R = ring(tuple(m.ring_names) + names)
    lengths = [v.name for v in m.variables if not v.is_angle] + list(names)
    angles = [v.name for v in m.variables if v.is_angle]
    consts = {k: v for k, v in m.params if k not in names}
    F = []
    for leg, text in m.equations:
        try:
            F.append(reduce_trig(parse_polynomial(text, R, consts, lengths, angles,
                                                  f"equation {leg}"), angles))
        except InputError as exc:
            raise InputError(f"{where}: with {', '.join(names)} kept as variables: {exc}")
    # --- the DKP reduction: the two equations linear in (x, y), by Cramer's rule
    ix, iy = R.variable_to_index("x"), R.variable_to_index("y")
    lin = [f for f in F if linear_in(f, (ix, iy)) and uses(f, ("x", "y"))]
    rest = [f for f in F if not any(f is g for g in lin)]
    if len(lin) != 2 or len(rest) != 1:
        raise InputError(f"{where}: the exact cell derivation needs two equations linear "
                         "in (x, y) and one other (as the RPR-2PRR); this mechanism has "
                         f"{len(lin)} linear ones")
    co = []
    for f in lin:
        cx = coefficients_in(f, "x")
        ax = cx[1] if len(cx) > 1 else R.constant(0)
        cy = coefficients_in(cx[0], "y")
        ay = cy[1] if len(cy) > 1 else R.constant(0)
        co.append((ax, ay, cy[0]))
    (a1, b1, e1), (a2, b2, e2) = co
    Dt = a1 * b2 - a2 * b1
    if not (Dt.is_constant() and not Dt.is_zero()):
        raise InputError(f"{where}: the linear equations in (x, y) must have a constant "
                         f"non-zero determinant (got {Dt})")
    G = trig(substitute_xy(rest[0], (ix, iy), {ix: b1 * e2 - b2 * e1,
                                               iy: a2 * e1 - a1 * e2}, Dt), m)
    # --- the slice, exactly
    sj, vals = slice_values(m, slice_text)
    v = m.variable(sj)
    if v.is_angle:
        c, s = cos_name(sj), sin_name(sj)
        for lower, need in (("cos", s), ("sin", c)):
            Gr = reduce_trig(G, [sj], lower=lower)
            other = c if need == s else s
            if (vals[need] is not None or not uses(Gr, (need,))) and \
                    (vals[other] is not None or not uses(Gr, (other,))):
                G = _subs(Gr, {n: q for n, q in vals.items() if q is not None})
                break
        else:
            raise InputError(f"{where}: the slice's sine and cosine both appear and one "
                             "is irrational; the exact derivation needs rational values, "
                             "e.g. alpha2=asin(1/6) where only sin(alpha2) is needed")
    else:
        G = _subs(G, vals)
    facts = []
    # cross-check with certify.derive at the mechanism's own parameters: the same
    # reduced polynomial up to a constant factor
    ref = derive(m).reductions[0].G.project_to_context(R)
    if v.is_angle:
        ref = reduce_trig(ref, [sj], lower=lower)
    ref = _subs(ref, {n: q for n, q in vals.items() if q is not None})
    base = _subs(G, {n: m.param_values[n] for n in names})
    same = not base.is_zero() and not ref.is_zero() and \
        base * ref.leading_coefficient() == ref * base.leading_coefficient()
    facts.append({"fact": "the reduced polynomial equals certify.derive's at the "
                          f"mechanism's own {', '.join(names)} (up to a constant)",
                  "holds": bool(same)})
    # --- the free joints: rho (G = H - k rho^2) and alpha (through w = cos or sin only)
    free = [j for j in m.joints if j.name != sj]
    rho = [j for j in free if not j.is_angle]
    alp = [j for j in free if j.is_angle]
    if len(rho) != 1 or len(alp) != 1:
        raise InputError(f"{where}: the exact cell derivation needs one free length "
                         "joint and one free angle joint in the slice")
    rho, alp = rho[0], alp[0]
    cr = coefficients_in(G, rho.name)
    if len(cr) != 3 or not cr[1].is_zero() or not cr[2].is_constant() \
            or cr[2].is_zero() or uses(cr[0], (rho.name,)):
        raise InputError(f"{where}: {rho.name} must enter the reduced polynomial as "
                         f"H - k*{rho.name}^2 with k a constant")
    k = -_frac(cr[2].leading_coefficient())
    H = cr[0]
    lo_text, hi_text = rho.domain
    if eval_number(lo_text, m.param_values, f"domain of {rho.name}") < 0:
        raise InputError(f"{where}: the domain of {rho.name} must start at 0 or above")
    ca, sa = cos_name(alp.name), sin_name(alp.name)
    if not uses(G, (sa,)):
        w = ca
    else:
        G2 = reduce_trig(G, [alp.name], lower="cos")
        if uses(G2, (ca,)):
            raise InputError(f"{where}: {alp.name} must enter through cos({alp.name}) "
                             f"alone or sin({alp.name}) alone")
        G, H, w = G2, reduce_trig(H, [alp.name], lower="cos"), sa
    U = trig(diff(G, m, "phi"), m)
    V = trig(diff(U, m, "phi"), m)
    if uses(U, (rho.name,)) or uses(V, (rho.name,)):
        raise InputError(f"{where}: dG/dphi must be free of {rho.name}")
    J2 = trig(V * V.derivative(w) - U.derivative(w) * diff(V, m, "phi"), m)
    # the Jacobian identity of the module notes, exactly
    unk = ["phi", rho.name, alp.name]
    J3 = trig(det([[diff(p, m, u) for u in unk] for p in (G, U, V)]), m)
    dw = diff(R.gen(R.variable_to_index(w)), m, alp.name)
    facts.append({"fact": f"det d(G, G', G'')/d(phi, {rho.name}, {alp.name}) = "
                          f"-(dG/d{rho.name}) (d{w}/d{alp.name}) det d(G', G'')/d(phi, {w})",
                  "holds": trig(J3 + G.derivative(rho.name) * dw * J2, m).is_zero()})
    # a derivation that disagrees with certify.derive (which the cusp search uses) or
    # with the identity would describe another system: refused, never used
    bad = [f["fact"] for f in facts if not f["holds"]]
    if bad:
        raise InputError(f"{where}: the exact derivation failed its own check: {bad[0]}")
    # --- the tan-half chart and the projection on phi
    tn = tuple("t" if n == "cos_phi" else n for n in R.names() if n != "sin_phi")
    T = ring(tn)
    D = ring(names)
    P = ring(("t",) + names)
    Ut, Vt, Jt = (tan_half(p, m, T) for p in (U, V, J2))
    r = _resultant(Ut, Vt, w, "dG/dphi and d2G/dphi2 in " + w)
    content, rfac = r.factor()
    roots, dropped, curves = [], [], {}

    def add(poly, event):
        if poly.is_zero():
            raise InputError(f"{where}: the event polynomial '{event}' vanishes "
                             "identically")
        for f, _ in poly.factor()[1]:
            if f.is_constant():
                continue
            g = _integral(_to(f, D))
            curves.setdefault(str(g), (g, []))
            if event not in curves[str(g)][1]:
                curves[str(g)][1].append(event)

    content = []
    for f, _ in rfac:
        if not uses(f, ("t",)):
            add(f, "projection")
            content.append(_to(f, D))
        elif _real_root_free(f, names):
            dropped.append(f"{f} (a factor of the projection in t alone, no real root)")
        else:
            roots.append(f)
    if not roots:
        raise InputError(f"{where}: the projection has no factor with real roots")
    rj = _resultant(Ut, Jt, w, f"dG/dphi and the Jacobian in {w}")
    for f in roots:
        add(_resultant(f, rj, "t", "the projection and the Jacobian"), "degenerate")
    for w0 in (-1, 1):
        u0, v0 = _subs(Ut, {w: Fraction(w0)}), _subs(Vt, {w: Fraction(w0)})
        g, gone = _strip_rootless(u0.gcd(v0), names)
        if not g.is_constant():
            raise InputError(f"{where}: at {w} = {w0} dG/dphi and d2G/dphi2 share the "
                             f"factor {g}")
        if gone:          # a common factor without real roots (1 + t^2): divided out
            common = u0.gcd(v0)
            u0, v0 = u0 / common, v0 / common
        add(_resultant(u0, v0, "t", f"the system at {w} = {w0}"),
            f"joint edge {w}={w0:+d}")
    edges = []
    for label, text in (("lo", lo_text), ("hi", hi_text)):
        e2 = _square_of(text, m, R, consts, names)
        edges.append((label, e2))
        Ht = tan_half(trig(H - _fq(k) * e2, m), m, T)
        re = _resultant(Ut, Ht, w, f"dG/dphi and {rho.name} = {text}")
        for f in roots:
            add(_resultant(f, re, "t", f"the projection and {rho.name} = {text}"),
                f"domain edge {rho.name}={text}")
    # phi = pi (t = infinity): a solution there needs U(pi, w) = V(pi, w) = 0 for a w
    at_pi = {"cos_phi": Fraction(-1), "sin_phi": Fraction(0)}
    upi, vpi = _subs(U, at_pi), _subs(V, at_pi)
    free_of_w = [p for p in (upi, vpi) if not uses(p, (w,))]
    if any(p.is_zero() for p in free_of_w):
        raise InputError(f"{where}: every design has a solution at phi = pi")
    pi_event = free_of_w[0] if free_of_w else _resultant(upi, vpi, w,
                                                         "the system at phi = pi")
    add(pi_event, "fibre chart phi=pi")
    pi_events = [_to(pi_event, D)]
    order = sorted(curves.values(), key=lambda c: (c[0].total_degree(), str(c[0])))
    system = CuspSystem(
        mechanism=m, slice_text=slice_text, names=names, slice_joint=sj,
        length_joint=rho.name, angle_joint=alp.name, w=w, k=k, R=R, T=T, D=D, P=P,
        G=G, H=H, U=U, V=V, J2=J2, projection=r, roots=tuple(_to(f, P) for f in roots),
        pi_events=tuple(pi_events), content=tuple(content), edges=tuple(edges),
        curves=tuple(Curve(g, tuple(ev)) for g, ev in order), facts=facts,
        dropped=dropped)
    system.samples = [[(q, _subs(f, {"t": q}).project_to_context(D)) for q in T_SAMPLES]
                      for f in system.roots]
    system.seconds = time.perf_counter() - t0
    return system


# --- exact bounds on boxes -------------------------------------------------------
def sign_on_box(p, lo, hi) -> int:
    """The sign of ``p`` on the closed box ``[lo, hi]``, proved, or 0.

    ``lo``, ``hi``: one rational bound per variable of ``p``'s ring, in order.
    ``p`` is shifted exactly to the box centre ``c`` (``p(c + d)``, python-flint
    ``compose``); with ``|d_i| <= r_i``, ``|p(c + d) - p(c)| <= sum |coef| r^e``
    over the non-constant terms, so ``p`` keeps the sign of ``p(c)`` when
    ``|p(c)|`` is larger. Everything is rational: no rounding.

    Examples
    --------
    >>> import flint
    >>> R = flint.fmpq_mpoly_ctx.get(("a", "b"), "lex")
    >>> a, b = R.gens()
    >>> F = flint.fmpq
    >>> sign_on_box(a * a + b - 3, [F(0), F(0)], [F(1), F(1)])
    -1
    >>> sign_on_box(a - b, [F(0), F(0)], [F(1), F(1)])
    0
    """
    R = p.context()
    c = [(x + y) / 2 for x, y in zip(lo, hi)]
    r = [(y - x) / 2 for x, y in zip(lo, hi)]
    q = p.compose(*[g + ci for g, ci in zip(R.gens(), c)], ctx=R)
    c0, bound = flint.fmpq(0), flint.fmpq(0)
    pw = [[flint.fmpq(1)] for _ in r]
    for mon, cf in q.terms():
        if not any(mon):
            c0 = cf
            continue
        term = abs(cf)
        for i, e in enumerate(mon):
            if e:
                while len(pw[i]) <= e:
                    pw[i].append(pw[i][-1] * r[i])
                term *= pw[i][e]
        bound += term
    if c0 > bound:
        return 1
    if -c0 > bound:
        return -1
    return 0


def _reversed(f, var: str, n: int):
    """``s^n f(1/s)`` in the same ring (``s`` takes ``var``'s place)."""
    R = f.context()
    j = R.variable_to_index(var)
    return R.from_dict({tuple(n - e if i == j else e for i, e in enumerate(mon)): cf
                        for mon, cf in f.terms()})


def _sign_on_circle(f, lo, hi, pieces: int, want=None) -> int:
    """The sign of ``f(t, ...)`` for every real ``t`` (and ``t = infinity`` through
    ``s^n f(1/s)``, ``n`` the degree in t, made even) with the other variables
    in ``[lo, hi]``: charts t in [-1, 1] and s = 1/t in [-1, 1], t split at most
    ``pieces`` times per chart. 0 when not proved (or when the two charts'
    signs differ, or differ from ``want``)."""
    n = int(f.degrees()[0])
    n += n % 2
    signs = set()
    for g in (f, _reversed(f, "t", n)):
        stack, used = [(flint.fmpq(-1), flint.fmpq(1))], 0
        while stack:
            a, b = stack.pop()
            used += 1
            sg = sign_on_box(g, [a] + list(lo), [b] + list(hi))
            if sg != 0 and (want is None or sg == want):
                signs.add(sg)
                if len(signs) > 1:
                    return 0
                continue
            if used >= pieces or b - a <= _fq(T_MIN_WIDTH):
                return 0
            mid = (a + b) / 2
            stack += [(a, mid), (mid, b)]
    return signs.pop() if len(signs) == 1 else 0


NONE, EXISTS, UNKNOWN = "none", "exists", "unknown"


def real_solutions(system: CuspSystem, lo, hi, pieces: int = T_PIECES) -> str:
    """Whether the designs of the box ``[lo, hi]`` have real solutions of the cusp
    system's projection: ``"none"`` (proved: no real ``phi`` solves
    ``U = V = 0`` for any design of the box, so none has a cusp), ``"exists"``
    (a factor of the projection changes sign between two sample values of t
    for every design of the box: each has a real root), or ``"unknown"``."""
    for samples in system.samples:
        signs = {sign_on_box(p, lo, hi) for _, p in samples} - {0}
        if signs == {1, -1}:
            return EXISTS
    # a solution at phi = pi is outside the chart; where a factor of r free of t
    # vanishes, r vanishes for every t and says nothing
    if any(sign_on_box(p, lo, hi) == 0 for p in system.pi_events + system.content):
        return UNKNOWN
    for f in system.roots:
        if _sign_on_circle(f, lo, hi, pieces) == 0:
            return UNKNOWN
    return NONE


# --- the partition -----------------------------------------------------------------
@dataclass
class Partition:
    """The quadtree of the design rectangle: regular and critical boxes.

    ``regular``: ``(level, i, j, reason)`` (reason ``"curves"`` or
    ``"no real solution"``); ``critical``: ``(level, i, j, curve indices)``:
    the curves not excluded on the box. Box ``(level, i, j)`` is
    ``[lo + (hi - lo) i / 2^level, ...]`` along the first parameter, ``j``
    along the second.
    """

    ranges: tuple
    depth: int
    regular: list
    critical: list
    stopped: bool
    seconds: float
    tests: int

    def box(self, level: int, i: int, j: int) -> tuple:
        """``(lo, hi)``: the box's exact corners (Fractions)."""
        out_lo, out_hi = [], []
        for r, k in zip(self.ranges, (i, j)):
            step = (r.hi - r.lo) / 2 ** level
            out_lo.append(r.lo + k * step)
            out_hi.append(r.lo + (k + 1) * step)
        return tuple(out_lo), tuple(out_hi)


def partition(system: CuspSystem, ranges, depth: int = DEFAULT_DEPTH, *,
              budget: float | None = None, progress=None) -> Partition:
    """Split the design rectangle into regular and critical boxes (module notes).

    Parameters
    ----------
    system : CuspSystem
    ranges : two Range
    depth : int
        Levels of the quadtree; the critical boxes are ``4^-depth`` of the
        rectangle each.
    budget : float, optional
        Seconds; when they run out, every box still waiting is left critical
        (``stopped``): the enclosure stays valid, only coarser.
    progress : callable, optional
        ``progress(level, boxes)`` after each level.
    """
    t0 = time.perf_counter()
    curves = [c.polynomial for c in system.curves]
    regular, critical, tests = [], [], 0
    work = [(0, 0, 0, tuple(range(len(curves))), UNKNOWN)]
    stopped = False
    part = Partition(tuple(ranges), depth, regular, critical, False, 0.0, 0)
    for level in range(depth + 1):
        nxt = []
        for n, (lv, i, j, active, state) in enumerate(work):
            if budget is not None and time.perf_counter() - t0 > budget:
                # what waits stays critical: the enclosure is coarser, still valid
                stopped = True
                critical.extend((l2, i2, j2, a2) for l2, i2, j2, a2, _ in work[n:] + nxt)
                break
            lo, hi = (tuple(_fq(v) for v in e) for e in part.box(lv, i, j))
            alive = []
            for k in active:
                tests += 1
                if sign_on_box(curves[k], lo, hi) == 0:
                    alive.append(k)
            if not alive:
                regular.append((lv, i, j, "curves"))
                continue
            if state != EXISTS:
                state = real_solutions(system, lo, hi)
                if state == NONE:
                    regular.append((lv, i, j, "no real solution"))
                    continue
            if lv == depth:
                critical.append((lv, i, j, tuple(alive)))
                continue
            nxt += [(lv + 1, 2 * i + di, 2 * j + dj, tuple(alive), state)
                    for di in (0, 1) for dj in (0, 1)]
        if progress is not None:
            progress(level, len(work))
        if stopped:
            break
        work = nxt
    part.stopped = stopped
    part.seconds = time.perf_counter() - t0
    part.tests = tests
    return part


# --- one design, certified ------------------------------------------------------------
def _rho_inside(system: CuspSystem, design: dict, bound2: Fraction) -> bool:
    """Proved: ``rho^2 = H / k < bound2`` for every ``phi`` and ``|w| <= 1`` at this
    design (so no cusp lies at or beyond ``sqrt(bound2)``)."""
    vals = dict(design)
    g = _subs(trig(system.H - system.R.constant(_fq(system.k * bound2)), system.mechanism),
              vals)
    if system.k < 0:
        g = -g
    gt = tan_half(g, system.mechanism, system.T)
    Q = ring(("t", system.w))
    f = _to(gt, Q)
    # split w in [-1, 1] until every piece is proved negative on the whole circle
    stack, used = [(flint.fmpq(-1), flint.fmpq(1))], 0
    while stack:
        a, b = stack.pop()
        used += 1
        if _sign_on_circle(f, [a], [b], 16, want=-1) == -1:
            continue
        if used > RHO_BOXES // 16 or b - a < flint.fmpq(1, 1024):
            return False
        mid = (a + b) / 2
        stack += [(a, mid), (mid, b)]
    return True


def count_at(system: CuspSystem, design: dict, *, max_boxes: int | None = None) -> dict:
    """The certified cusp count of the slice at one rational design.

    :func:`certify.triple.find_cusps` on the mechanism with the exact
    parameters ``design`` (``{name: Fraction}``) counts the cusps of the slice
    with ``rho`` in its float domain ``[lo, hi_f]`` (``hi_f`` from the
    mechanism's rational stand-in for an irrational derived end such as
    ``rho_max = hypot(...)``: :attr:`Mechanism.rationalised`); the count is
    that of the exact domain when ``rho^2 = H/k`` is proved below both
    ``hi_f^2`` and the exact ``e^2`` at every ``phi`` and ``|w| <= 1``
    (:func:`_rho_inside`), and when the domain starts at 0.

    Returns
    -------
    dict: ``count`` (int, or None when not certified), ``status``
    (``certified`` or ``undecided``), ``message``, ``seconds``,
    ``boxes_examined``, ``cusps`` (the joint boxes, rho and the angle).
    """
    from .triple import find_cusps
    t0 = time.perf_counter()
    m = system.mechanism
    mech = m.with_params({n: str(Fraction(q)) for n, q in design.items()})
    kw = {} if max_boxes is None else {"max_boxes": max_boxes}
    out = find_cusps(mech, system.slice_text, **kw)
    lo_f, hi_f = mech.domain(system.length_joint)
    vals = {n: Fraction(q) for n, q in design.items()}
    e2 = {label: _frac(_subs(e, vals).leading_coefficient()) if not _subs(e, vals).is_zero()
          else Fraction(0) for label, e in system.edges}
    msgs = []
    ok = bool(out["excluded_elsewhere"])
    if not ok:
        msgs.append(f"the cusp search left {len(out['undecided'])} part(s) of the slice "
                    "undecided")
    if not (lo_f == 0 and e2["lo"] == 0):
        ok = False
        msgs.append(f"the domain of {system.length_joint} does not start at 0 exactly")
    bound2 = min(Fraction(hi_f) ** 2, e2["hi"])
    if ok and not _rho_inside(system, vals, bound2):
        ok = False
        msgs.append(f"{system.length_joint} was not proved inside its exact domain")
    cusps = [{system.length_joint: c[system.length_joint],
              system.angle_joint: c[system.angle_joint],
              "triple_root": bool(c["triple_root"])} for c in out["cusps"]]
    return {"count": len(out["cusps"]) if ok else None,
            "status": "certified" if ok else "undecided",
            "message": "; ".join(msgs) or None, "found": len(out["cusps"]),
            "seconds": time.perf_counter() - t0,
            "boxes_examined": int(out["boxes_examined"]), "cusps": cusps}


# --- the cells --------------------------------------------------------------------------
@dataclass
class Cells:
    """A certified partition of a design rectangle by the cusp count of a joint slice.

    Attributes
    ----------
    system : CuspSystem
    partition : Partition
    labels : (2^depth, 2^depth) int32 array
        Per finest box: its cell id, or -1 (critical).
    cells : list of dict
        Per cell: ``id``, ``count`` (None when undecided), ``status``,
        ``point`` (the rational design, ``{name: Fraction}``), ``bbox``
        (``{name: (lo, hi)}``, Fractions), ``area`` (Fraction), ``boxes``,
        ``message``, ``seconds``, ``boxes_examined``.
    seconds : dict
        ``derive``, ``partition``, ``cells``, ``total``.
    """

    system: CuspSystem
    partition: Partition
    labels: np.ndarray
    cells: list
    seconds: dict

    @property
    def ranges(self) -> tuple:
        return self.partition.ranges

    def locate(self, point: dict):
        """The ids of the cells whose closed boxes hold ``point`` (``{name: value}``,
        exact); empty when it lies in critical boxes only."""
        n = 2 ** self.partition.depth
        idx = []
        for r in self.ranges:
            u = (Fraction(point[r.name]) - r.lo) / (r.hi - r.lo) * n
            if not 0 <= u <= n:
                return []
            k = int(u)                     # floor, u >= 0
            # on a line of the finest grid: the boxes on both sides
            near = {k - 1, k} if u == k else {k}
            idx.append(sorted(i for i in near if 0 <= i < n))
        return sorted({int(self.labels[i, j]) for i in idx[0] for j in idx[1]} - {-1})

    def curves_present(self) -> list:
        """Per curve: the number of critical boxes where it is not excluded."""
        counts = [0] * len(self.system.curves)
        for *_, alive in self.partition.critical:
            for k in alive:
                counts[k] += 1
        return counts

    def summary(self) -> dict:
        """Everything but the boxes, for JSON (floats and exact texts)."""
        depth = self.partition.depth
        finest = Fraction(1)
        for r in self.ranges:
            finest *= (r.hi - r.lo) / 2 ** depth
        crit = int((self.labels < 0).sum())
        present = self.curves_present()
        by = {}
        for c in self.cells:
            key = "undecided" if c["count"] is None else str(c["count"])
            by[key] = by.get(key, 0) + 1
        return {"mechanism": self.system.mechanism.name, "slice": self.system.slice_text,
                "vary": [r.text() for r in self.ranges],
                "fixed": {k: str(v) for k, v in self.system.mechanism.params
                          if k not in self.system.names},
                "depth": depth, "stopped": self.partition.stopped,
                # cleared: no critical box keeps the curve (its sign is proved on
                # every box, or the box has no real solution of the cusp system, as
                # along b = 0 for the factor b); a curve kept by critical boxes may
                # still miss the rectangle (the boxes overestimate)
                "curves": [dict(c.as_dict(), critical_boxes=present[i],
                                cleared=present[i] == 0)
                           for i, c in enumerate(self.system.curves)],
                "facts": self.system.facts,
                "regular_boxes": len(self.partition.regular),
                "critical_boxes": len(self.partition.critical),
                "critical_area": float(crit * finest),
                "cells": [cell_dict(c, self.ranges) for c in self.cells],
                "by_count": by, "seconds": self.seconds}


def cell_dict(c: dict, ranges) -> dict:
    """One cell for JSON: exact texts and floats."""
    return {"id": c["id"], "count": c["count"], "status": c["status"],
            "point": {n: str(v) for n, v in c["point"].items()},
            "bbox": {r.name: [float(c["bbox"][r.name][0]), float(c["bbox"][r.name][1])]
                     for r in ranges},
            "area": float(c["area"]), "boxes": c["boxes"], "message": c["message"]}


def _labels(part: Partition) -> np.ndarray:
    from scipy import ndimage
    n = 2 ** part.depth
    mask = np.zeros((n, n), dtype=bool)
    for lv, i, j, _ in part.regular:
        s = 2 ** (part.depth - lv)
        mask[i * s:(i + 1) * s, j * s:(j + 1) * s] = True
    # 4-connectivity: boxes that share an edge (a shared corner alone is no join)
    lab, _ = ndimage.label(mask)
    return lab.astype(np.int32) - 1


def design_cells(m: Mechanism, slice_text: str, ranges, depth: int = DEFAULT_DEPTH, *,
                 budget: float | None = None, max_boxes: int | None = None,
                 progress=None) -> Cells:
    """The certified cells of a design rectangle (module notes).

    Parameters
    ----------
    m : Mechanism
        With its fixed parameters set.
    slice_text : str
        The joint slice, e.g. ``"alpha2=asin(1/6)"``.
    ranges : two Range
        :func:`parse_ranges`.
    depth : int
        Quadtree levels (1 to :data:`MAX_DEPTH`).
    budget : float, optional
        Seconds for the whole computation: the partition stops refining at
        half of it (its critical boxes stay valid, coarser); the cells not
        certified when it runs out are ``undecided``.
    max_boxes : int, optional
        Box budget of each cusp search.
    progress : callable, optional
        ``progress(stage, done, total)`` with stage ``"partition"`` (levels)
        or ``"cells"``.

    Returns
    -------
    Cells
    """
    t0 = time.perf_counter()
    if not 1 <= depth <= MAX_DEPTH:
        raise InputError(f"--depth must be from 1 to {MAX_DEPTH}, not {depth}")
    system = cusp_system(m, slice_text, tuple(r.name for r in ranges))
    t1 = time.perf_counter()
    part = partition(system, ranges, depth,
                     budget=None if budget is None else budget / 2,
                     progress=None if progress is None else
                     (lambda level, n: progress("partition", level + 1, depth + 1)))
    labels = _labels(part)
    t2 = time.perf_counter()
    cells = {}
    for lv, i, j, _ in part.regular:
        s = 2 ** (depth - lv)
        cid = int(labels[i * s, j * s])
        lo, hi = part.box(lv, i, j)
        area = (hi[0] - lo[0]) * (hi[1] - lo[1])
        c = cells.setdefault(cid, {"id": cid, "boxes": 0, "area": Fraction(0),
                                   "bbox": [list(lo), list(hi)], "best": None})
        c["boxes"] += 1
        c["area"] += area
        for d in range(2):
            c["bbox"][0][d] = min(c["bbox"][0][d], lo[d])
            c["bbox"][1][d] = max(c["bbox"][1][d], hi[d])
        if c["best"] is None or area > c["best"][0]:
            c["best"] = (area, lo, hi)
    out = []
    names = [r.name for r in ranges]
    for n, cid in enumerate(sorted(cells)):
        c = cells[cid]
        _, lo, hi = c["best"]
        point = {nm: (a + b) / 2 for nm, a, b in zip(names, lo, hi)}
        row = {"id": cid, "point": point, "area": c["area"], "boxes": c["boxes"],
               "bbox": {nm: (c["bbox"][0][d], c["bbox"][1][d])
                        for d, nm in enumerate(names)}}
        if budget is not None and time.perf_counter() - t0 > budget:
            row.update(count=None, status="undecided", seconds=0.0, boxes_examined=0,
                       message="not computed: the time budget ran out")
        else:
            res = count_at(system, point, max_boxes=max_boxes)
            row.update(count=res["count"], status=res["status"], seconds=res["seconds"],
                       boxes_examined=res["boxes_examined"], message=res["message"])
        out.append(row)
        if progress is not None:
            progress("cells", n + 1, len(cells))
    t3 = time.perf_counter()
    return Cells(system, part, labels, out,
                 {"derive": t1 - t0, "partition": t2 - t1, "cells": t3 - t2,
                  "total": t3 - t0})

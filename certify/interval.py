"""A Python interval type with tightest IEEE 1788-2015 arithmetic.

:class:`Interval` is the user-facing interval type. Its ``+ - * /``,
:func:`sqr`, :func:`sqrt` and :func:`pown` are *tightest* in the sense of IEEE
1788-2015 (the smallest float64 interval holding the exact range; exact
results stay exact), and :func:`sin` / :func:`cos` are tightest unless an arb
precision cap is reached (see :mod:`certify.tight`, which holds the
pure-Python bodies). The Numba kernels of :mod:`certify.intervals`, which the
box classifiers call in their hot loops, keep their cheaper widening by one
or two ulps for speed, so this class no longer calls them for arithmetic;
the tests check the kernels' enclosures against exact values on their own and
check, for random intervals, that every kernel result contains the tight
result of this class.

Semantics follow IEEE 1788-2015 for *bare* intervals (set-based flavour):

* an interval is a closed connected set of reals ``[lo, hi]``; unbounded ends
  are ``-inf`` / ``+inf`` and are not members; :meth:`Interval.empty` and
  :meth:`Interval.entire` are the empty set and the real line (10.5.2);
* ``-0.0`` and ``+0.0`` are the same real: an interval is stored with ``+0.0``
  ends, and :attr:`Interval.inf` returns ``-0.0`` for a zero lower bound as the
  standard's ``inf`` operation does (12.12.8);
* the operations of Table 9.1 are the hulls of the exact images: ``0 * x =
  [0, 0]`` even for unbounded ``x``; ``x / y`` is the hull of ``{a / b : a in
  x, b in y, b != 0}``, so ``y = [0, 0]`` gives the empty set, ``[0, 0] / y =
  [0, 0]`` for any other ``y``, and a divisor holding 0 gives a half-line
  (``[1, 2] / [0, 1] = [1, inf]``, ``[0, 2] / [0, 1] = [0, inf]``) or the
  whole line (0 inside the divisor, or inside ``x`` with 0 an end of the
  divisor); ``sqrt`` is taken over
  ``x`` intersected with ``[0, inf)``; ``pown(x, n)`` for ``n < 0`` excludes
  0, so ``pown([0, 0], -1)`` is empty;
* comparisons answer only what is certain (Table 9.3): ``x < y`` is ``True``
  exactly when every point of ``x`` is below every point of ``y``; ``False``
  means "not certain", never "certainly not" (use :func:`possibly_lt` for
  that question). ``==`` is equality of sets.

Exact inputs
------------
Every number is enclosed exactly. A float (also ``numpy.float16`` /
``float32`` / ``float64``) is its own point; any other real (Python ``int`` of
any size, numpy integers, ``numpy.longdouble``, ``Fraction``, ``Decimal``,
python-flint ``fmpz`` / ``fmpq``, mpmath ``mpf`` when mpmath is loaded, any
``numbers.Rational``, any ``numbers.Real`` with ``as_integer_ratio``) becomes
its two neighbouring floats when it is not a float; an ``arb`` ball becomes
the hull of its ends rounded outward. Other types (complex numbers, strings,
``numpy.bool_``, ``acb``, a ``numbers.Real`` with no exact conversion) are
refused with a one-line ``TypeError``; the alternative, ``float(v)``, is
what made ``Interval(np.int64(2**53 + 1))`` miss its value. Comparisons and ``in`` with such numbers are
decided exactly, not on the enclosure: for a real ``v`` strictly between
consecutive floats ``f < v < g`` and a float ``t``, ``t < v`` iff ``t < g``
and ``t <= v`` iff ``t <= f``, so the two neighbours are all it takes. An arb
ball in a comparison or after ``in`` stands for an unknown point of the ball
(``ball in x`` is ``True`` when the whole ball is inside). NaN numbers act as
the empty set in comparisons and ``in``; a number equal to ``+-inf`` is not a
real (``ValueError`` as an operand, never ``in`` an interval).

Examples
--------
>>> Interval(1, 2) + Interval(3)
Interval(4.0, 5.0)
>>> Interval(1) / 3
Interval(0.3333333333333333, 0.33333333333333337)
>>> 2**53 + 1 in Interval(2.0**53)
False
>>> Interval(0) / Interval(-1, 1)
Interval(0.0, 0.0)
"""
from __future__ import annotations

import math
import sys
from decimal import Decimal
from fractions import Fraction
from numbers import Integral, Rational, Real

import flint
import numpy as np

from . import intervals as ia
from . import tight
from .tight import BIG, TINY, dyadic_pair, int_pair, rat_pair

_NAN4 = (math.nan,) * 4


def _zero(v: float) -> float:
    return 0.0 if v == 0.0 else v


class Interval:
    """A closed interval ``[lo, hi]`` of reals with tightest float64 arithmetic.

    Parameters
    ----------
    lo, hi : real number or Interval
        Ends, ``lo <= hi``; ``Interval(v)`` is the smallest interval holding
        ``v`` (the point ``[v, v]`` for a float). A number that is not a float
        is enclosed exactly by its two neighbouring floats (module notes);
        ``lo = +inf``, ``hi = -inf`` and NaN ends are refused with a
        ``ValueError``, unsupported types with a ``TypeError``.

    Examples
    --------
    >>> Interval(1, 2) + Interval(3)
    Interval(4.0, 5.0)
    >>> Interval(1, 2) / Interval(0, 1)
    Interval(1.0, inf)
    >>> Interval(2**53 + 1)
    Interval(9007199254740992.0, 9007199254740994.0)
    >>> Interval(2**53 + 4) <= 2**53 + 3
    False
    """

    __slots__ = ("_t",)

    def __init__(self, lo, hi=None):
        if hi is None:
            hi = lo
        lo_f = _ends(lo)[0]
        hi_f = _ends(hi)[3]
        if math.isnan(lo_f) or math.isnan(hi_f):
            raise ValueError("an interval end is NaN; use Interval.empty() for the empty set")
        if lo_f > hi_f:
            raise ValueError(f"Interval({lo!r}, {hi!r}): lower end above upper end")
        if lo_f == math.inf or hi_f == -math.inf:
            raise ValueError("an interval cannot start at +inf or end at -inf")
        self._t = (_zero(lo_f), _zero(hi_f))

    # --- construction --------------------------------------------------------
    @classmethod
    def _of(cls, t) -> "Interval":
        obj = object.__new__(cls)
        obj._t = t if math.isnan(t[0]) else (_zero(t[0]), _zero(t[1]))
        return obj

    @classmethod
    def empty(cls) -> "Interval":
        """The empty set (IEEE 1788-2015, 10.5.2)."""
        return cls._of(ia.EMPTY)

    @classmethod
    def entire(cls) -> "Interval":
        """The whole real line (IEEE 1788-2015, 10.5.2)."""
        return cls._of(ia.ENTIRE)

    @classmethod
    def hull(cls, *values) -> "Interval":
        """The smallest interval holding all ``values`` (numbers or intervals).

        IEEE 1788-2015 ``convexHull`` (9.3), extended to any number of
        arguments; a number that is not a float adds its enclosure.

        Examples
        --------
        >>> Interval.hull(1, Interval(3, 4), -2)
        Interval(-2.0, 4.0)
        """
        parts = [_as_interval(v) for v in values]
        parts = [p for p in parts if not p.is_empty()]
        if not parts:
            return cls.empty()
        return cls._of((min(p._t[0] for p in parts), max(p._t[1] for p in parts)))

    # --- queries -------------------------------------------------------------
    @property
    def lo(self) -> float:
        """The lower end as stored (``+0.0`` for zero, NaN if empty; :attr:`inf` is IEEE's)."""
        return self._t[0]

    @property
    def hi(self) -> float:
        """The upper end as stored (``+0.0`` for zero, NaN if empty; :attr:`sup` is IEEE's)."""
        return self._t[1]

    @property
    def inf(self) -> float:
        """IEEE 1788 ``inf``: the lower end, ``-0.0`` for zero, ``+inf`` if empty."""
        if self.is_empty():
            return math.inf
        return -0.0 if self._t[0] == 0.0 else self._t[0]

    @property
    def sup(self) -> float:
        """IEEE 1788 ``sup``: the upper end, ``+0.0`` for zero, ``-inf`` if empty."""
        if self.is_empty():
            return -math.inf
        return self._t[1]

    def as_tuple(self) -> tuple:
        """``(lo, hi)``, the pair the kernels of :mod:`certify.intervals` take.

        Examples
        --------
        >>> Interval(1, 2).as_tuple()
        (1.0, 2.0)
        """
        return self._t

    def is_empty(self) -> bool:
        """Whether this is the empty set (IEEE 1788 ``isEmpty``)."""
        return math.isnan(self._t[0])

    def is_entire(self) -> bool:
        """Whether this is the whole real line (IEEE 1788 ``isEntire``)."""
        return self._t == ia.ENTIRE

    def is_bounded(self) -> bool:
        """Whether both ends are finite (IEEE 1788 ``isCommonInterval``), or empty."""
        return self.is_empty() or (math.isfinite(self._t[0]) and math.isfinite(self._t[1]))

    def width(self) -> float:
        """The smallest float ``>= hi - lo`` (IEEE 1788 ``wid``; NaN if empty).

        Examples
        --------
        >>> Interval(0.1, 0.3).width()
        0.19999999999999998
        """
        if self.is_empty():
            return math.nan
        return tight.add_up(self._t[1], -self._t[0])

    def mid(self) -> float:
        """A float inside the interval near its midpoint (IEEE 1788 ``mid``)."""
        lo, hi = self._t
        if self.is_empty():
            return math.nan
        if lo == -math.inf and hi == math.inf:
            return 0.0
        if lo == -math.inf:
            return -BIG
        if hi == math.inf:
            return BIG
        return min(max(0.5 * lo + 0.5 * hi, lo), hi)

    def sign(self) -> int:
        """Three-valued sign: +1 or -1 when certain, 0 when undecided or empty."""
        return int(ia.sign(self._t))

    def __contains__(self, x) -> bool:
        """Exact membership of a real number (``x`` an interval: ``x`` a subset).

        Examples
        --------
        >>> Fraction(1, 3) in Interval(1) / 3
        True
        >>> 2**53 + 1 in Interval(2.0**53, 2.0**53 + 2)
        True
        >>> Fraction(1, 10) in Interval(0.1, 1)
        False
        """
        if self.is_empty():
            return False
        if isinstance(x, Interval):
            return x.subset(self)
        a1, _, _, b2 = _ends(x)
        if math.isnan(a1) or (a1 == b2 and math.isinf(a1)):
            return False
        return self._t[0] <= a1 and b2 <= self._t[1]

    def subset(self, other) -> bool:
        """Whether every point of ``self`` lies in ``other`` (``subset``, Table 9.3)."""
        a1, a2, b1, b2 = _operand(other)
        if self.is_empty():
            return True
        if math.isnan(a1):
            return False
        return a2 <= self._t[0] and self._t[1] <= b1

    def isdisjoint(self, other) -> bool:
        """Whether ``self`` and ``other`` share no point (``disjoint``, Table 9.3)."""
        a1, a2, b1, b2 = _operand(other)
        if self.is_empty() or math.isnan(a1):
            return True
        return self._t[1] < a2 or b1 < self._t[0]

    def intersection(self, other) -> "Interval":
        """``self`` intersected with ``other`` (``intersection``, 9.3).

        Tight for intervals; a number that is not a float gives the
        enclosure of the point (or the empty set when it is not in ``self``).
        """
        if self.isdisjoint(other):
            return Interval.empty()
        return Interval._of(ia.intersect(self._t, _as_interval(other)._t))

    # --- comparisons: certain answers only ----------------------------------
    def __eq__(self, other) -> bool:
        """Equality of sets (IEEE 1788 ``equal``): a number ``v`` equals only ``[v, v]``,
        so never an interval when it is not a float (no float interval is ``{v}``)."""
        try:
            a1, a2, b1, b2 = _operand(other)
        except TypeError:
            return NotImplemented
        if self.is_empty() or math.isnan(a1):
            return self.is_empty() and math.isnan(a1)
        return a1 == a2 == self._t[0] and b1 == b2 == self._t[1]

    def __hash__(self):
        return hash(("Interval",) + (self._t if not self.is_empty() else ("empty",)))

    # With the ends of ``other`` enclosed as (a1, a2) (lower) and (b1, b2)
    # (upper), a float t satisfies t < A iff t < a2 and t <= A iff t <= a1
    # (module notes): the comparisons below are exact for any real ends.
    def __lt__(self, other) -> bool:
        a1, a2, b1, b2 = _operand(other)
        return not self.is_empty() and not math.isnan(a1) and self._t[1] < a2

    def __le__(self, other) -> bool:
        a1, a2, b1, b2 = _operand(other)
        return not self.is_empty() and not math.isnan(a1) and self._t[1] <= a1

    def __gt__(self, other) -> bool:
        a1, a2, b1, b2 = _operand(other)
        return not self.is_empty() and not math.isnan(a1) and b1 < self._t[0]

    def __ge__(self, other) -> bool:
        a1, a2, b1, b2 = _operand(other)
        return not self.is_empty() and not math.isnan(a1) and b2 <= self._t[0]

    # --- arithmetic (IEEE 1788-2015 Table 9.1, tightest) --------------------
    def __add__(self, other):
        return Interval._of(tight.add(self._t, _tuple(other)))

    def __radd__(self, other):
        return Interval._of(tight.add(_tuple(other), self._t))

    def __sub__(self, other):
        return Interval._of(tight.sub(self._t, _tuple(other)))

    def __rsub__(self, other):
        return Interval._of(tight.sub(_tuple(other), self._t))

    def __mul__(self, other):
        return Interval._of(tight.mul(self._t, _tuple(other)))

    def __rmul__(self, other):
        return Interval._of(tight.mul(_tuple(other), self._t))

    def __truediv__(self, other):
        return Interval._of(tight.div(self._t, _tuple(other)))

    def __rtruediv__(self, other):
        return Interval._of(tight.div(_tuple(other), self._t))

    def __neg__(self):
        return Interval._of(ia.neg(self._t))

    def __pos__(self):
        return self

    def __pow__(self, n):
        if not isinstance(n, int):
            raise TypeError("Interval ** n takes an integer n (use certify.pown)")
        return pown(self, n)

    def __repr__(self) -> str:
        if self.is_empty():
            return "Interval.empty()"
        return f"Interval({self._t[0]!r}, {self._t[1]!r})"


# --- exact enclosure of numbers --------------------------------------------
def _point(pair: tuple) -> tuple:
    return (pair[0], pair[1], pair[0], pair[1])


def _ends(v) -> tuple:
    """``(lo_dn, lo_up, hi_dn, hi_up)``: the tightest floats around each end.

    An end that is a float gives ``dn == up``; otherwise ``dn < up`` are the
    consecutive floats around it. A number is a point (both ends the same).
    """
    t = type(v)
    if t is float:
        return (v, v, v, v)
    if t is Interval:
        lo, hi = v._t
        return (lo, lo, hi, hi)
    if t is int:
        return _point(int_pair(v))
    return _ends_other(v)


def _ends_other(v) -> tuple:
    if isinstance(v, Interval):
        lo, hi = v._t
        return (lo, lo, hi, hi)
    if isinstance(v, float):           # numpy.float64 too
        f = float(v)
        return (f, f, f, f)
    if isinstance(v, int):             # bool and int subclasses
        return _point(int_pair(int(v)))
    if isinstance(v, Fraction):
        return _point(rat_pair(v.numerator, v.denominator))
    if isinstance(v, np.integer):
        return _point(int_pair(int(v)))
    if isinstance(v, np.floating):
        if v.dtype.itemsize <= 8 or not np.isfinite(v):
            f = float(v)               # float16 / float32 / float64: exact
            return (f, f, f, f)
        p, q = v.as_integer_ratio()    # longdouble (x87 extended or quad)
        return _point(rat_pair(int(p), int(q)))
    if isinstance(v, Decimal):
        return _point(_decimal_pair(v))
    if isinstance(v, flint.arb):
        return _arb_ends(v)
    if isinstance(v, flint.fmpz):
        return _point(int_pair(int(v)))
    if isinstance(v, flint.fmpq):
        return _point(rat_pair(int(v.p), int(v.q)))
    mp = sys.modules.get("mpmath")     # optional: loaded if v is an mpf
    if mp is not None and isinstance(v, mp.mpf):
        if not mp.isfinite(v):
            f = float(v)
            return (f, f, f, f)
        m, e = v.man_exp               # the mantissa without its sign
        m = -int(m) if v < 0 else int(m)
        return _point(dyadic_pair(m, int(e)))
    if isinstance(v, Integral):
        return _point(int_pair(int(v)))
    if isinstance(v, Rational):
        return _point(rat_pair(int(v.numerator), int(v.denominator)))
    if isinstance(v, Real) and hasattr(v, "as_integer_ratio"):
        try:
            p, q = v.as_integer_ratio()
        except (ValueError, OverflowError):   # NaN or an infinity
            f = float(v)
            return (f, f, f, f)
        return _point(rat_pair(int(p), int(q)))
    name = type(v).__qualname__
    if type(v).__module__ != "builtins":
        name = f"{type(v).__module__.split('.')[0]}.{name}"
    raise TypeError(
        f"cannot enclose a {name} exactly in an Interval (use a float, "
        "int, Fraction, Decimal, numpy real scalar, flint fmpz/fmpq/arb or mpmath mpf)")


def _decimal_pair(v: Decimal) -> tuple:
    if v.is_nan():
        return (math.nan, math.nan)
    if v.is_infinite():
        f = -math.inf if v < 0 else math.inf
        return (f, f)
    if v == 0:
        return (0.0, 0.0)
    # |v| in [10^a, 10^(a+1)): skip building 10^a for exponents far outside
    # the float range (Decimal('1e999999999') is valid)
    a = v.adjusted()
    if a > 308:
        return (BIG, math.inf) if v > 0 else (-math.inf, -BIG)
    if a < -325:
        return (0.0, TINY) if v > 0 else (-TINY, 0.0)
    p, q = v.as_integer_ratio()
    return rat_pair(p, q)


def _arb_ends(b) -> tuple:
    """The ends ``mid -+ rad`` of an arb ball, each enclosed tightly.

    They are computed with integers from the exact midpoint and radius, not
    with ``lower()`` / ``upper()``, which round to the context precision and
    would cost tightness (and exactness of comparisons) at 53 bits.
    """
    if b.is_nan():
        return _NAN4
    if not b.is_finite():
        if not b.rad().is_finite():    # [+/- inf]: no bound at all
            return (-math.inf, -math.inf, math.inf, math.inf)
        f = math.inf if b.mid() > 0 else -math.inf
        return (f, f, f, f)
    m1, e1 = (int(x) for x in b.mid().man_exp())
    m2, e2 = (int(x) for x in b.rad().man_exp())
    if m2 == 0:
        return _point(dyadic_pair(m1, e1))
    e = min(e1, e2)
    span = max(e1 + abs(m1).bit_length(), e2 + m2.bit_length()) - e
    if span > 1 << 16:
        # one of mid and rad is below the other by 2^-65536: the smaller one
        # only moves the ends inside a gap of floats; round outward at 256 bits
        with flint.ctx.workprec(256):
            return tight.arb_bounds(b)
    m1 <<= e1 - e
    m2 <<= e2 - e
    lo, hi = dyadic_pair(m1 - m2, e), dyadic_pair(m1 + m2, e)
    return (lo[0], lo[1], hi[0], hi[1])


def _operand(v) -> tuple:
    """:func:`_ends` of an operand, refusing a number equal to +-inf."""
    e = _ends(v)
    if e[0] == e[3] and math.isinf(e[0]) and not isinstance(v, Interval):
        raise ValueError("an infinite number is not a real; use Interval.entire()")
    return e


def _tuple(v) -> tuple:
    """The (outward) enclosure ``(lo, hi)`` of an operand."""
    if type(v) is Interval:
        return v._t
    e = _operand(v)
    return (e[0], e[3])


def _as_interval(v) -> Interval:
    if isinstance(v, Interval):
        return v
    return Interval._of(_tuple(v))


def possibly_lt(x, y) -> bool:
    """True unless ``x < y`` is certainly false (some point of x is below some of y).

    Exact when ``x`` or ``y`` is an interval or a float; two other numbers
    strictly between the same two consecutive floats are answered ``True``
    (the floats cannot order them, and ``True`` is the sound answer here).

    Examples
    --------
    >>> possibly_lt(Interval(0, 2), Interval(1, 3)), possibly_lt(Interval(2, 3), 2)
    (True, False)
    """
    xa1, xa2, _, _ = _operand(x)
    _, _, yb1, yb2 = _operand(y)
    if math.isnan(xa1) or math.isnan(yb1):
        return False
    if xa1 == xa2:                     # inf x is a float
        return xa1 < yb2
    if yb1 == yb2:                     # sup y is a float
        return xa1 < yb1
    return xa1 < yb1 or (xa1, xa2) == (yb1, yb2)


def sqr(x) -> Interval:
    """``x ** 2``, tightest, never below 0 (IEEE 1788-2015 ``sqr``, Table 9.1).

    Examples
    --------
    >>> sqr(Interval(-2, 3))
    Interval(0.0, 9.0)
    """
    return Interval._of(tight.sqr(_tuple(x)))


def pown(x, n: int) -> Interval:
    """``x ** n`` for an integer ``n``, tightest (``pown``, Table 9.1).

    ``pown(x, 0) = [1, 1]``; for ``n < 0`` the point 0 is left out, so
    ``pown([0, 0], -1)`` is empty and ``pown([-1, 1], -2) = [1, inf]``.

    Examples
    --------
    >>> pown(Interval(-2, 3), 3)
    Interval(-8.0, 27.0)
    >>> pown(Interval(3), -1)
    Interval(0.3333333333333333, 0.33333333333333337)
    """
    if not isinstance(n, int):
        raise TypeError("pown takes an integer power")
    return Interval._of(tight.pown(_tuple(x), n))


def sqrt(x) -> Interval:
    """Square root of ``x`` intersected with ``[0, inf)``, tightest (empty if ``x < 0``).

    Examples
    --------
    >>> sqrt(Interval(4, 9))
    Interval(2.0, 3.0)
    >>> sqrt(Interval(2))
    Interval(1.414213562373095, 1.4142135623730951)
    """
    return Interval._of(tight.sqrt(_tuple(x)))


def sin(x) -> Interval:
    """``sin`` over ``x``, tightest (at most one ulp wider past arb's precision cap).

    Computed with python-flint arb balls, with a rigorous argument reduction
    at any magnitude (:func:`certify.tight.trig`).

    Examples
    --------
    >>> sin(Interval(113 * 2.0**76))
    Interval(0.21772528523431073, 0.21772528523431076)
    >>> sin(Interval(0, 2))
    Interval(0.0, 1.0)
    """
    return Interval._of(tight.trig(_tuple(x), True))


def cos(x) -> Interval:
    """``cos`` over ``x``, tightest (at most one ulp wider past arb's precision cap).

    Examples
    --------
    >>> cos(Interval(0))
    Interval(1.0, 1.0)
    """
    return Interval._of(tight.trig(_tuple(x), False))

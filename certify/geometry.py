"""The RPR-2PRR geometry p = (l2, l3, a, b) (paper, Fig. 1 and eq. 10)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from functools import lru_cache

import numpy as np

from .errors import InputError
from .labels import decode

PAPER = (3.0, 3.0, 1.0, 1.0)
#: the paper's joint slice (Fig. 7, 8: alpha2 = asin(1/6), where its cusps are
#: drawn): the default slice of ``udom cusps``, ``udom atlas`` and the report
PAPER_JOINT_SLICE = "alpha2=asin(1/6)"
NAMES = ("l2", "l3", "a", "b")


@dataclass(frozen=True)
class Constants:
    """Enclosures ``(lo, hi)`` of the geometry's lengths and derived constants.

    ``c = a + b`` is the platform length of eq. (10) as read in docs/model.md
    (``f(phi) = (K - c cos phi)^2 + (y - a sin phi)^2 - rho1^2``); ``a2``, ``c2``
    are the squares and ``c2_a2 = c^2 - a^2`` (the third derivative of ``f``).
    """

    l2: tuple
    l3: tuple
    a: tuple
    b: tuple
    c: tuple
    a2: tuple
    c2: tuple
    c2_a2: tuple


@lru_cache(maxsize=64)
def _constants(q: tuple) -> Constants:
    from .interval import Interval   # the one exact-to-float enclosure of the package
    l2, l3, a, b = q
    c = a + b
    vals = dict(l2=l2, l3=l3, a=a, b=b, c=c, a2=a * a, c2=c * c, c2_a2=c * c - a * a)
    return Constants(**{k: Interval(v).as_tuple() for k, v in vals.items()})


@dataclass(frozen=True)
class Geometry:
    """Lengths of the RPR-2PRR robot.

    Parameters
    ----------
    l2, l3 : float
        Lengths of the two PRR legs (paper: 3).
    a, b : float
        Platform lengths of eq. (10) (paper: 1).

    Notes
    -----
    The paper fixes ``l2 = l3 = 3, a = b = 1`` (section IV.A); every
    function of the package takes a geometry and uses these values only as
    the default.
    """

    l2: float = PAPER[0]
    l3: float = PAPER[1]
    a: float = PAPER[2]
    b: float = PAPER[3]

    def __post_init__(self):
        for name in NAMES:
            v = getattr(self, name)
            try:
                f = float(v)
            except (TypeError, ValueError):
                raise InputError(f"geometry {name}={v!r} is not a number; "
                                 "give four positive lengths, e.g. l2=3,l3=3,a=1,b=1")
            if not math.isfinite(f) or f <= 0.0:
                raise InputError(f"geometry {name}={v!r} must be a positive finite "
                                 "length, e.g. l2=3,l3=3,a=1,b=1")
            object.__setattr__(self, name, f)

    def as_array(self) -> np.ndarray:
        """``[l2, l3, a, b]`` as float64, the layout every kernel takes."""
        return np.array([self.l2, self.l3, self.a, self.b], dtype=np.float64)

    def as_fractions(self) -> tuple[Fraction, ...]:
        """The exact rational values of the four floats (for the exact layer)."""
        return tuple(Fraction(getattr(self, n)) for n in NAMES)

    def as_dict(self) -> dict:
        return {n: getattr(self, n) for n in NAMES}

    def decode(self, space: int, code: int) -> dict:
        """The label fields of a code of this robot's maps
        (:func:`certify.labels.decode`); a mechanism's maps decode with
        :meth:`octree.design.Design.decode`, the same call."""
        return decode(space, code)

    @property
    def enclosed(self) -> "Constants":
        """Float enclosures of the lengths and of every constant derived from them.

        The four lengths are floats and are the geometry exactly; a constant
        combined from them (``c = a + b``, ``a^2``...) is in general not a float
        (``0.1 + 0.2``), so it is computed exactly in rationals and enclosed by
        its neighbouring floats here, once, for every proof. Combining in
        round-to-nearest and trusting the result was right only for dyadic
        geometries such as the paper's.

        Examples
        --------
        >>> from fractions import Fraction
        >>> k = Geometry(a=0.1, b=0.2).enclosed
        >>> k.c[0] < Fraction(0.1) + Fraction(0.2) < k.c[1]
        True
        >>> Geometry().enclosed.c
        (2.0, 2.0)
        """
        return _constants(self.as_fractions())

    @property
    def rho_max(self) -> float:
        """Upper bound of rho1 over the reachable workspace.

        ``rho1 = |(K - (a+b) cos phi, y - a sin phi)|`` with ``|K| < l3`` and
        ``|y| < l2`` (docs/model.md), so ``rho1 < hypot(l3 + a + b, l2 + a)`` by the
        triangle inequality; no joint point beyond it has a DKP solution.
        """
        return math.hypot(self.l3 + self.a + self.b, self.l2 + self.a)

    @classmethod
    def parse(cls, text: str | None) -> "Geometry":
        """Read ``"l2=3,l3=3,a=1,b=1"`` (missing names keep the paper's value)."""
        if text is None or not text.strip():
            return cls()
        values = dict(zip(NAMES, PAPER))
        for part in text.split(","):
            if "=" not in part:
                raise InputError(f"geometry item {part.strip()!r} is not NAME=VALUE; "
                                 "write e.g. l2=3,l3=3,a=1,b=1")
            name, val = (s.strip() for s in part.split("=", 1))
            if name not in values:
                raise InputError(f"unknown geometry name {name!r}; use l2, l3, a, b")
            try:
                values[name] = float(Fraction(val)) if "/" in val else float(val)
            except (ValueError, ZeroDivisionError):
                raise InputError(f"geometry {name}={val!r} is not a number")
        return cls(**values)

"""Outward-rounded interval arithmetic for Numba kernels.

An interval is a pair ``(lo, hi)`` of float64. Invariants (as in
IntervalArithmetic.jl's ``BareInterval``):

* a non-empty interval has ``lo <= hi``, ``lo < +inf`` and ``hi > -inf``;
  unbounded ends are stored as ``-inf`` / ``+inf`` and mean "no bound";
* the empty set is stored as ``(nan, nan)``; no other NaN bound occurs.

Rounding
--------
Every operation computes its bounds in round-to-nearest and then moves the
lower bound down and the upper bound up with :func:`_dn` / :func:`_up`, as
IntervalArithmetic.jl's ``:ulp`` mode does. Round-to-nearest errs by at most half an ulp, so
any float strictly beyond the rounded bound encloses the exact bound.
:func:`_up` computes ``x + (phi |x| + eta)`` with ``phi = 2^-53 + 2^-105``,
``eta = 2^-1074`` (Rump et al. 2009). The added amount is always more than
half an ulp of x (``RN(phi |x|) >= 2^-53 |x| (1 + 2^-52) > ulp(x)/2`` for
normal x, and ``>= eta > ulp(x)/2`` for subnormal x), so the sum rounds to
succ(x) or succ(succ(x)): strictly above x, at most two ulps wide. Infinities
are handled apart (``_dn(+inf)`` is the largest float). No FMA may contract
the two operations; fastmath is off (:mod:`certify.jit`). The rejected
alternatives: libm ``nextafter`` (exactly one ulp, but a library call, six
times slower, and it dominated the cost of every interval product); TwoSum /
TwoProd error-free transforms, which need an FMA that Numba does not expose
portably. The FPU rounding mode is never touched (Numba cannot set it, and a
changed mode would leak into NumPy), but it is checked: :func:`require_nearest`
refuses a process whose mode another library changed (maps and certificates
call it). Results that are exact by construction (a product with a zero factor,
the clamps 0 and +-1 of sqrt, sin and cos) are not widened.

sin and cos
-----------
We assume the platform libm returns ``sin`` and ``cos`` within 1 ulp of the
true value for every finite argument (glibc documents at most 1 ulp for both
on x86-64, with exact argument reduction). Each endpoint value is widened by
:data:`TRIG_ULPS` = 2 ulps, covering that bound with a margin. Whether an
extremum ``k pi/2`` lies inside ``[lo, hi]`` is decided with the float value
of pi and a relative safety margin of 1e-12 that can only make the test answer
"yes" more often (including an extremum that is not there only widens the
result); arguments beyond 2**40 in magnitude give ``[-1, 1]``.
"""
import math

import numpy as np
from numba import prange

from .jit import jit, pjit

EMPTY = (math.nan, math.nan)
ENTIRE = (-math.inf, math.inf)
#: ulps of widening applied to each libm sin/cos value (see module notes)
TRIG_ULPS = 2
_TRIG_BIG = 2.0 ** 40


# --- the rounding primitive ------------------------------------------------
#: phi = u (1 + 2u) with u = 2**-53, and eta = 2**-1074, the smallest subnormal
PHI = 2.0 ** -53 + 2.0 ** -105
ETA = 5e-324
_BIG = 1.7976931348623157e308


@jit
def _step(x):
    # d = RN(RN(phi |x|) + eta) > ulp(x) / 2 for every finite x (module notes)
    return abs(x) * PHI + ETA


@jit
def _dn(x):
    """A float below ``x``: at most two floats down (``-inf`` stays ``-inf``).

    ``x - (phi |x| + eta)`` in round-to-nearest (Rump, Zimmermann, Boldo and
    Melquiond, BIT 49, 2009): the subtracted amount exceeds half an ulp of x,
    so the result is pred(x) or pred(pred(x)), never x. Six times faster than
    libm's ``nextafter``, which is what made interval products slow.
    """
    if math.isinf(x):
        return x if x < 0.0 else _BIG
    return x - _step(x)


@jit
def _up(x):
    """A float above ``x``: at most two floats up (``+inf`` stays ``+inf``)."""
    if math.isinf(x):
        return x if x > 0.0 else -_BIG
    return x + _step(x)


#: the public names of the rounding primitive (the kernels here use the short ones)
round_down = _dn
round_up = _up


# --- the rounding mode the primitive assumes -------------------------------------
@jit
def _nearest(one, tiny):
    # run time operands (no constant folding): 1 + 2^-60 and -1 - 2^-60 round to
    # +-1 in round-to-nearest only (upwards / downwards they move one float), and
    # 1 - 2^-60 rounds to 1 (towards zero or downwards it is pred(1))
    return one + tiny == one and -one - tiny == -one and one - tiny == one


@pjit
def _nearest_threads(one, tiny, out):
    for i in prange(out.shape[0]):
        out[i] = _nearest(one, tiny)


def require_nearest():
    """Raise :class:`certify.errors.RoundingModeError` unless this thread and the
    kernels' worker threads round to nearest.

    :func:`_dn` and :func:`_up` widen a bound computed in round-to-nearest;
    upwards, ``x - step`` rounds back to ``x``, and a lower bound computed upwards
    lies above the exact value: every enclosure would be wrong. The mode is a
    property of each thread (inherited by the threads it starts), and some
    libraries change it: importing Codac sets it upwards. Checked, not reset:
    setting it from here would change the other library's arithmetic.

    >>> require_nearest()     # a fresh process rounds to nearest
    """
    from .errors import RoundingModeError
    out = np.zeros(64, dtype=np.bool_)
    _nearest_threads(1.0, 2.0 ** -60, out)
    if not (_nearest(1.0, 2.0 ** -60) and out.all()):
        raise RoundingModeError(
            "the floating-point rounding mode of this process is not round-to-nearest "
            "(a library imported here changed it; Codac does on import), and every "
            "enclosure assumes it: run udom in a process that does not import it")


#: pi and 2 pi enclosed, for every proof that needs them (one place). The float
#: nearest pi, 0x1.921fb54442d18p+1, lies below pi and its successor above it,
#: and doubling a float is exact, so both are the tightest float enclosures
#: (tests/test_intervals.py checks them against arb). Building them at each use
#: with round_down/round_up would be two ulps wide and written many times.
PI = (math.pi, math.nextafter(math.pi, math.inf))
TWO_PI = (2.0 * PI[0], 2.0 * PI[1])


@jit
def is_empty(a):
    return math.isnan(a[0])


# --- arithmetic -------------------------------------------------------------
@jit
def add(a, b):
    """``a + b``, outward rounded."""
    if math.isnan(a[0]) or math.isnan(b[0]):
        return EMPTY
    return (_dn(a[0] + b[0]), _up(a[1] + b[1]))


@jit
def neg(a):
    """``-a`` (exact)."""
    return (-a[1], -a[0])


@jit
def sub(a, b):
    """``a - b``, outward rounded."""
    if math.isnan(a[0]) or math.isnan(b[0]):
        return EMPTY
    return (_dn(a[0] - b[1]), _up(a[1] - b[0]))


@jit
def _mul_dn(x, y):
    # 0 * anything is 0 in set-based semantics (0 * inf is NaN in IEEE 754)
    if x == 0.0 or y == 0.0:
        return 0.0
    return _dn(x * y)


@jit
def _mul_up(x, y):
    if x == 0.0 or y == 0.0:
        return 0.0
    return _up(x * y)


@jit
def mul(a, b):
    """``a * b``, outward rounded.

    The classical case split on the signs of the ends: two rounded products
    where the signs are known, four only when both intervals hold 0 inside
    (the rejected alternative, min / max of all four products, costs eight
    roundings every time). Zero ends multiply to exact zeros, so
    ``[0, 0] * [-inf, inf] = [0, 0]`` as IEEE 1788 requires.
    """
    if math.isnan(a[0]) or math.isnan(b[0]):
        return EMPTY
    a1, a2 = a
    b1, b2 = b
    if a1 >= 0.0:
        if b1 >= 0.0:
            return (_mul_dn(a1, b1), _mul_up(a2, b2))
        if b2 <= 0.0:
            return (_mul_dn(a2, b1), _mul_up(a1, b2))
        return (_mul_dn(a2, b1), _mul_up(a2, b2))
    if a2 <= 0.0:
        if b1 >= 0.0:
            return (_mul_dn(a1, b2), _mul_up(a2, b1))
        if b2 <= 0.0:
            return (_mul_dn(a2, b2), _mul_up(a1, b1))
        return (_mul_dn(a1, b2), _mul_up(a1, b1))
    if b1 >= 0.0:
        return (_mul_dn(a1, b2), _mul_up(a2, b2))
    if b2 <= 0.0:
        return (_mul_dn(a2, b1), _mul_up(a1, b1))
    return (min(_mul_dn(a1, b2), _mul_dn(a2, b1)), max(_mul_up(a1, b1), _mul_up(a2, b2)))


@jit
def scale(c, a):
    """``c * a`` for a float ``c`` taken as exact."""
    return mul((c, c), a)


@jit
def _div_dn(x, y):
    if x == 0.0:
        return 0.0
    q = x / y
    if q == 0.0 and math.isinf(y):  # finite / inf is exactly 0; an underflow is not
        return 0.0
    return _dn(q)


@jit
def _div_up(x, y):
    if x == 0.0:
        return 0.0
    q = x / y
    if q == 0.0 and math.isinf(y):
        return 0.0
    return _up(q)


@jit
def div(a, b):
    """``a / b`` with IEEE 1788 bare-interval semantics.

    A divisor containing 0 gives the hull of the quotient set: the empty set
    for ``b = [0, 0]``, a half-line when 0 is an end of ``b`` and ``a`` has
    one sign, the whole line otherwise.
    """
    if math.isnan(a[0]) or math.isnan(b[0]):
        return EMPTY
    alo, ahi = a
    blo, bhi = b
    if blo == 0.0 and bhi == 0.0:
        return EMPTY
    if blo > 0.0:
        if alo >= 0.0:
            return (_div_dn(alo, bhi), _div_up(ahi, blo))
        if ahi <= 0.0:
            return (_div_dn(alo, blo), _div_up(ahi, bhi))
        return (_div_dn(alo, blo), _div_up(ahi, blo))
    if bhi < 0.0:
        if alo >= 0.0:
            return (_div_dn(ahi, bhi), _div_up(alo, blo))
        if ahi <= 0.0:
            return (_div_dn(ahi, blo), _div_up(alo, bhi))
        return (_div_dn(ahi, bhi), _div_up(alo, bhi))
    # 0 in b
    if alo <= 0.0 <= ahi:
        return ENTIRE
    if blo == 0.0:  # b = [0, bhi], bhi > 0
        if ahi < 0.0:
            return (-math.inf, _div_up(ahi, bhi))
        return (_div_dn(alo, bhi), math.inf)
    if bhi == 0.0:  # b = [blo, 0], blo < 0
        if ahi < 0.0:
            return (_div_dn(ahi, blo), math.inf)
        return (-math.inf, _div_up(alo, blo))
    return ENTIRE


@jit
def _pow_up(x, n):
    # x >= 0: upper bound of x**n by n-1 up-rounded products
    if n == 0:
        return 1.0
    p = x
    for _ in range(n - 1):
        p = _mul_up(p, x)
    return p


@jit
def _pow_dn(x, n):
    if n == 0:
        return 1.0
    p = x
    for _ in range(n - 1):
        p = _mul_dn(p, x)
    return max(p, 0.0)


@jit
def pown(a, n):
    """``a ** n`` for an integer ``n``; even powers are tight (never < 0)."""
    if math.isnan(a[0]):
        return EMPTY
    if n == 0:
        return (1.0, 1.0)
    if n < 0:
        return div((1.0, 1.0), pown(a, -n))
    lo, hi = a
    if n % 2 == 0:
        if lo >= 0.0:
            return (_pow_dn(lo, n), _pow_up(hi, n))
        if hi <= 0.0:
            return (_pow_dn(-hi, n), _pow_up(-lo, n))
        m = max(-lo, hi)
        return (0.0, _pow_up(m, n))
    # odd: increasing
    if lo >= 0.0:
        plo = _pow_dn(lo, n)
    else:
        plo = -_pow_up(-lo, n)
    if hi >= 0.0:
        phi = _pow_up(hi, n)
    else:
        phi = -_pow_dn(-hi, n)
    return (plo, phi)


@jit
def sqr(a):
    """``a ** 2``, tight."""
    return pown(a, 2)


@jit
def sqrt(a):
    """Square root over ``a`` intersected with ``[0, inf)``."""
    if math.isnan(a[0]) or a[1] < 0.0:
        return EMPTY
    lo = max(a[0], 0.0)
    rlo = max(_dn(math.sqrt(lo)), 0.0) if lo > 0.0 else 0.0
    return (rlo, _up(math.sqrt(a[1])))


@jit
def _trig_dn(v):
    for _ in range(TRIG_ULPS):
        v = _dn(v)
    return max(v, -1.0)


@jit
def _trig_up(v):
    for _ in range(TRIG_ULPS):
        v = _up(v)
    return min(v, 1.0)


@jit
def _contains_point(lo, hi, offset, period):
    # does [lo, hi] possibly contain offset + k * period for an integer k?
    # The margin makes the answer "yes" when in doubt (sound, only wider).
    margin = 1e-12 * (1.0 + max(abs(lo), abs(hi)))
    k = math.ceil((lo - margin - offset) / period)
    return offset + k * period <= hi + margin


@jit
def _trig(a, is_sin):
    """Shared body of :func:`sin` and :func:`cos`: endpoint values widened by
    :data:`TRIG_ULPS`, then +-1 wherever an extremum may lie inside."""
    if math.isnan(a[0]):
        return EMPTY
    lo, hi = a
    if (hi - lo >= 2.0 * math.pi or not math.isfinite(lo) or not math.isfinite(hi)
            or max(abs(lo), abs(hi)) > _TRIG_BIG):
        return (-1.0, 1.0)
    # a thin interval (a point, as the certifier's corner tests use) needs one call
    if is_sin:
        vlo, top = math.sin(lo), 0.5 * math.pi
        vhi = vlo if hi == lo else math.sin(hi)
    else:
        vlo, top = math.cos(lo), 0.0
        vhi = vlo if hi == lo else math.cos(hi)
    rlo = _trig_dn(min(vlo, vhi))
    rhi = _trig_up(max(vlo, vhi))
    if _contains_point(lo, hi, top, 2.0 * math.pi):
        rhi = 1.0
    if _contains_point(lo, hi, top - math.pi, 2.0 * math.pi):
        rlo = -1.0
    return (rlo, rhi)


@jit
def cos(a):
    """Enclosure of ``cos`` over ``a`` (libm error covered, see notes)."""
    return _trig(a, False)


@jit
def sin(a):
    """Enclosure of ``sin`` over ``a`` (libm error covered, see notes)."""
    return _trig(a, True)


# --- three-valued sign -----------------------------------------------------
@jit
def sign(a):
    """+1 if ``a > 0`` certainly, -1 if ``a < 0`` certainly, else 0."""
    if math.isnan(a[0]):
        return 0
    if a[0] > 0.0:
        return 1
    if a[1] < 0.0:
        return -1
    return 0


# --- polynomials given as arrays -------------------------------------------
@jit
def power_table(vlo, vhi, dmax, plo, phi):
    """Enclosures of ``v_j ** e`` for every variable and ``e <= dmax``.

    The same bounds as :func:`pown` for each ``e`` (even powers tight), built
    incrementally: the rounded powers of ``|lo|`` and ``|hi|`` are one
    rounded product apart from one exponent to the next, so a table costs
    O(dmax) products instead of O(dmax^2).
    """
    for j in range(vlo.shape[0]):
        lo, hi = vlo[j], vhi[j]
        plo[j, 0] = 1.0
        phi[j, 0] = 1.0
        if math.isnan(lo):
            for e in range(1, dmax + 1):
                plo[j, e] = math.nan
                phi[j, e] = math.nan
            continue
        al, ah = abs(lo), abs(hi)
        ldn, lup, hdn, hup = al, al, ah, ah      # |lo|^e and |hi|^e, down and up
        for e in range(1, dmax + 1):
            if e > 1:
                ldn = max(_mul_dn(ldn, al), 0.0)
                lup = _mul_up(lup, al)
                hdn = max(_mul_dn(hdn, ah), 0.0)
                hup = _mul_up(hup, ah)
            if lo >= 0.0:
                plo[j, e], phi[j, e] = ldn, hup
            elif hi <= 0.0:
                if e % 2 == 0:
                    plo[j, e], phi[j, e] = hdn, lup
                else:
                    plo[j, e], phi[j, e] = -lup, -hdn
            elif e % 2 == 0:
                plo[j, e], phi[j, e] = 0.0, max(lup, hup)
            else:
                plo[j, e], phi[j, e] = -lup, hup


@jit
def poly_enclose_table(exps, clo, chi, start, stop, plo, phi):
    """Enclose polynomial rows ``start:stop`` of a bank over a box, term by term.

    Parameters
    ----------
    exps : (M, nv) int64
        Exponents of the monomials of all polynomials of a bank.
    clo, chi : (M,) float64
        Enclosures of the exact coefficients.
    start, stop : int
        The rows of one polynomial.
    plo, phi : (nv, dmax + 1) float64
        Enclosures of the powers of the variables (:func:`power_table`).

    Notes
    -----
    This is the natural extension in the monomial basis: each monomial is a
    product of power enclosures (even powers tight), the sum outward rounded.
    """
    nv = exps.shape[1]
    s = (0.0, 0.0)
    for i in range(start, stop):
        t = (clo[i], chi[i])
        for j in range(nv):
            e = exps[i, j]
            if e > 0:
                t = mul(t, (plo[j, e], phi[j, e]))
        s = add(s, t)
    return s


@jit
def poly_enclose(exps, clo, chi, vlo, vhi):
    """Enclose one polynomial (all rows of ``exps``) over the box ``[vlo, vhi]``."""
    dmax = 0
    for i in range(exps.shape[0]):
        for j in range(exps.shape[1]):
            dmax = max(dmax, exps[i, j])
    plo = np.empty((vlo.shape[0], dmax + 1))
    phi = np.empty((vlo.shape[0], dmax + 1))
    power_table(vlo, vhi, dmax, plo, phi)
    return poly_enclose_table(exps, clo, chi, 0, exps.shape[0], plo, phi)


@jit
def intersect(a, b):
    """``a`` intersected with ``b`` (empty when disjoint)."""
    if math.isnan(a[0]) or math.isnan(b[0]):
        return EMPTY
    lo = max(a[0], b[0])
    hi = min(a[1], b[1])
    if lo > hi:
        return EMPTY
    return (lo, hi)


@jit
def poly_eval(exps, coef, v):
    """Float value of a polynomial at a point (for point labels, not proofs)."""
    m, nv = exps.shape
    s = 0.0
    for i in range(m):
        t = coef[i]
        for j in range(nv):
            e = exps[i, j]
            if e > 0:
                t *= v[j] ** e
        s += t
    return s

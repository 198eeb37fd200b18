"""Exact polynomials of the RPR-2PRR model, derived with python-flint.

Everything here is derived from the kinematic equations (eq. 10 read as in
docs/model.md) for the given geometry, never copied from the paper: the Jacobians
A = dF/dX and B = dF/dq (eq. 3) symbolically, the DKP quartic in
``t = tan(phi/2)``, its discriminant in the joint coordinates (the paper's
eq. 11, :func:`joint_discriminant`) and composed with the IK map (in the
workspace, :func:`workspace_polynomials`), where it factors as
``const * (1 + T^2)^k * S_P^2 * S_C`` (docs/model.md fact 3).

The results are turned into arrays (:class:`PolyArrays`) that the interval
kernels of :mod:`certify.intervals` evaluate, so a new geometry needs no
hand-written code. The certifier (:mod:`certify`) checks these derivations
against the paper's transcriptions.

Variables
---------
workspace trigonometric form: ``(x, y, c, s)`` with ``c = cos phi``,
``s = sin phi``; tan-half form: ``(x, y, T)`` with ``T = tan(phi/2)``;
joint: ``(rho1, y, K)`` with ``y = l2 sin alpha2`` and ``K = l3 cos alpha3``.
"""
from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from functools import lru_cache

import flint
import numpy as np

from . import exact
from .geometry import Geometry

TRIG_VARS = ("x", "y", "c", "s")
TAN_VARS = ("x", "y", "T")
JOINT_VARS = ("rho1", "y", "K")


def ring(names):
    """A lex-ordered multivariate ring over Q with these variable names."""
    return flint.fmpq_mpoly_ctx.get(tuple(names), "lex")


def to_fmpq(v: Fraction):
    """A Fraction as a flint ``fmpq``."""
    return flint.fmpq(v.numerator, v.denominator)


def det3(m):
    """Determinant of a 3x3 matrix of ring elements (cofactor expansion)."""
    return (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))


@dataclass(frozen=True)
class PolyArrays:
    """A polynomial as arrays for the Numba kernels.

    Attributes
    ----------
    names : tuple of str
        Variable names, the column order of ``exps``.
    exps : (m, nv) int64
    coef : (m,) float64, nearest float of each exact coefficient
    clo, chi : (m,) float64, an enclosure of each exact coefficient
    """

    names: tuple
    exps: np.ndarray
    coef: np.ndarray
    clo: np.ndarray
    chi: np.ndarray

    @classmethod
    def from_flint(cls, poly, names) -> "PolyArrays":
        terms = list(poly.terms())
        exps = np.array([m for m, _ in terms], dtype=np.int64).reshape(len(terms), len(names))
        coef = np.empty(len(terms))
        clo = np.empty(len(terms))
        chi = np.empty(len(terms))
        for i, (_, c) in enumerate(terms):
            q = Fraction(int(c.p), int(c.q))
            f = float(q)  # correctly rounded
            coef[i] = f
            if Fraction(f) == q:
                clo[i] = chi[i] = f
            else:
                clo[i] = np.nextafter(f, -np.inf)
                chi[i] = np.nextafter(f, np.inf)
        return cls(tuple(names), exps, coef, clo, chi)


# --- the model, symbolically ----------------------------------------------
def jacobians(geom: Geometry):
    """det A and det B of eq. (3), from eq. (10), symbolically.

    Returns
    -------
    (det_a, det_b, R) : det A in ``(x, y, c, s)``; det B in the joint sines and
    cosines ``S2 = sin alpha2, C2, C3 = cos alpha3, S3`` and ``rho1``; and the
    ring ``R`` holding both.

    Notes
    -----
    F = (l2 sin a2 - y, l3 cos a3 - b cos phi - x,
    (x - a cos phi)^2 + (y - a sin phi)^2 - rho1^2) (docs/model.md). The angle
    derivative is taken by the chain rule ``d/dphi = -s d/dc + c d/ds``
    (likewise for alpha2, alpha3).
    """
    l2, l3, a, b = (to_fmpq(v) for v in geom.as_fractions())
    R = ring(("x", "y", "c", "s", "rho1", "S2", "C2", "C3", "S3"))
    x, y, c, s, r, S2, C2, C3, S3 = R.gens()
    F = [l2 * S2 - y,
         l3 * C3 - b * c - x,
         (x - a * c) ** 2 + (y - a * s) ** 2 - r ** 2]

    def d_angle(p, cos_name, sin_name, cos_v, sin_v):
        return -sin_v * p.derivative(cos_name) + cos_v * p.derivative(sin_name)

    A = [[f.derivative("x"), f.derivative("y"), d_angle(f, "c", "s", c, s)] for f in F]
    B = [[f.derivative("rho1"), d_angle(f, "C2", "S2", C2, S2),
          d_angle(f, "C3", "S3", C3, S3)] for f in F]
    return det3(A), det3(B), R


def _quartic_coefficients(y, K, r2, a, b, one):
    """Coefficients (t^4 .. t^0) of the DKP quartic (docs/model.md), times a common factor.

    ``(u t^2 + v)^2 + (y t^2 - 2 a t + y)^2 - rho1^2 (1 + t^2)^2`` with
    ``u = K + a + b``, ``v = K - a - b``; ``one`` is the value of 1 in the
    caller's scaling (a power of 1 + T^2 in the workspace).
    """
    u = K + (a + b) * one
    v = K - (a + b) * one
    return [u * u + y * y - r2,
            -4 * a * y * one,
            2 * u * v + 4 * a * a * one * one + 2 * y * y - 2 * r2,
            -4 * a * y * one,
            v * v + y * y - r2]


def _discriminant_in_t(coeffs, R, names):
    """Discriminant in t of sum coeffs[i] t^(4-i), via flint, in ring R."""
    Rt = ring(tuple(names) + ("t",))
    gens = Rt.gens()
    t = gens[-1]
    lift = [Rt.from_dict({m + (0,): v for m, v in c.to_dict().items()}) for c in coeffs]
    quartic = sum(cf * t ** (4 - i) for i, cf in enumerate(lift))
    disc = quartic.discriminant("t")
    return R.from_dict({m[:-1]: v for m, v in disc.to_dict().items()})


@lru_cache(maxsize=32)
def joint_discriminant(geom: Geometry):
    """The DKP discriminant in joint coordinates ``(rho1, y, K)`` (eq. 11).

    Its zero set is the image pi_Q(S_P) of the parallel singularities: the
    joint points where two DKP solutions meet.
    """
    l2, l3, a, b = (to_fmpq(v) for v in geom.as_fractions())
    R = ring(JOINT_VARS)
    r, y, K = R.gens()
    coeffs = _quartic_coefficients(y, K, r * r, a, b, R.constant(1))
    return _discriminant_in_t(coeffs, R, JOINT_VARS), R


def trig_to_tan(poly, R_trig, R_tan):
    """Numerator of a (x, y, c, s) polynomial in T = tan(phi/2).

    Returns ``(P, d)`` with ``poly = P / (1 + T^2)^d``.
    """
    x, y, T = R_tan.gens()
    D = 1 + T * T
    d = max((m[2] + m[3] for m in poly.monoms()), default=0)
    out = R_tan.constant(0)
    for (i, j, k, l), cf in poly.terms():
        out += cf * x ** i * y ** j * (1 - T * T) ** k * (2 * T) ** l * D ** (d - k - l)
    return out, d


def tan_to_trig(poly, R_tan, R_trig):
    """A trigonometric polynomial with the sign of a T-polynomial.

    For ``P(x, y, T)`` of degree ``dT`` in T and ``m = ceil(dT / 2)``, returns
    ``P / (1 + T^2)^m`` written in ``(x, y, c, s)``: with ``T = s/(1+c)`` and
    ``1 + T^2 = 2/(1+c)``, ``T^k / (1+T^2)^m = s^k (1+c)^(m-k) / 2^m``, and for
    ``k > m`` the factor ``s^(2j) = (1-c)^j (1+c)^j`` (``j = k // 2``) clears the
    negative power; every term then has total degree ``m`` in ``(c, s)``. The factor ``(1+T^2)^-m`` is positive, so signs agree for
    ``phi != pi``, and the trigonometric form extends the sign continuously
    across ``phi = pi``, where the tan-half form is undefined.
    """
    x, y, c, s = R_trig.gens()
    dT = max((m[2] for m in poly.monoms()), default=0)
    m = (dT + 1) // 2
    out = R_trig.constant(0)
    for (i, j, k), cf in poly.terms():
        jj = k // 2
        e = m - k + jj
        assert e >= 0
        out += cf * x ** i * y ** j * s ** (k - 2 * jj) * (1 - c) ** jj * (1 + c) ** e
    return out * flint.fmpq(1, 2 ** m)


def strip_factor(p, f):
    """Divide out the largest power of ``f`` dividing ``p``: (quotient, power)."""
    k = 0
    while True:
        q, rem = divmod(p, f)
        if not rem.is_zero():
            return p, k
        p, k = q, k + 1


@dataclass(frozen=True)
class WorkspacePolynomials:
    """The workspace polynomials of one geometry (see :func:`workspace_polynomials`)."""

    det_a: object         # det A in (x, y, c, s), from the Jacobian
    sp: object            # S_P = det A / 2 in (x, y, c, s)
    sp_tan: object        # numerator of S_P in (x, y, T)
    disc_tan: object      # DKP discriminant of g(X), numerator in (x, y, T)
    const: object         # the constant of fact 3
    power: int            # the power k of (1 + T^2) in fact 3
    sc_tan: object        # S_C in (x, y, T)
    sc: object            # S_C in (x, y, c, s), sign-equivalent (tan_to_trig)
    R_trig: object
    R_tan: object


@lru_cache(maxsize=32)
def workspace_polynomials(geom: Geometry) -> WorkspacePolynomials:
    """Derive S_P and S_C for a geometry (paper IV.B and IV.E; docs/model.md fact 3).

    The DKP quartic of the joint point g(X) is built with ``rho1^2``, ``y``
    and ``K = x + b cos phi`` expressed in ``(x, y, T)``, its discriminant in
    t is taken, and the factors ``1 + T^2`` and ``S_P^2`` are divided out
    exactly; what is left is S_C. A non-zero remainder raises, so a geometry
    for which fact 3 failed would be reported, not silently mis-factored.
    """
    l2, l3, a, b = (to_fmpq(v) for v in geom.as_fractions())
    det_a, _, _ = jacobians(geom)
    R_trig = ring(TRIG_VARS)
    R_tan = ring(TAN_VARS)
    det_a = R_trig.from_dict({m[:4]: v for m, v in det_a.to_dict().items()})
    sp = det_a * flint.fmpq(1, 2)
    x, y, T = R_tan.gens()
    D = 1 + T * T
    C, S = 1 - T * T, 2 * T
    KD = x * D + b * C
    r2D2 = (x * D - a * C) ** 2 + (y * D - a * S) ** 2
    coeffs = _quartic_coefficients(y * D, KD, r2D2, a, b, D)
    disc = _discriminant_in_t(coeffs, R_tan, TAN_VARS)
    sp_tan, _ = trig_to_tan(sp, R_trig, R_tan)
    rest, power = strip_factor(disc, D)
    rest, p2 = strip_factor(rest, sp_tan)
    if p2 < 2:
        raise ArithmeticError(f"S_P^2 does not divide the DKP discriminant for {geom}")
    # S_P may divide more than twice only for a degenerate geometry; keep it in S_C
    rest = rest * sp_tan ** (p2 - 2)
    # make S_C primitive with a positive leading coefficient; the constant goes to const
    lc = rest.leading_coefficient()
    num = 0
    den = 1
    for _, cf in rest.terms():
        num = flint.fmpz(num).gcd(cf.p)
        den = den * cf.q // flint.fmpz(den).gcd(cf.q)
    content = flint.fmpq(num, den)
    if lc < 0:
        content = -content
    sc_tan = rest * (1 / content)
    return WorkspacePolynomials(det_a=det_a, sp=sp, sp_tan=sp_tan, disc_tan=disc,
                                const=content, power=power, sc_tan=sc_tan,
                                sc=tan_to_trig(sc_tan, R_tan, R_trig),
                                R_trig=R_trig, R_tan=R_tan)


@dataclass(frozen=True)
class PolyBank:
    """Several polynomials in one set of arrays, for one Numba argument list.

    Polynomial ``k`` is rows ``offsets[k]:offsets[k+1]`` of ``exps``,
    ``clo`` and ``chi`` (see :class:`PolyArrays`); ``dmax`` is the largest
    exponent of any variable.
    """

    names: tuple
    exps: np.ndarray
    clo: np.ndarray
    chi: np.ndarray
    coef: np.ndarray
    offsets: np.ndarray
    dmax: int

    def evaluate(self, k: int, values) -> np.ndarray:
        """Float values of polynomial ``k`` on arrays of its variables (for pictures
        and baselines, never for proofs)."""
        a, b = self.offsets[k], self.offsets[k + 1]
        out = np.zeros(np.broadcast(*values).shape)
        for e, c in zip(self.exps[a:b], self.coef[a:b]):
            t = np.full_like(out, c)
            for v, p in zip(values, e):
                if p:
                    t = t * v ** int(p)
            out += t
        return out

    @classmethod
    def from_flint(cls, polys, names) -> "PolyBank":
        parts = [PolyArrays.from_flint(p, names) for p in polys]
        offsets = np.cumsum([0] + [len(p.coef) for p in parts]).astype(np.int64)
        exps = np.concatenate([p.exps for p in parts])
        return cls(tuple(names), exps, np.concatenate([p.clo for p in parts]),
                   np.concatenate([p.chi for p in parts]),
                   np.concatenate([p.coef for p in parts]), offsets,
                   int(exps.max()) if exps.size else 0)


def workspace_form(p):
    """``[P, dP/dx, dP/dy, dP/dphi]`` of a (x, y, c, s) polynomial.

    ``dP/dphi = -s dP/dc + c dP/ds`` (chain rule). The value and the exact
    gradient give the centred (mean-value) form used beside the natural one.
    """
    R = p.context()
    x, y, c, s = R.gens()
    return [p, p.derivative("x"), p.derivative("y"),
            -s * p.derivative("c") + c * p.derivative("s")]


def joint_form(p):
    """``[P, dP/drho1, dP/dy, dP/dK]`` of a (rho1, y, K) polynomial.

    The kernels multiply ``dP/dy`` by ``l2 cos alpha2`` and ``dP/dK`` by
    ``-l3 sin alpha3`` (chain rule) to get derivatives in the joint angles.
    """
    return [p, p.derivative("rho1"), p.derivative("y"), p.derivative("K")]


@lru_cache(maxsize=32)
def kernel_polynomials(geom: Geometry):
    """The banks the box classifiers evaluate.

    Returns
    -------
    (workspace, joint) : PolyBank
        workspace: the forms of S_P (rows 0-3) and S_C (rows 4-7) in
        (x, y, c, s); joint: the form of the joint discriminant in
        (rho1, y, K).
    """
    return tuple(PolyBank.from_flint(*bank_polynomials(geom, space)) for space in (0, 1))


def bank_polynomials(geom: Geometry, space: int):
    """(forms, variable names) of a space's bank: S_P and S_C (workspace), eq. (11) (joint)."""
    if space == 0:
        wp = workspace_polynomials(geom)
        return workspace_form(wp.sp) + workspace_form(wp.sc), TRIG_VARS
    return joint_form(joint_discriminant(geom)[0]), JOINT_VARS


def reduced_bank(polys, names, var, ball) -> PolyBank:
    """A bank of ``polys`` with variable ``var`` replaced by the arb ``ball``.

    Terms that differ only in the power of ``var`` merge; each coefficient
    becomes an enclosure (outward floats of an arb ball) of
    ``sum_k c_k ball**k`` for every value in the ball. The column of ``var``
    stays, with exponent 0, so the kernels take the bank as it is.
    """
    parts_e, parts_lo, parts_hi, parts_c, offsets = [], [], [], [], [0]
    for p in polys:
        acc = {}
        for mon, cf in p.terms():
            key = tuple(0 if j == var else int(e) for j, e in enumerate(mon))
            term = (flint.arb(int(cf.p)) / int(cf.q)) * ball ** int(mon[var])
            acc[key] = acc[key] + term if key in acc else term
        for key, b in acc.items():
            lo, hi = exact.ball_floats(b)
            parts_e.append(key)
            parts_c.append(float(b.mid()))
            parts_lo.append(lo)
            parts_hi.append(hi)
        offsets.append(len(parts_e))
    exps = np.array(parts_e, dtype=np.int64).reshape(len(parts_e), len(names))
    return PolyBank(tuple(names), exps, np.array(parts_lo), np.array(parts_hi),
                    np.array(parts_c), np.array(offsets, dtype=np.int64),
                    int(exps.max()) if exps.size else 0)


@lru_cache(maxsize=32)
def slice_bank(space: int, slice_text: str | None, geom: Geometry) -> PolyBank:
    """The bank the box test of a region uses (fast map and certifier alike).

    For a workspace slice ``y = v`` and a joint slice ``alpha2 = v`` the fixed
    ``y`` (``l2 sin alpha2`` in the joint space) is substituted into the
    polynomials, over an arb enclosure of the slice's exact value
    (:func:`certify.exact.slice_enclosure`): eq. (11) drops from 35 to 15
    terms, S_C from 18 to 13, and the enclosures lose the dependency on
    the powers of y. Any other region takes :func:`kernel_polynomials` as is.
    """
    full = kernel_polynomials(geom)[space]
    if slice_text is None:
        return full
    name, expr = (t.strip() for t in slice_text.split("=", 1))
    if (space, name) not in ((0, "y"), (1, "alpha2")):
        return full
    # y is a length, alpha2 an angle
    lo, hi = exact.slice_enclosure(expr, angle=name == "alpha2")
    ball = flint.arb(lo).union(flint.arb(hi))
    if space == 1:
        l2 = to_fmpq(geom.as_fractions()[0])
        ball = (flint.arb(int(l2.p)) / int(l2.q)) * ball.sin()
    return reduced_bank(*bank_polynomials(geom, space), 1, ball)

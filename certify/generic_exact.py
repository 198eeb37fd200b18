"""Exact DKP solutions and labels of any mechanism at rational points.

The certifier of generic maps (:mod:`certify.generic_maps`) proves a DKP
count once per component of leaves, at one rational joint point. There the
reduced polynomial of :class:`certify.derive.Reduction` has rational
coefficients: they are computed exactly (python-flint ``fmpq``), and the
real roots of the univariate polynomial are isolated by arb
(``fmpz_poly.complex_roots``: a root whose imaginary part is exactly zero is
proved real, and its ball holds it alone). For an angle reduction
(``t = tan(phi/2)``) the root ``t = infinity`` (``phi = pi``) is decided on
``G`` itself, exactly: a root where ``G(phi = pi) = 0``, simple where
``dG/dphi != 0`` there; a multiple root there, or a multiple real root,
gives no proof.

Each real root is then taken back to a solution: the degeneracy factor ``D``
is enclosed on the root's ball and must exclude 0 (a root with ``D = 0`` need
not be a solution: no proof), the eliminated pose variables are
``num / D``, and the signs of ``det A`` and of the legs' ``dF_i/dq_i`` are
enclosed with arb and must exclude 0 (else the precision is raised, then no
proof). Every real solution with ``D != 0`` is a real solution of the
constraint equations and every real solution is a root of ``G``
(:mod:`certify.derive`), so the list is exactly the real DKP solutions.
Every solution must be proved strictly inside the pose domain (else no
proof): the fast map counts solutions in the domain, and the certifier uses
a count only where it has proved that no solution of the region reaches the
domain's boundary (:func:`certify.generic_maps.domain_proof`), so that all
the solutions stay inside on a whole component and every way of counting
agrees.

A rational joint point has rational ``cos, sin`` of each angle joint through
the tan-half map (:mod:`certify.exact`). A workspace label needs the joints
``q(X)`` of a pose, which are algebraic: it is proved at a pose ``X*`` that
is an exact DKP solution of a rational joint point ``q*`` near ``q(X0)``,
``X*`` proved inside the box and in the map's working mode (the signs of
``dF_i/dq_i`` at ``(X*, q*)`` are the mode's branches), so ``q* = q(X*)``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import flint

from .derive import derive
from .exact import angle_point
from .labels import mode_bit
from .mechanism import cos_name, sin_name

#: arb precisions tried in turn when a sign is not decided
PRECISIONS = (128, 512, 2048)
#: the count of a label field: 3 bits (certify.labels)
FIELD_MAX = 7


def fmpq(v) -> flint.fmpq:
    """An exact fmpq of a Fraction, int or float (a float is a dyadic rational)."""
    f = Fraction(v)
    return flint.fmpq(f.numerator, f.denominator)


def tan_half(T: Fraction):
    """Rational (cos, sin) of the angle ``2 atan(T)``."""
    d = 1 + T * T
    return (1 - T * T) / d, 2 * T / d


class _Poly:
    """A polynomial of the mechanism, evaluated exactly (fmpq) or on arb balls."""

    def __init__(self, p):
        self.poly = p
        names = p.context().names()
        self.terms = [(c, tuple((names[i], e) for i, e in enumerate(mon) if e))
                      for mon, c in p.terms()]
        self.names = {n for _, mon in self.terms for n, _ in mon}

    def exact(self, vals: dict) -> flint.fmpq:
        s = flint.fmpq(0)
        for c, mon in self.terms:
            t = c
            for n, e in mon:
                t = t * vals[n] ** e
            s += t
        return s

    def ball(self, vals: dict) -> flint.arb:
        s = flint.arb(0)
        for c, mon in self.terms:
            t = flint.arb(c)
            for n, e in mon:
                t = t * vals[n] ** e
            s += t
        return s


def _sign(b) -> int:
    """Sign of an arb ball or fmpq; 0 when a ball contains 0."""
    if isinstance(b, flint.fmpq):
        return (b > 0) - (b < 0)
    if b > 0:
        return 1
    if b < 0:
        return -1
    return 0


@dataclass(frozen=True)
class Solution:
    """One real DKP solution: det A sign, signs of the two-branch legs' dF/dq
    (in leg order), and the pose as balls (``phi`` as an angle ball)."""

    det_a: int
    legs: tuple
    pose: tuple


class ExactMechanism:
    """Exact DKP solving of one mechanism at rational joint points."""

    def __init__(self, mech):
        d = derive(mech)
        self.mechanism = mech
        self.derivation = d
        self.dof = mech.dof
        R = mech.ring
        self.names = R.names()
        self.pose_names = [v.name for v in mech.pose]
        self.reductions = []
        for red in d.reductions:
            nums = {self.names[i]: _Poly(p) for i, p in red.num.items()}
            self.reductions.append((red, [_Poly(c) for c in red.coeffs], _Poly(red.D), nums))
        # G and dG/dphi of each reduction, for the root phi = pi (t = infinity)
        self.at_pi = [(_Poly(red.G), _Poly(red.dG)) if self.dof == 3 else None
                      for red in d.reductions]
        self.det_a = _Poly(d.det_a)
        self.two = [i for i, l in enumerate(d.legs) if len(l.branches) == 2]
        self.dq = [_Poly(l.dq) for l in d.legs]
        self.leg_coeffs = [tuple(_Poly(c) for c in l.coeffs) for l in d.legs]
        self.msign = [l.mode_sign for l in d.legs]
        self.pose_domain = {v.name: tuple(flint.arb(b) for b in mech.domain(v.name))
                            for v in mech.pose if not v.is_angle}

    # ---- joint points ----
    def joint_values(self, q: dict) -> dict:
        """Ring values of a joint point: ``{joint: Fraction}`` for a length,
        ``{joint: ("T", Fraction)}`` for an angle given by its tan-half."""
        out = {}
        for v in self.mechanism.joints:
            val = q[v.name]
            if v.is_angle:
                c, s = tan_half(val[1])
                out[cos_name(v.name)] = fmpq(c)
                out[sin_name(v.name)] = fmpq(s)
            else:
                out[v.name] = fmpq(val)
        return out

    def solutions(self, q: dict):
        """The real DKP solutions of the rational joint point ``q`` (ring values,
        :meth:`joint_values`), or None when they are not proved (module notes)."""
        for k, red in enumerate(self.reductions):
            for prec in PRECISIONS:
                out = self._solutions(red, q, prec, self.at_pi[k])
                if out != "prec":
                    break
            else:
                out = None
            if out is not None:
                return out
        return None

    def _solutions(self, red, q, prec, at_pi):
        r, coeffs, D, nums = red
        c = [p.exact(q) for p in coeffs]
        P = flint.fmpq_poly(c)
        if P.is_zero():
            return None
        if P.gcd(P.derivative()).degree() > 0:
            return None       # a multiple root (a real one would be a double solution)
        old = flint.ctx.prec
        flint.ctx.prec = prec
        try:
            sols = []
            if self.dof == 3:
                # t = infinity (phi = pi) is decided on G itself, exactly: a root
                # where G(cos = -1, sin = 0) = 0, simple where dG/dphi != 0 there
                # too (t -> phi is a local diffeomorphism, so the multiplicities
                # agree). The drop of P's degree below the reduction's formal
                # degree would tell only if that degree were 2d for
                # P = (1 + t^2)^d G, which fails where G(pi) vanishes for every
                # joint point (the leading coefficient is then stripped).
                qpi = dict(q, cos_phi=flint.fmpq(-1), sin_phi=flint.fmpq(0))
                G_pi, dG_pi = at_pi
                if G_pi.exact(qpi) == 0:
                    if dG_pi.exact(qpi) == 0:
                        return None   # a multiple root at phi = pi
                    s = self._solution(r.var, None, D, nums, q)
                    if not isinstance(s, Solution):
                        return None if s == "out" else s
                    sols.append(s)
            roots = P.numer().complex_roots() if P.degree() > 0 else []
            for z, mult in roots:
                if not z.imag.is_zero():
                    continue
                if mult != 1:
                    return None
                s = self._solution(r.var, z.real, D, nums, q)
                if not isinstance(s, Solution):
                    return None if s == "out" else s
                sols.append(s)
            return sols
        finally:
            flint.ctx.prec = old

    def _solution(self, var, t, D, nums, q):
        """The solution of the root ``t`` (an arb ball; None: ``t = infinity``)."""
        vals = {k: flint.arb(v) for k, v in q.items()}
        if self.dof == 3:
            if t is None:
                vals["cos_phi"], vals["sin_phi"] = flint.arb(-1), flint.arb(0)
                phi = flint.arb.pi()
            else:
                d = 1 + t * t
                vals["cos_phi"], vals["sin_phi"] = (1 - t * t) / d, 2 * t / d
                phi = 2 * t.atan()
        else:
            vals[var] = t
        dv = D.ball(vals)
        if _sign(dv) == 0:
            return "prec"     # not decided (or D = 0 there: no proof at any precision)
        for name, p in nums.items():
            vals[name] = p.ball(vals) / dv
        for name in ("x", "y"):
            lo, hi = self.pose_domain[name]
            b = vals[name]
            if not (b > lo and b < hi):
                # outside the pose domain, or not decided: no proof (module notes)
                return "out" if (b < lo or b > hi) else "prec"
        da = _sign(self.det_a.ball(vals))
        if da == 0:
            return "prec"
        legs = []
        for i in self.two:
            s = _sign(self.dq[i].ball(vals))
            if s == 0:
                return "prec"
            legs.append(s)
        pose = tuple(vals[n] for n in self.pose_names[:2])
        if self.dof == 3:
            pose = pose + (phi,)
        return Solution(da, tuple(legs), pose)

    def joint_label(self, q: dict):
        """(code, n, pos, neg, modes) of a rational joint point, or None.

        The code is the fast map's (:func:`octree.generic` ``_joint_code``):
        ``n << 2 | pos << 5 | neg << 8`` and, when the working mode is a
        function of the joints, a bit per two-branch leg with ``dF/dq``
        (times its ``mode_sign``) positive, at bit ``k`` (``k < 2``) or 11.
        """
        sols = self.solutions(q)
        if sols is None:
            return None
        n = len(sols)
        pos = sum(s.det_a > 0 for s in sols)
        modes = self.joint_modes(q)
        if modes is None:
            return None
        code = (min(n, FIELD_MAX) << 2) | (min(pos, FIELD_MAX) << 5) \
            | (min(n - pos, FIELD_MAX) << 8)
        for k, s in enumerate(modes):
            if s > 0:
                code |= 1 << mode_bit(k)
        return code, n, pos, n - pos, modes

    def joint_modes(self, q: dict):
        """Signs of the two-branch legs' dF/dq (times mode_sign) at a joint point
        (exact), when the mode is a function of the joints; () otherwise."""
        if not self.derivation.joint_modes:
            return ()
        out = []
        for i in self.two:
            s = _sign(self.dq[i].exact(q)) * self.msign[i]
            if s == 0:
                return None
            out.append(s)
        return tuple(out)

    # ---- poses ----
    def ik_float(self, X, branches):
        """Float joints of a pose in a working mode (a guess, never a proof):
        ``{joint: float}``, or None where a leg does not close."""
        names = ["x", "y", "cos_phi", "sin_phi"][:2 * self.dof - 2]
        floats = [X[0], X[1]] + ([math.cos(X[2]), math.sin(X[2])] if self.dof == 3 else [])
        vals = {n: fmpq(x) for n, x in zip(names, floats)}
        out = {}
        for i, l in enumerate(self.derivation.legs):
            a, b, c = (float(p.exact(vals)) for p in self.leg_coeffs[i])
            beta = branches[i]
            if l.kind == "length":
                if a == 0.0:
                    if b == 0.0:
                        return None
                    qv = -c / b
                else:
                    disc = b * b - 4 * a * c
                    if disc < 0:
                        return None
                    qv = (-b + beta * math.sqrt(disc)) / (2 * a)
                out[l.joint.name] = qv
            else:
                N = a * a + b * b
                w2 = N + 0.0 - c * c
                if w2 < 0 or N == 0:
                    return None
                w = math.sqrt(w2)
                Rr = -c
                cq = (a * Rr + beta * b * w) / N
                sq = (b * Rr - beta * a * w) / N
                out[l.joint.name] = math.atan2(sq, cq)
        return out

    def unreachable(self, X, branches) -> bool:
        """Is the rational pose ``X`` (floats; phi by its tan-half ``("T", T)``)
        proved unreachable in the working mode? (some leg has no real solution,
        or its length joint lies outside its domain)"""
        vals = {"x": fmpq(X[0]), "y": fmpq(X[1])}
        if self.dof == 3:
            c, s = tan_half(X[2][1])
            vals["cos_phi"], vals["sin_phi"] = fmpq(c), fmpq(s)
        for i, l in enumerate(self.derivation.legs):
            a, b, c = (p.exact(vals) for p in self.leg_coeffs[i])
            if l.kind == "length":
                # the domain is the floats the fast map tests against
                lo, hi = (fmpq(v) for v in self.mechanism.domain(l.joint.name))
                if a == 0:
                    if b == 0:
                        return True
                    qv = -c / b
                    if qv < lo or qv > hi:
                        return True
                    continue
                disc = b * b - 4 * a * c
                if disc < 0:
                    return True
                old = flint.ctx.prec
                flint.ctx.prec = 128
                try:
                    qv = (-flint.arb(b) + branches[i] * flint.arb(disc).sqrt()) \
                        / (2 * flint.arb(a))
                    if qv < flint.arb(lo) or qv > flint.arb(hi):
                        return True
                finally:
                    flint.ctx.prec = old
            else:
                N = a * a + b * b
                if N == 0 or N - c * c < 0:
                    return True
        return False

    def pose_label(self, blo, bhi, X0, branches, domains):
        """A label proved at a pose ``X*`` of the box ``[blo, bhi]`` near ``X0``:
        ``(code, sp, n, inside, same_sign)`` (``same_sign``: the solutions with
        X*'s det A sign) or None (module notes).

        ``domains``: ``{joint: (lo, hi)}`` float domains of the length joints.
        """
        q0 = self.ik_float(X0, branches)
        if q0 is None:
            return None
        q = {}
        for v in self.mechanism.joints:
            if v.is_angle:
                T = math.tan(0.5 * q0[v.name])
                if not math.isfinite(T):
                    return None
                q[v.name] = ("T", Fraction(T))
            else:
                val = Fraction(q0[v.name])
                lo, hi = domains[v.name]
                if not lo < val < hi:
                    return None
                q[v.name] = val
        qv = self.joint_values(q)
        sols = self.solutions(qv)
        if sols is None:
            return None
        br = tuple(branches[i] for i in self.two)
        star = None
        for s in sols:
            if s.legs == br and _inside(s.pose, blo, bhi):
                star = s
                break
        if star is None:
            return None
        sp = star.det_a
        n = len(sols)
        inside = sum(1 for s in sols if s.det_a == sp and s.legs == br)
        same_sign = sum(1 for s in sols if s.det_a == sp)
        code = 1 | ((1 if sp > 0 else 0) << 1) | (min(n, FIELD_MAX) << 2) \
            | (min(inside, FIELD_MAX) << 5)
        return code, sp, n, inside, same_sign


def _inside(pose, blo, bhi) -> bool:
    """Is every coordinate ball of the pose proved inside the closed box ``[blo, bhi]``?"""
    return all(b >= flint.arb(blo[k]) and b <= flint.arb(bhi[k]) for k, b in enumerate(pose))


def rational_in(lo: float, hi: float, angle: bool, f: float = 0.5):
    """A rational point of ``[lo, hi]`` near ``lo + f (hi - lo)``: a Fraction for a
    length, ``("T", T)`` (tan-half) for an angle; None if none is found."""
    if angle:
        if lo == hi:
            T = angle_point(lo, hi)
            return None if T is None else ("T", T)
        a = lo + max(0.0, f - 0.25) * (hi - lo)
        b = lo + min(1.0, f + 0.25) * (hi - lo)
        T = angle_point(a, b)
        return None if T is None else ("T", T)
    v = lo + f * (hi - lo) if lo != hi else lo
    if not lo <= v <= hi:
        return None
    return Fraction(v)


_CACHE: dict = {}


def exact_mechanism(mech) -> ExactMechanism:
    """The (cached) exact solver of a mechanism."""
    key = mech          # the object (field-wise equality), not its hash
    if key not in _CACHE:
        _CACHE[key] = ExactMechanism(mech)
    return _CACHE[key]

"""Everything a map needs, derived exactly from a mechanism's constraint equations.

From the constraint polynomials ``F(X, q) = 0`` of a :class:`~certify.mechanism.Mechanism`
(exact over Q for its rational geometry) this module derives, with python-flint:

* the Jacobians ``A = dF/dX`` and ``B = dF/dq`` (paper eq. 3), the chain rule
  ``d/dv = -sin v d/dcos_v + cos v d/dsin_v`` for an angle, and their
  determinants factorised: ``S_P = det A`` (parallel singularities) and
  ``S_s = det B`` (serial singularities);
* the legs: each equation holds exactly one actuated joint, and its inverse
  kinematics (IK) is a quadratic in a length joint or linear in ``cos, sin``
  of an angle joint; the branches of each leg are the signs of ``dF_i/dq_i``
  (the diagonal of B), and the working modes are their combinations;
* the direct kinematic problem (DKP) reduced to one polynomial ``G`` in one
  pose variable (``phi`` for a 3-DOF mechanism, ``y`` or ``x`` for a 2-DOF
  one) whose coefficients are polynomials in the joints: the quadratic parts
  of the equations in (x, y) are cancelled by differences where they are
  proportional, the linear equations are solved by Cramer's rule and the
  solution put into the remaining equation. The determinant ``D`` of that
  linear step is the *degeneracy factor*: where it vanishes a root of ``G``
  need not be a solution, so a reduction is used only where ``D`` is proved
  non-zero, or where ``D`` depends on the reduced variable alone and the
  remaining equation's quadratic part is a sum of squares (then a spurious
  root needs two conditions on the joints: a set of codimension 2);
* which joint variables the inverse kinematics gives as polynomials of the
  pose (``rho^2`` of a leg ``rho^2 = P(X)``, ``sin alpha`` of a leg
  ``l sin alpha = P(X)``): when every joint variable in ``G`` and ``det A``
  is of this kind, the workspace labels are the same in every working mode
  (the RPR-2PRR's fact 4, proved here per mechanism, never assumed).

Nothing here assumes the paper's robot; :mod:`certify.paper` checks that the
derivation for the RPR-2PRR gives the paper's S_P, eq. (11) and S_C.
A system the derivation cannot reduce raises :class:`InputError` naming the step.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from fractions import Fraction
from functools import lru_cache

import flint

from .algebra import ring, tan_to_trig
from .errors import InputError
from .mechanism import Mechanism, cos_name, reduce_trig, sin_name


def _const(p) -> bool:
    return p.is_zero() or p.is_constant()


def _sign_of_constant(p) -> int:
    return 1 if p.leading_coefficient() > 0 else -1


def diff(p, m: Mechanism, var: str):
    """``dp/dvar`` for a pose or joint variable (chain rule for an angle)."""
    v = m.variable(var)
    if v.is_angle:
        R = p.context()
        c = R.gen(R.variable_to_index(cos_name(var)))
        s = R.gen(R.variable_to_index(sin_name(var)))
        return trig(-s * p.derivative(cos_name(var)) + c * p.derivative(sin_name(var)), m)
    return p.derivative(var)


def trig(p, m: Mechanism):
    """Normal form of ``p`` modulo ``cos^2 + sin^2 = 1`` for every angle of ``m``."""
    return reduce_trig(p, [v.name for v in m.variables if v.is_angle])


def det(M):
    """Determinant of a 2x2 or 3x3 matrix of ring elements (cofactors)."""
    if len(M) == 2:
        return M[0][0] * M[1][1] - M[0][1] * M[1][0]
    return (M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1])
            - M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0])
            + M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0]))


def adjugate(M):
    """The adjugate of a 2x2 or 3x3 matrix: ``M adj(M) = det(M) I``.

    Where ``M`` has rank ``n - 1`` its columns span the kernel of ``M``.
    """
    n = len(M)
    if n == 2:
        return [[M[1][1], -M[0][1]], [-M[1][0], M[0][0]]]

    def minor(i, j):
        r = [k for k in range(3) if k != i]
        c = [k for k in range(3) if k != j]
        return M[r[0]][c[0]] * M[r[1]][c[1]] - M[r[0]][c[1]] * M[r[1]][c[0]]
    # adj[i][j] is the cofactor of entry (j, i)
    return [[(-1) ** (i + j) * minor(j, i) for j in range(3)] for i in range(3)]


def var_names(m: Mechanism, v) -> tuple:
    """Ring variables of one mechanism variable (``cos_v, sin_v`` for an angle)."""
    return (cos_name(v.name), sin_name(v.name)) if v.is_angle else (v.name,)


def uses(p, names) -> bool:
    """Does ``p`` involve any of the ring variables ``names``?"""
    R = p.context()
    degs = p.degrees()
    return any(degs[R.variable_to_index(n)] > 0 for n in names)


def coefficients_in(p, name: str) -> list:
    """Coefficients of ``p`` as a polynomial in one ring variable, lowest power first."""
    R = p.context()
    j = R.variable_to_index(name)
    deg = p.degrees()[j]
    parts = [dict() for _ in range(deg + 1)]
    for mon, cf in p.terms():
        key = tuple(0 if i == j else e for i, e in enumerate(mon))
        parts[mon[j]][key] = cf
    return [R.from_dict(d) if d else R.constant(0) for d in parts]


def factor_text(p) -> str:
    """``content * f1^e1 * ...`` as text (python-flint's factorisation over Q)."""
    if p.is_zero():
        return "0"
    c, fs = p.factor()
    parts = [] if c == 1 else [str(c)]
    for f, e in fs:
        parts.append(f"({f})" + (f"^{e}" if e > 1 else ""))
    return " * ".join(parts) or "1"


@dataclass(frozen=True)
class Leg:
    """One leg: its equation, actuated joint and inverse kinematics.

    Attributes
    ----------
    name : str
    joint : Variable
    F : the constraint polynomial
    kind : "length" (``a q^2 + b q + c = 0``) or "angle" (``P cos q + Q sin q + R0 = 0``)
    coeffs : (a, b, c) or (P, Q, R0), polynomials in the pose
    branches : tuple of int
        Signs of ``dF/dq`` on the leg's IK branches (one or two).
    dq : ``dF/dq`` (the diagonal entry of B)
    mode_sign : int
        ``sign(dF/dq) * mode_sign`` is the sign of the primitive part of
        ``dF/dq``, which is what a working mode reports (for the RPR-2PRR
        ``cos alpha2`` and ``sin alpha3``, as the paper writes them).
    mode_factor : the primitive part of ``dF/dq``
    """

    name: str
    joint: object
    F: object
    kind: str
    coeffs: tuple
    branches: tuple
    dq: object
    mode_sign: int
    mode_factor: object


@dataclass(frozen=True)
class Reduction:
    """The DKP reduced to one polynomial ``G`` in the pose variable ``var``.

    ``G`` is written in the mechanism's ring: for ``var = phi`` in
    ``cos_phi, sin_phi`` (with ``cos^2 + sin^2 = 1``); the other pose
    variables are ``num[v] / D``. ``tan_half`` is ``G`` in ``t = tan(phi/2)``
    with its factors ``1 + t^2`` removed (a 3-DOF mechanism), as a list of
    coefficient polynomials in the joints (lowest power first).
    """

    var: str
    G: object
    D: object
    num: dict
    D_joint: bool           # D depends on the joints alone, not on var
    definite: bool          # the remaining equation's quadratic part is a sum of squares
    coeffs: tuple           # coefficients of G in var (or in t), lowest first
    dG: object              # dG/dvar (chain rule for phi)
    linear: tuple = ()      # the equations linear in (x, y) that num / D solves

    @property
    def degree(self) -> int:
        return len(self.coeffs) - 1


@dataclass
class Derivation:
    """The derived objects of one mechanism (see the module notes)."""

    mechanism: Mechanism
    A: list
    B: list
    det_a: object
    det_b: object
    legs: tuple
    modes: tuple               # tuple of tuples of branch signs, one per leg
    mode_names: tuple          # per mode, the reported signs of the two-branch legs
    joint_modes: bool          # the mode is a function of the joints alone
    reductions: tuple
    ik_polynomial: dict        # joint ring variable -> its polynomial in the pose
    mode_independent: bool     # G and det A need only ik_polynomial variables
    det_a_joint_free: bool
    seconds: float
    facts: list = field(default_factory=list)

    @property
    def dkp_degree(self) -> int:
        return self.reductions[0].degree

    def summary(self) -> dict:
        """What ``udom derive`` prints: each polynomial with degree, terms, factors."""
        m = self.mechanism

        def desc(p):
            return {"polynomial": str(p), "total_degree": int(p.total_degree()),
                    "terms": len(p), "factors": factor_text(p)}

        red = self.reductions[0]
        out = {"mechanism": m.name, "dof": m.dof, "seconds": self.seconds,
               "det_a": desc(self.det_a), "det_b": desc(self.det_b),
               "legs": [{"name": l.name, "joint": l.joint.name, "ik": l.kind,
                         "branches": len(l.branches), "dF/dq": factor_text(l.dq)}
                        for l in self.legs],
               "working_modes": [list(n) for n in self.mode_names],
               "mode_of_joint_point": self.joint_modes,
               "dkp": {"variable": red.var, "degree": red.degree,
                       "coefficient_terms": [len(c) for c in red.coeffs],
                       "degeneracy_factor": factor_text(red.D),
                       "reductions": [r.var for r in self.reductions]},
               "ik_polynomial": {k: str(v) for k, v in self.ik_polynomial.items()},
               "workspace_same_in_every_mode": self.mode_independent,
               "facts": self.facts}
        return out


def _legs(m: Mechanism):
    jnames = {v.name: var_names(m, v) for v in m.joints}
    legs = []
    used = set()
    for (leg, _), F in zip(m.equations, m.polynomials):
        js = [j for j, names in jnames.items() if uses(F, names)]
        if len(js) != 1:
            raise InputError(f"{m.name}: step 'legs': equation {leg} involves "
                             f"{len(js)} actuated joints ({', '.join(js) or 'none'}); "
                             "each equation must hold exactly one")
        if js[0] in used:
            raise InputError(f"{m.name}: step 'legs': joint {js[0]} appears in two "
                             "equations; each joint must drive one leg")
        used.add(js[0])
        joint = m.variable(js[0])
        dq = diff(F, m, joint.name)
        content, factors = dq.factor()
        prim = dq.context().constant(1)
        for f, e in factors:
            prim *= f ** e
        csign = 1 if content > 0 else -1
        if joint.is_angle:
            c, s = cos_name(joint.name), sin_name(joint.name)
            R = F.context()
            if F.degrees()[R.variable_to_index(c)] > 1 or F.degrees()[R.variable_to_index(s)] > 1 \
                    or any(mon[R.variable_to_index(c)] + mon[R.variable_to_index(s)] > 1
                           for mon in F.monoms()):
                raise InputError(f"{m.name}: step 'inverse kinematics': equation {leg} "
                                 f"must be linear in cos({joint.name}) and sin({joint.name})")
            P = coefficients_in(F, c)[1] if F.degrees()[R.variable_to_index(c)] else R.constant(0)
            rest = F - P * R.gen(R.variable_to_index(c))
            Q = coefficients_in(rest, s)[1] if rest.degrees()[R.variable_to_index(s)] else R.constant(0)
            R0 = rest - Q * R.gen(R.variable_to_index(s))
            legs.append(Leg(leg, joint, F, "angle", (P, Q, R0), (1, -1), dq, csign, prim))
        else:
            co = coefficients_in(F, joint.name)
            if len(co) > 3:
                raise InputError(f"{m.name}: step 'inverse kinematics': equation {leg} "
                                 f"has degree {len(co) - 1} in {joint.name}; at most 2")
            co = co + [F.context().constant(0)] * (3 - len(co))
            c0, b1, a2 = co
            lo, _ = m.domain(joint.name)
            if a2.is_zero():
                if not _const(b1):
                    raise InputError(f"{m.name}: step 'inverse kinematics': the "
                                     f"coefficient of {joint.name} in {leg} must be constant")
                branches = (_sign_of_constant(b1),)
            elif not _const(a2):
                raise InputError(f"{m.name}: step 'inverse kinematics': the coefficient "
                                 f"of {joint.name}^2 in {leg} must be constant")
            elif b1.is_zero() and lo >= 0:
                # q = +sqrt(-c/a) on a domain q >= 0: dF/dq = 2 a q has the sign of a
                branches = (_sign_of_constant(a2),)
            else:
                branches = (1, -1)
            legs.append(Leg(leg, joint, F, "length", (a2, b1, c0), branches, dq, csign, prim))
    return tuple(legs)


def _ik_polynomial(m: Mechanism, legs) -> dict:
    """Joint ring variables that the IK gives as polynomials of the pose.

    ``rho^2`` of a leg ``a rho^2 + c(X) = 0`` (a constant, no odd power),
    ``cos q`` of a leg ``P cos q + R0(X) = 0`` with P constant (no sin q), and
    symmetrically ``sin q``. Keys are the ring variable (``rho^2`` is keyed
    ``"rho1^2"``), values the polynomial in the pose.
    """
    out = {}
    for l in legs:
        if l.kind == "length":
            a, b, c = l.coeffs
            if b.is_zero() and _const(a) and not a.is_zero():
                out[f"{l.joint.name}^2"] = -c * (1 / a.leading_coefficient())
        else:
            P, Q, R0 = l.coeffs
            if Q.is_zero() and _const(P) and not P.is_zero():
                out[cos_name(l.joint.name)] = -R0 * (1 / P.leading_coefficient())
            elif P.is_zero() and _const(Q) and not Q.is_zero():
                out[sin_name(l.joint.name)] = -R0 * (1 / Q.leading_coefficient())
    return out


def substitute_ik(p, m: Mechanism, ikp: dict):
    """``p`` with its joint variables replaced by their IK polynomials, or None.

    None when ``p`` involves a joint variable the IK does not give as a
    polynomial (an odd power of a length, the other one of cos/sin).
    """
    R = p.context()
    jvars = [n for v in m.joints for n in var_names(m, v)]
    if not uses(p, jvars):
        return p
    for v in m.joints:
        if v.is_angle and sin_name(v.name) in ikp:
            p = reduce_trig(p, [v.name], lower="cos")   # powers of cos -> sin
    out = R.constant(0)
    for mon, cf in p.terms():
        term = R.constant(cf)
        for name, e in zip(R.names(), mon):
            if e == 0:
                continue
            i = R.variable_to_index(name)
            if name not in jvars:
                term *= R.gen(i) ** e
            elif name in ikp:
                term *= ikp[name] ** e
            elif f"{name}^2" in ikp and e % 2 == 0:
                term *= ikp[f"{name}^2"] ** (e // 2)
            else:
                return None
        out += term
    return out


def linear_in(p, xs) -> bool:
    return all(sum(mon[i] for i in xs) <= 1 for mon in p.monoms())


def _quadratic_part(p, xs):
    R = p.context()
    return R.from_dict({mon: cf for mon, cf in p.terms() if sum(mon[i] for i in xs) == 2})


def _lin_coeffs(p, xs):
    """(coef of xs[0], coef of xs[1] or None, rest) of a polynomial linear in xs."""
    R = p.context()
    out = []
    rest = p
    for i in xs:
        d = {}
        for mon, cf in p.terms():
            if mon[i] == 1:
                d[tuple(0 if k == i else e for k, e in enumerate(mon))] = cf
        c = R.from_dict(d) if d else R.constant(0)
        out.append(c)
        rest = rest - c * R.gen(i)
    return out, rest


def substitute_xy(E, xs, nums, D):
    """``D^d E(x_k = nums[k] / D)``, d the total degree of E in xs (nums: index -> poly)."""
    R = E.context()
    d = max(sum(mon[i] for i in nums) for mon in E.monoms())
    out = R.constant(0)
    for mon, cf in E.terms():
        k = sum(mon[i] for i in nums)
        term = R.constant(cf) * D ** (d - k)
        for i, e in enumerate(mon):
            if e == 0:
                continue
            term *= nums[i] ** e if i in nums else R.gen(i) ** e
        out += term
    return out


def _primitive(p):
    """``p`` divided by its rational content, leading coefficient positive."""
    c, _ = p.factor()
    return p * (1 / c) if c != 0 else p


def _strip_joint_content(G, var_index, m: Mechanism):
    """Divide out the factors of G that do not involve the reduced variable."""
    _, factors = G.factor()
    out = G.context().constant(1)
    for f, e in factors:
        if f.degrees()[var_index] > 0:
            out *= f ** e
    return out


def tan_half(p, m: Mechanism, t_ctx):
    """Numerator of a polynomial in ``cos_phi, sin_phi`` in ``t = tan(phi/2)``.

    ``cos = (1 - t^2)/(1 + t^2)``, ``sin = 2t/(1 + t^2)``; the result is
    ``(1 + t^2)^d p`` with every factor ``1 + t^2`` then divided out (it has
    no real root). ``t_ctx`` has the mechanism's variables with ``t`` in
    place of ``cos_phi, sin_phi``.
    """
    R = p.context()
    ic, is_ = R.variable_to_index("cos_phi"), R.variable_to_index("sin_phi")
    t = t_ctx.gen(t_ctx.variable_to_index("t"))
    one = 1 + t * t
    d = max(mon[ic] + mon[is_] for mon in p.monoms())
    out = t_ctx.constant(0)
    for mon, cf in p.terms():
        term = t_ctx.constant(cf) * (1 - t * t) ** mon[ic] * (2 * t) ** mon[is_] \
            * one ** (d - mon[ic] - mon[is_])
        for name, e in zip(R.names(), mon):
            if e and name not in ("cos_phi", "sin_phi"):
                term *= t_ctx.gen(t_ctx.variable_to_index(name)) ** e
        out += term
    while True:
        q, r = divmod(out, one)
        if not r.is_zero() or out.is_zero():
            return out
        out = q


def t_context(m: Mechanism):
    names = ["t" if n == "cos_phi" else n for n in m.ring_names if n != "sin_phi"]
    return flint.fmpq_mpoly_ctx.get(tuple(names), "lex")


def _reductions(m: Mechanism, legs) -> tuple:
    R = m.ring
    ix, iy = R.variable_to_index("x"), R.variable_to_index("y")
    xs = (ix, iy)
    eqs = list(m.polynomials)
    lin = [e for e in eqs if linear_in(e, xs)]
    quad = [e for e in eqs if not linear_in(e, xs)]
    for e in quad:
        if any(sum(mon[i] for i in xs) > 2 for mon in e.monoms()):
            raise InputError(f"{m.name}: step 'dkp elimination': an equation has degree "
                             "above 2 in (x, y); only quadratic legs are reduced")
    # cancel proportional quadratic parts (constant ratio): differences are linear
    while len(quad) > 1:
        base = quad[0]
        qb = _quadratic_part(base, xs)
        done = False
        for k in range(1, len(quad)):
            qk = _quadratic_part(quad[k], xs)
            # rational leading coefficients: the difference is a combination with
            # constant coefficients (what the det A argument of certify.fibre needs)
            lb, lk = qb.leading_coefficient(), qk.leading_coefficient()
            if qk * lb == qb * lk:
                lin.append(quad[k] * lb - base * lk)
                del quad[k]
                done = True
                break
        if not done:
            raise InputError(f"{m.name}: step 'dkp elimination': the quadratic parts in "
                             "(x, y) of the legs are not proportional, so the linear "
                             "elimination does not apply")
    need = 2 if m.dof == 3 else 1
    if len(lin) < need or not quad and len(lin) <= need:
        raise InputError(f"{m.name}: step 'dkp elimination': found {len(lin)} equations "
                         f"linear in (x, y); {need} are needed beside one more equation")
    rest = quad[0] if quad else lin.pop()
    definite = False
    if quad:
        # definite: a (x^2 + y^2) with a rational a, the circle legs of planar
        # mechanisms (then G = a (Nx^2 + Ny^2) >= 0 where D = 0: a root there is double)
        qp = _quadratic_part(rest, xs)
        x, y = R.gen(ix), R.gen(iy)
        definite = not qp.is_zero() and qp == qp.leading_coefficient() * (x * x + y * y)
    out = []
    if m.dof == 3:
        (a1, b1), e1 = _lin_coeffs(lin[0], xs)
        (a2, b2), e2 = _lin_coeffs(lin[1], xs)
        D = trig(a1 * b2 - a2 * b1, m)
        if D.is_zero():
            raise InputError(f"{m.name}: step 'dkp elimination': the linear equations in "
                             "(x, y) are dependent")
        nums = {ix: trig(b1 * e2 - b2 * e1, m), iy: trig(a2 * e1 - a1 * e2, m)}
        G = trig(substitute_xy(rest, xs, nums, D), m)
        G = _primitive(G)
        tctx = t_context(m)
        Gt = tan_half(G, m, tctx)
        it = tctx.variable_to_index("t")
        Gt = _primitive(_strip_joint_content(Gt, it, m))
        coeffs = tuple(coefficients_in(Gt, "t"))
        jv = [n for v in m.joints for n in var_names(m, v)]
        # D_joint: D is a function of the joints alone (then it must be proved
        # non-zero on a box); a D that depends on phi is handled piece by piece
        d_joint = uses(D, jv) and not uses(D, ("cos_phi", "sin_phi"))
        out.append(Reduction("phi", G, D, nums, d_joint, definite, coeffs,
                             diff(G, m, "phi"), (lin[0], lin[1])))
    else:
        (a, b), e = _lin_coeffs(lin[0], xs)
        jv = [n for v in m.joints for n in var_names(m, v)]
        for solve, keep, cs in ((ix, iy, a), (iy, ix, b)):
            if cs.is_zero():
                continue
            other = b if solve == ix else a
            nums = {solve: -(other * R.gen(keep) + e)}
            G = trig(substitute_xy(rest, xs, nums, cs), m)
            kname = R.names()[keep]
            G = _primitive(_strip_joint_content(G, keep, m))
            out.append(Reduction(kname, G, cs, nums, uses(cs, jv), definite,
                                 tuple(coefficients_in(G, kname)),
                                 G.derivative(kname)))
        if not out:
            raise InputError(f"{m.name}: step 'dkp elimination': the linear equation has "
                             "no x or y")
    return tuple(out)


#: boxes the proof that a leg can never close may split its domain into
#: (a sum of squares plus a positive constant is proved on the first box)
UNASSEMBLABLE_BOXES = 64


def _enclose_leg(f, m: Mechanism, box: dict):
    """An enclosure of the polynomial ``f`` over a box of the mechanism's
    variables (``{name: Interval}``; an angle's ``cos_v, sin_v`` from its
    interval), term by term with ``pown`` (even powers never dip below 0)."""
    from .interval import Interval, cos, pown, sin
    vals = {}
    for v in m.variables:
        if v.is_angle:
            vals[cos_name(v.name)] = cos(box[v.name])
            vals[sin_name(v.name)] = sin(box[v.name])
        else:
            vals[v.name] = box[v.name]
    names = f.context().names()
    total = Interval(0)
    for mono, cf in f.terms():
        t = Interval(Fraction(int(cf.p), int(cf.q)))
        for n, e in zip(names, mono):
            if e:
                t = t * pown(vals[n], int(e))
        total = total + t
    return total


def unassemblable(m: Mechanism) -> tuple | None:
    """``(leg, boxes)`` of a constraint equation proved non-zero for every
    pose and joint value of the domain (the mechanism can never be assembled),
    or None when no such proof is found within :data:`UNASSEMBLABLE_BOXES`
    boxes per leg (which proves nothing: the maps then say what they find).

    The domain is the maps' own: each length's ``[lo, hi]``, each angle's
    ``[-pi, pi]`` (enclosed outwards). Boxes are bisected on their widest
    variable, relative to its domain.

    >>> from certify.mechanism import load
    >>> unassemblable(load("3rpr")) is None
    True
    """
    from .interval import Interval
    whole = {}
    for v in m.variables:
        lo, hi = m.domain(v.name)
        whole[v.name] = Interval(-math.pi, math.pi) if v.is_angle else Interval(lo, hi)
    for (leg, _), f in zip(m.equations, m.polynomials):
        stack, used = [whole], 0
        while stack and used < UNASSEMBLABLE_BOXES:
            box = stack.pop()
            used += 1
            if 0 in _enclose_leg(f, m, box):
                name = max(box, key=lambda k: box[k].width() / whole[k].width())
                a, b = box[name].lo, box[name].hi
                c = 0.5 * a + 0.5 * b
                stack += [{**box, name: Interval(a, c)}, {**box, name: Interval(c, b)}]
        if not stack:
            return leg, used
    return None


@lru_cache(maxsize=32)
def derive(m: Mechanism) -> Derivation:
    """Derive a mechanism's Jacobians, legs, modes and DKP reduction (module notes)."""
    t0 = time.perf_counter()
    bad = unassemblable(m)
    if bad is not None:
        raise InputError(f"{m.name}: equation {bad[0]} is proved non-zero at every pose "
                         f"and joint value of the domain (interval bounds on {bad[1]} "
                         "box(es)): the mechanism can never be assembled")
    F = m.polynomials
    A = [[diff(f, m, v.name) for v in m.pose] for f in F]
    B = [[diff(f, m, v.name) for v in m.joints] for f in F]
    det_a, det_b = trig(det(A), m), trig(det(B), m)
    legs = _legs(m)
    # leg i drives equation i: order legs as the joints are declared
    modes = [()]
    for l in legs:
        modes = [mo + (b,) for mo in modes for b in l.branches]
    two = [i for i, l in enumerate(legs) if len(l.branches) == 2]
    mode_names = tuple(tuple(mo[i] * legs[i].mode_sign for i in two) for mo in modes)
    jv = {v.name: var_names(m, v) for v in m.joints}
    pv = [n for v in m.pose for n in var_names(m, v)]
    joint_modes = all(not uses(legs[i].mode_factor, pv) for i in two)
    reductions = _reductions(m, legs)
    ikp = _ik_polynomial(m, legs)
    G = reductions[0].G
    det_a_free = not uses(det_a, [n for names in jv.values() for n in names])
    mode_independent = substitute_ik(G, m, ikp) is not None \
        and substitute_ik(det_a, m, ikp) is not None
    facts = [
        {"fact": "det A has no joint variable", "holds": det_a_free},
        {"fact": "the workspace labels are the same in every working mode "
                 "(G and det A need only joint variables the IK gives as polynomials)",
         "holds": mode_independent},
        {"fact": "the working mode is a function of the joints alone", "holds": joint_modes},
        {"fact": f"DKP degree {reductions[0].degree} in "
                 f"{'t = tan(phi/2)' if m.dof == 3 else reductions[0].var}", "holds": True},
    ]
    return Derivation(mechanism=m, A=A, B=B, det_a=det_a, det_b=det_b, legs=legs,
                      modes=tuple(tuple(mo) for mo in modes), mode_names=mode_names,
                      joint_modes=joint_modes, reductions=reductions, ik_polynomial=ikp,
                      mode_independent=mode_independent, det_a_joint_free=det_a_free,
                      seconds=time.perf_counter() - t0, facts=facts)


@lru_cache(maxsize=64)
def discriminant_factorization(m: Mechanism, fixed: tuple = ()) -> tuple:
    """``((factor, multiplicity), ...)``: the factors of the discriminant of the
    reduced DKP polynomial that involve a joint, with their multiplicities.

    ``fixed``: ``((joint, Fraction), ...)`` substituted exactly first (a
    slice such as rho1 = 17). The discriminant is taken in ``t = tan(phi/2)``
    (3 DOF) or in the reduced variable (2 DOF) and factorised over Q. For the
    3-RPR slice rho1 = 17 it has a factor of degree 24 in (rho2, rho3) and the
    square of a factor of degree 4 (the elimination's degeneracy): only a
    factor of odd multiplicity changes the discriminant's sign. Returns ()
    when a reduction is not definite (the discriminant test would not be
    valid) or when the discriminant would be large: more than two free joints
    of a 3-DOF mechanism whose DKP coefficients have over 40 terms in all.
    """
    d = derive(m)
    red = d.reductions[0]
    if not all(r.definite for r in d.reductions):
        return ()
    free = len(m.joints) - len(fixed)
    if m.dof == 3 and free > 2 and sum(len(c) for c in red.coeffs) > 40:
        return ()
    if m.dof == 3:
        ctx = t_context(m)
        P, var = tan_half(red.G, m, ctx), "t"
    else:
        ctx, P, var = red.G.context(), red.G, red.var
    if fixed:
        vals = dict(fixed)
        subs = [ctx.constant(flint.fmpq(vals[n].numerator, vals[n].denominator))
                if n in vals else ctx.gen(i) for i, n in enumerate(ctx.names())]
        P = P.compose(*subs, ctx=ctx)
    disc = P.discriminant(var)
    if disc.is_zero():
        return ()
    jv = [n for v in m.joints for n in var_names(m, v)]
    return tuple((f, int(e)) for f, e in disc.factor()[1] if uses(f, jv))


def discriminant_factors(m: Mechanism, fixed: tuple = ()) -> tuple:
    """The factors of :func:`discriminant_factorization`, without multiplicities."""
    return tuple(f for f, _ in discriminant_factorization(m, fixed))


@lru_cache(maxsize=32)
def characteristic_surfaces(m: Mechanism) -> tuple | None:
    """The characteristic surfaces S_C: the factors of the DKP discriminant composed
    with the inverse kinematics, other than the factors of S_P (paper II.E).

    Written in ``(x, y, t = tan(phi/2))`` (3 DOF) or ``(x, y)`` (2 DOF), each
    primitive. Available when the workspace labels are the same in every
    working mode (the IK substitutes the joints polynomially) and the
    discriminant in all joints is computed (:func:`discriminant_factors`);
    None otherwise. For the RPR-2PRR this gives the paper's S_C (tested).
    """
    d = derive(m)
    if not d.mode_independent:
        return None
    factors = discriminant_factors(m)
    if not factors:
        return None
    R = m.ring
    out = []
    sp_parts = []
    sp = d.det_a
    if m.dof == 3:
        ctx = t_context(m)
        sp = tan_half(sp, m, ctx)
    for f, _ in sp.factor()[1]:
        sp_parts.append(f)
    for f in factors:
        g = substitute_ik(trig(f.project_to_context(R), m), m, d.ik_polynomial)
        if g is None:
            return None
        g = trig(g, m)
        if m.dof == 3:
            g = tan_half(g, m, ctx)
        if g.is_zero() or g.is_constant():
            continue
        for h, _ in g.factor()[1]:
            if h.is_constant() or any(h == p or h == -p for p in sp_parts):
                continue
            if h not in out:
                out.append(h)
    return tuple(out)


def characteristic_surfaces_trig(m: Mechanism) -> tuple:
    """:func:`characteristic_surfaces` in the mechanism's ring, as trigonometric
    polynomials with the same signs (``certify.algebra.tan_to_trig``: the sign
    extends across phi = pi); () when not available."""
    sc = characteristic_surfaces(m)
    if not sc:
        return ()
    R = m.ring
    if m.dof == 2:
        return tuple(f.project_to_context(R) for f in sc)
    R_tan, R_trig = ring(("x", "y", "T")), ring(("x", "y", "c", "s"))
    ctx = sc[0].context()
    sub = [R_tan.gen({"x": 0, "y": 1, "t": 2}[n]) if n in ("x", "y", "t")
           else R_tan.constant(0) for n in ctx.names()]
    gens = [R.gen(R.variable_to_index(n)) for n in ("x", "y", "cos_phi", "sin_phi")]
    return tuple(trig(tan_to_trig(f.compose(*sub, ctx=R_tan), R_tan, R_trig)
                      .compose(*gens, ctx=R), m) for f in sc)

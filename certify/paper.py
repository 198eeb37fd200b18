"""The paper's polynomials, transcribed, and exact checks of them.

The transcriptions below are typed from the paper (Chablat, Moroz, Wenger),
with their equation or section, as Python expressions over named variables;
:func:`parse_poly` reads them into python-flint polynomials by walking their
AST (never ``eval``). :func:`verify_paper` then compares each with what
:mod:`certify.algebra` derives from eq. (10) for the same geometry, and checks
docs/model.md facts 1-3 exactly. Every verdict is a comparison of exact rational
polynomials: no floating point is involved anywhere in this module.

Variables of the transcriptions: ``x, y``; ``c = cos(phi)``, ``s = sin(phi)``;
``rho1``; ``C2 = cos(alpha2)``, ``C3 = cos(alpha3)``.
"""
from __future__ import annotations

import ast
from dataclasses import asdict, dataclass

import flint

from .algebra import (JOINT_VARS, TAN_VARS, TRIG_VARS, jacobians, joint_discriminant, ring,
                      strip_factor, to_fmpq, trig_to_tan, workspace_polynomials)
from .geometry import PAPER, Geometry

#: S_P, section IV.B, symbolic in a, b (valid for any geometry)
S_P_TEXT = "y*a*c - x*a*s - b*s*x + a*b*s*c"

#: eq. (11): pi_Q(S_P) for l2 = l3 = 3, a = b = 1; the paper's line breaks
#: fall inside the products "558 cos(a3)^2 cos(a2)^2" and "13320 cos(a3)^2 cos(a2)^2"
EQ11_TEXT = """
rho1**8 + (42*C2**2 - 52 - 12*C3**2)*rho1**6
+ (468*C3**2 + 960 - 1584*C2**2 - 558*C3**2*C2**2 - 18*C3**4 + 657*C2**4)*rho1**4
+ (-2988*C3**4 - 5760*C3**2 + 4536*C2**6 + 2430*C3**4*C2**2 - 7168 + 18432*C2**2
   - 15840*C2**4 + 324*C3**6 + 13320*C3**2*C2**2 - 7290*C3**2*C2**4)*rho1**2
+ (9*C2**4 - 18*C3**2*C2**2 - 24*C2**2 + 9*C3**4 + 12*C3**2 + 16)
  *(36*C2**2 - 32 - 9*C3**2)**2
"""

#: S_C, section IV.E, for the paper's geometry ("with phi != pi")
S_C_TEXT = """
4*y**4 + 36*s*y**3 + (32*x**2 + 35*c**2 + 108 + 184*x*c)*y**2
- 6*s*(c**2 - 18 + 14*x*c + 40*x**2)*y + (c + 4*x + 3)*(c + 4*x - 3)*(c - 2*x)**2
"""

#: pi_W(S_s), section IV.C: numerators of the four equations (the paper divides
#: the last two by cos(phi) + 1, a tan-half artefact, positive for phi != pi)
PI_W_SS_TEXTS = ("y - 3", "y + 3", "2*(c - 3 + x)", "2*(c + 3 + x)")


def parse_poly(text: str, ctx, params: dict | None = None):
    """Read a polynomial expression into the flint ring ``ctx``.

    Allowed: integers, rationals written as ``p/q``, the ring's variable
    names, names in ``params`` (exact numbers), ``+ - *``, ``/`` by a
    number, and ``**`` with a non-negative integer exponent.
    """
    names = dict(zip(ctx.names(), ctx.gens()))
    params = params or {}

    def ev(node):
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, int):
            return ctx.constant(node.value)
        if isinstance(node, ast.Name):
            if node.id in names:
                return names[node.id]
            if node.id in params:
                return ctx.constant(params[node.id])
            raise ValueError(f"unknown name {node.id!r} in a transcription")
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = ev(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.BinOp):
            if isinstance(node.op, ast.Pow):
                if not (isinstance(node.right, ast.Constant) and isinstance(node.right.value, int)
                        and node.right.value >= 0):
                    raise ValueError("exponents must be non-negative integers")
                return ev(node.left) ** node.right.value
            left, right = ev(node.left), ev(node.right)
            if isinstance(node.op, ast.Add):
                return left + right
            if isinstance(node.op, ast.Sub):
                return left - right
            if isinstance(node.op, ast.Mult):
                return left * right
            if isinstance(node.op, ast.Div) and right.is_constant():
                return left * (1 / right.leading_coefficient())
        raise ValueError(f"cannot read {ast.dump(node)[:60]} in a transcription")

    return ev(ast.parse(" ".join(text.split()), mode="eval"))


@dataclass
class Check:
    """One exact verdict of :func:`verify_paper`."""

    name: str
    source: str        # the paper's equation / section, or docs/model.md's fact
    passed: bool | None  # None: not applicable to this geometry
    detail: str

    def line(self) -> str:
        tag = {True: "PASS", False: "FAIL", None: "SKIP"}[self.passed]
        return f"{tag}  {self.name} ({self.source}): {self.detail}"


def ratio(p, q):
    """The non-zero rational ``k`` with ``p == k * q`` exactly, or None.

    ``k = 0`` is refused: a zero polynomial is not the paper's version of a
    non-zero one (two zero polynomials give ``k = 1``).
    """
    if q.is_zero():
        return flint.fmpq(1) if p.is_zero() else None
    if p.is_zero():
        return None
    k = p.leading_coefficient() / q.leading_coefficient()
    return k if (p - q * k).is_zero() else None


def match_both_ways(printed, derived):
    """Pair every printed polynomial with a distinct derived one, and every derived
    one with a distinct printed one, each pair equal up to a rational factor.

    The two lists are compared as multisets: a bijection is searched (augmenting
    paths, the lists are short), so a printed equation written twice cannot
    stand for two derived ones, nor a derived one be left out. Returns the
    index of the derived match of each printed polynomial, or None when no
    bijection exists (the lists differ in length, or a polynomial of either has
    no partner of its own).
    """
    if len(printed) != len(derived):
        return None
    fits = [[j for j, d in enumerate(derived) if ratio(p, d) is not None] for p in printed]
    owner = [None] * len(derived)      # printed index matched to each derived one

    def augment(i, seen):
        for j in fits[i]:
            if j not in seen:
                seen.add(j)
                if owner[j] is None or augment(owner[j], seen):
                    owner[j] = i
                    return True
        return False

    if not all(augment(i, set()) for i in range(len(printed))):
        return None
    match = [None] * len(printed)
    for j, i in enumerate(owner):
        match[i] = j
    return match


def _ctx(names):
    return ring(names)


def _is_paper(geom) -> bool:
    return tuple(float(v) for v in (geom.l2, geom.l3, geom.a, geom.b)) == PAPER


def _eq11_in_joint(geom, text=EQ11_TEXT):
    """Eq. (11) rewritten in (rho1, y, K): C2^2 = 1 - y^2/l2^2, C3 = K/l3.

    Returns None when a transcription has an odd power of C2 (it could not
    then be a function of y alone).
    """
    l2, l3, _, _ = (to_fmpq(v) for v in geom.as_fractions())
    P = _ctx(("rho1", "C2", "C3"))
    e11 = parse_poly(text, P)
    R = _ctx(JOINT_VARS)
    r, y, K = R.gens()
    c2sq = 1 - y * y / (l2 * l2)
    out = R.constant(0)
    for (i, j, k), cf in e11.terms():
        if j % 2:
            return None
        out += cf * r ** i * c2sq ** (j // 2) * (K / l3) ** k
    return out


def verify_paper(geom=None) -> list[Check]:
    """Exact checks of the paper's polynomials and docs/model.md facts 1-3.

    Parameters
    ----------
    geom : octree.Geometry, optional
        Rational geometry (the paper's by default). The transcriptions of
        eq. (11), S_C and pi_W(S_s) hold for the paper's geometry only and are
        reported as not applicable ("SKIP") for another.

    Returns
    -------
    list of Check
    """
    geom = geom or Geometry()
    paper = _is_paper(geom)
    l2, l3, a, b = (to_fmpq(v) for v in geom.as_fractions())
    checks = []
    RT = _ctx(TRIG_VARS)
    Rt = _ctx(TAN_VARS)
    x, y, c, s = RT.gens()
    wp = workspace_polynomials(geom)

    # fact 1: det A is proportional to S_P and free of the joint variables
    det_a, det_b, RJ = jacobians(geom)
    joint_free = all(m[4:] == (0,) * 5 for m in det_a.monoms())
    sp_paper = parse_poly(S_P_TEXT, RT, {"a": a, "b": b})
    k = ratio(wp.det_a, sp_paper)
    checks.append(Check("det A = k * S_P", "IV.B, model fact 1",
                        joint_free and k is not None,
                        f"k = {k}, no joint variable in det A: {joint_free}"))

    # det B and S_s
    xs = RJ.gens()
    rho1, C2, S3 = xs[4], xs[6], xs[8]
    kb = ratio(det_b, rho1 * C2 * S3)
    checks.append(Check("det B = k * rho1 cos(alpha2) sin(alpha3)", "IV.B, S_s",
                        kb is not None, f"k = {kb} (paper: l2 l3 = {l2 * l3} up to sign)"))

    # det A = -f'(phi) at the pose's own angle (docs/model.md fact 6: dkp_in_aspect = dkp / 2)
    fprime = 2 * (x - a * c) * (a + b) * s - 2 * (y - a * s) * a * c
    checks.append(Check("det A = -df/dphi on the DKP circle", "eq. (10); our lemma",
                        (wp.det_a + fprime).is_zero(),
                        "so DKP solutions alternate in det A sign: dkp_in_aspect = dkp/2"))

    # fact 3: the workspace discriminant factors as const (1+T^2)^k S_P^2 S_C
    x_, y_, T = Rt.gens()
    rebuilt = wp.const * (1 + T * T) ** wp.power * wp.sp_tan ** 2 * wp.sc_tan
    fac = wp.disc_tan.factor()
    shape = sorted(((f.total_degree(), m) for f, m in fac[1]))
    checks.append(Check("disc(g(X)) = const (1+T^2)^k S_P^2 S_C", "model fact 3",
                        (rebuilt - wp.disc_tan).is_zero(),
                        f"const = {wp.const}, k = {wp.power}; flint factor: "
                        f"(total degree, multiplicity) {shape}"))

    # fact 2: eq. (11) is the DKP discriminant in joint coordinates
    jd, _ = joint_discriminant(geom)
    if paper:
        e11 = _eq11_in_joint(geom)
        k11 = None if e11 is None else ratio(jd, e11)
        checks.append(Check("eq. (11) = k * disc_t(DKP quartic)", "eq. (11), model fact 2",
                            k11 is not None, f"k = {k11}"))
    else:
        checks.append(Check("eq. (11) = k * disc_t(DKP quartic)", "eq. (11), model fact 2",
                            None, "eq. (11) is printed for l2 = l3 = 3, a = b = 1 only"))

    # S_C of section IV.E against the derived one, in tan-half form
    if paper:
        sc_num, _ = trig_to_tan(parse_poly(S_C_TEXT, RT), RT, Rt)
        sc_num, _ = strip_factor(sc_num, 1 + T * T)
        ksc = ratio(sc_num, wp.sc_tan)
        checks.append(Check("S_C (IV.E) = k * derived S_C", "IV.E, model fact 3",
                            ksc is not None, f"k = {ksc}, degree {wp.sc_tan.total_degree()}"))
    else:
        checks.append(Check("S_C (IV.E) = k * derived S_C", "IV.E", None,
                            "printed for the paper's geometry only; derived S_C used"))

    # pi_W(S_s): the workspace image of cos(alpha2) = 0 and sin(alpha3) = 0
    derived = [y - l2, y + l2, x + b * c - l3, x + b * c + l3]
    if paper:
        printed = [parse_poly(t, RT) for t in PI_W_SS_TEXTS]
        match = match_both_ways(printed, derived)
        checks.append(Check("pi_W(S_s) = {y = +-l2, x + b cos(phi) = +-l3}", "IV.C",
                            match is not None,
                            f"{len(printed)} printed, {len(derived)} derived, one to one: "
                            f"{match is not None}; the paper leaves out rho1 = 0 "
                            "(x = a cos phi, y = a sin phi), a curve, not a surface, "
                            "of the workspace"))
    else:
        checks.append(Check("pi_W(S_s)", "IV.C", None, "printed for the paper's geometry only"))
    return checks


def checks_json(checks) -> list[dict]:
    return [asdict(c) for c in checks]

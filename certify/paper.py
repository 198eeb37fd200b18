"""The paper's polynomials, transcribed, and exact checks of them.

The transcriptions are typed from the paper (Chablat, Moroz, Wenger), with
their equation or section, in the shipped claims file
``certify/claim_files/rpr2prr.toml`` (:mod:`certify.claims`): S_P (IV.B), eq. (11),
S_C (IV.E) and pi_W(S_s) (IV.C), with the paper's variable names mapped to the
mechanism's in its ``[variables]`` table. :func:`verify_paper` runs the claims
of that file that the paper's checks need against the generic derivation of
the ``rpr2prr`` mechanism (:mod:`certify.derive`) for the given geometry, and
checks docs/model.md fact 3 against :mod:`certify.algebra`; every verdict is a
comparison of exact rational polynomials: no floating point is involved.

The texts are also module attributes (:data:`S_P_TEXT`, :data:`EQ11_TEXT`,
:data:`S_C_TEXT`, :data:`PI_W_SS_TEXTS`), read from the claims file on import;
:func:`verify_paper` checks whatever they hold, so that a caller (the tests)
can substitute a misprint and see the check fail.

Variables of the transcriptions: ``x, y``; ``c = cos(phi)``, ``s = sin(phi)``;
``rho1``; ``C2 = cos(alpha2)``, ``C3 = cos(alpha3)``.
"""
from __future__ import annotations

import ast
import tomllib
from dataclasses import asdict, dataclass

import flint

from .algebra import JOINT_VARS, TAN_VARS, ring, to_fmpq, workspace_polynomials
from .claims import match_both_ways, ratio, shipped, verify_claims  # noqa: F401 (re-exported)
from .geometry import PAPER, Geometry

#: the shipped claims file the transcriptions live in
CLAIMS = "rpr2prr"


def _transcriptions() -> dict:
    doc = tomllib.loads(shipped(CLAIMS).read_text())
    return {c["id"]: c for c in doc["claim"]}


_T = _transcriptions()
#: S_P, section IV.B, symbolic in a, b (valid for any geometry)
S_P_TEXT = _T["S_P"]["polynomial"]
#: eq. (11): pi_Q(S_P) for l2 = l3 = 3, a = b = 1
EQ11_TEXT = _T["eq11"]["polynomial"]
#: S_C, section IV.E, for the paper's geometry ("with phi != pi")
S_C_TEXT = _T["S_C"]["polynomial"]
#: pi_W(S_s), section IV.C: numerators of the four equations (the paper divides
#: the last two by cos(phi) + 1, a tan-half artefact, positive for phi != pi)
PI_W_SS_TEXTS = tuple(_T["pi_W_S_s"]["polynomials"])
del _T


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


#: the claims of the shipped file behind each check of :func:`verify_paper`
PAPER_CHECKS = ("S_P", "S_P_mode_free", "S_s", "det_A_is_minus_df_dphi", "eq11", "S_C",
                "pi_W_S_s")


def _overrides() -> dict:
    """The module's transcriptions, as they are now, in place of the file's."""
    return {"S_P": {"polynomial": S_P_TEXT}, "eq11": {"polynomial": EQ11_TEXT},
            "S_C": {"polynomial": S_C_TEXT},
            "pi_W_S_s": {"polynomials": list(PI_W_SS_TEXTS)}}


def verify_paper(geom=None) -> list[Check]:
    """Exact checks of the paper's polynomials and docs/model.md facts 1-3.

    The claims of ``certify/claim_files/rpr2prr.toml`` named in :data:`PAPER_CHECKS`
    are checked (:func:`certify.claims.verify_claims`) against the derivation
    of the ``rpr2prr`` mechanism with this geometry, each reported as one
    :class:`Check`; fact 3 (the workspace discriminant is
    ``const (1+T^2)^k S_P^2 S_C``) is checked on :mod:`certify.algebra`'s own
    derivation, an independent one.

    Parameters
    ----------
    geom : octree.Geometry, optional
        Rational geometry (the paper's by default). The transcriptions of
        eq. (11), S_C and pi_W(S_s) hold for the paper's geometry only (the
        claims say so with ``stated_for``) and are reported as not applicable
        ("SKIP") for another.

    Returns
    -------
    list of Check
    """
    from .mechanism import load
    geom = geom or Geometry()
    l2, l3, a, b = geom.as_fractions()
    mech = load(CLAIMS).with_params({"l2": l2, "l3": l3, "a": a, "b": b})
    res = {r.id: r for r in verify_claims(mech, CLAIMS, select=PAPER_CHECKS,
                                          overrides=_overrides())}
    checks = []

    # fact 1: det A is proportional to S_P and free of the joint variables
    sp, free = res["S_P"], res["S_P_mode_free"]
    k = _inverse(sp.evidence.get("constant"))
    checks.append(Check("det A = k * S_P", "IV.B, model fact 1",
                        bool(sp.verdict and free.verdict),
                        f"k = {k}, no joint variable in det A: {bool(free.verdict)}"))

    # det B and S_s
    sb = res["S_s"]
    kb = sb.evidence.get("constant")
    checks.append(Check("det B = k * rho1 cos(alpha2) sin(alpha3)", "IV.B, S_s",
                        sb.verdict is True,
                        f"k = {_inverse(kb)} (paper: l2 l3 = {to_fmpq(l2) * to_fmpq(l3)} "
                        "up to sign)"))

    # det A = -f'(phi) at the pose's own angle (docs/model.md fact 6: dkp_in_aspect = dkp / 2)
    checks.append(Check("det A = -df/dphi on the DKP circle", "eq. (10); our lemma",
                        res["det_A_is_minus_df_dphi"].verdict is True,
                        "so DKP solutions alternate in det A sign: dkp_in_aspect = dkp/2"))

    # fact 3: the workspace discriminant factors as const (1+T^2)^k S_P^2 S_C
    # (on certify.algebra's dedicated derivation, independent of the claims')
    wp = workspace_polynomials(geom)
    Rt = _ctx(TAN_VARS)
    x_, y_, T = Rt.gens()
    rebuilt = wp.const * (1 + T * T) ** wp.power * wp.sp_tan ** 2 * wp.sc_tan
    fac = wp.disc_tan.factor()
    shape = sorted(((f.total_degree(), m) for f, m in fac[1]))
    checks.append(Check("disc(g(X)) = const (1+T^2)^k S_P^2 S_C", "model fact 3",
                        (rebuilt - wp.disc_tan).is_zero(),
                        f"const = {wp.const}, k = {wp.power}; flint factor: "
                        f"(total degree, multiplicity) {shape}"))

    # fact 2: eq. (11) is the DKP discriminant in joint coordinates
    e = res["eq11"]
    if e.status == "not applicable":
        checks.append(Check("eq. (11) = k * disc_t(DKP quartic)", "eq. (11), model fact 2",
                            None, "eq. (11) is printed for l2 = l3 = 3, a = b = 1 only"))
    else:
        checks.append(Check("eq. (11) = k * disc_t(DKP quartic)", "eq. (11), model fact 2",
                            e.verdict is True,
                            f"k = {_inverse(e.evidence.get('constant'))}; {e.detail}"))

    # S_C of section IV.E against the derived one, in tan-half form
    e = res["S_C"]
    if e.status == "not applicable":
        checks.append(Check("S_C (IV.E) = k * derived S_C", "IV.E", None,
                            "printed for the paper's geometry only; derived S_C used"))
    else:
        checks.append(Check("S_C (IV.E) = k * derived S_C", "IV.E, model fact 3",
                            e.verdict is True,
                            f"k = {_inverse(e.evidence.get('constant'))}; {e.detail}"))

    # pi_W(S_s): the workspace image of cos(alpha2) = 0 and sin(alpha3) = 0
    e = res["pi_W_S_s"]
    if e.status == "not applicable":
        checks.append(Check("pi_W(S_s)", "IV.C", None, "printed for the paper's geometry only"))
    else:
        checks.append(Check("pi_W(S_s) = {y = +-l2, x + b cos(phi) = +-l3}", "IV.C",
                            e.verdict is True,
                            e.detail))
    return checks


def _inverse(k):
    """derived / printed from the claims' printed / derived constant (text)."""
    if k is None:
        return None
    q = flint.fmpq(*map(int, k.split("/"))) if "/" in k else flint.fmpq(int(k))
    return 1 / q


def checks_json(checks) -> list[dict]:
    return [asdict(c) for c in checks]

"""Claims files: a paper's statements about one mechanism, each checked exactly.

A claims file is a small TOML document (read with :mod:`tomllib`) that lists
what a paper says about a mechanism: a polynomial it prints for det A, det B,
the direct kinematic (DKP) polynomial, its discriminant or a characteristic
surface, and counts (assembly modes, DKP solutions at a joint point, working
modes, cusps of a joint slice, W-aspects, uniqueness domains, the measure of a
label's points in a map). :func:`verify_claims` reads the file, checks
the whole of it before any computation (a malformed claim raises
:class:`~certify.errors.InputError` with one line naming the claim), then
answers each claim true, false or undecided, with its evidence.

Format
------
.. code-block:: toml

    mechanism = "rpr2prr"          # optional: the claims are about this mechanism
    title = "Chablat, Moroz, Wenger"  # optional

    [variables]                    # optional: the paper's names, mapped explicitly
    c = "cos(phi)"                 # a polynomial in the mechanism's variables
    C2 = "cos(alpha2)"             #   and parameters, or
    t = "tan(phi/2)"               # the tan-half of one of its angles

    [[claim]]
    id = "eq11"                    # unique; names the claim in every message
    source = "eq. (11)"            # where the paper states it
    kind = "dkp_discriminant"
    relation = "equal"
    polynomial = "rho1**8 + ..."
    stated_for = { l2 = "3", l3 = "3", a = "1", b = "1" }   # optional
    note = "..."                   # optional, printed with the verdict

Polynomial kinds (the derived object in brackets): ``det_a`` (det A = dF/dX),
``det_b`` (det B = dF/dq), ``dkp`` (the reduced DKP polynomial
:class:`certify.derive.Reduction` ``G``), ``dkp_discriminant`` (its
discriminant in the reduced variable, a polynomial in the joints: pi_Q(S_P)),
``workspace_discriminant`` (that discriminant composed with the inverse
kinematics, in the pose), ``characteristic_surface`` (the product of the
factors of :func:`certify.derive.characteristic_surfaces`) and
``serial_singularity_image`` (pi_W(S_s): the pose polynomials where a leg's
dF_i/dq_i vanishes). Their relations:

* ``equal``: the claimed polynomial is a non-zero constant times the derived
  one (``constant = "k"`` fixes the constant);
* ``same_zero_set``: the same squarefree part up to a constant (TRUE: the
  same complex zero set, hence the same real one); when the squarefree parts
  differ the verdict is FALSE only with a real witness (a real zero of one
  off the other), else UNDECIDED: different complex zero sets can have the
  same real points;
* ``divides``: the claimed polynomial divides the derived one (a factor);
* ``factorisation``: ``factors = [["text", multiplicity], ...]`` whose product
  is the derived polynomial up to a constant (or ``constant``);
* ``degree``: ``value`` is the degree in ``variable`` (a claim variable or a
  mechanism variable);
* ``free_of``: the derived polynomial involves none of ``variables``;
* ``set`` (``serial_singularity_image`` only): ``polynomials = [...]`` equal,
  one to one up to constants, to the derived list.

A polynomial kind takes ``fixed = { joint = "value" }`` (rational values) to
compare on a slice: both sides are substituted first (the 3-RPR's
discriminant in all three joints is too large; at rho1 = 17 it is not).

Count kinds: ``max_assembly_modes`` (``value``; ``relation = "at_most"``, the
default, or ``"equal"`` with a ``point`` where ``value`` real solutions are
certified; ``scope = "every"``, the default: at every joint point, or
``"finite"``: at every joint point where the real solutions are finitely
many, the literature's assembly modes. The degree bound is proved for
``finite`` only (:func:`_bound`): a ``scope = "every"`` claim is never TRUE
from it), ``dkp_count`` (``point``, ``value``, optional ``det_a_positive``
and ``det_a_negative``), ``working_modes`` (``value``) and ``cusps``
(``value``; ``slice = "rho1=17"`` for a 3-DOF mechanism, none for a 2-DOF
one). A joint ``point`` gives each joint exactly: a length as a rational
(``"17"``, ``"3/2"``), an angle as ``{ tan_half = "1/5" }`` or as a rational
point of the circle ``{ cos = "3/5", sin = "4/5" }``.

Kinds on maps (the section below says what is proved): ``w_aspects``
(``value``; ``relation = "equal"``, the default, or ``"at_least"``;
optional ``slice``, none for the whole workspace, ``mode``, ``depth``,
``levels``), ``uniqueness_domains`` (``value``; the same relations;
``point``, one joint point or a list of them; optional ``mode`` and, for the
fast map's count in the evidence, ``slice``, ``depth``, ``levels``) and
``region_measure`` (``space = "workspace"`` or ``"joint"``, ``label``, a
table of the label's fields as the maps print them, e.g. ``{ sp_sign = 1,
dkp = 4 }`` or ``{ dkp = 2 }``, ``value`` and ``tolerance``, numbers or
expressions such as ``"6*pi"``; optional ``slice``, ``mode``, ``depth``,
``levels``). ``slice`` is as ``udom map --slice`` takes it (``"y=0.5"``;
none for a 2-DOF mechanism), ``mode`` a working mode as the maps name it
(the signs of the two-branch legs, e.g. ``[1, -1]``; without it a count is
claimed for every working mode), ``depth`` the map's (default
:data:`MAP_DEPTH`: 8 for a 2D map, 4 for a 3D one) and ``levels`` the
refinement of its undecided and boundary leaves (:func:`octree.refine.refine`,
default 0). Label fields: workspace ``reachable`` (true/false), ``sp_sign``
(the sign of det A), ``dkp``, ``dkp_in_aspect``; joint ``mode``, ``dkp``,
``dkp_pos``, ``dkp_neg`` (:func:`certify.labels.decode`).

Method
------
Every polynomial comparison is exact over Q (python-flint ``fmpq_mpoly``) in
one canonical form: each angle ``v`` of the mechanism is written with
``t_v = tan(v/2)`` (``cos v = (1 - t_v^2)/(1 + t_v^2)``,
``sin v = 2 t_v/(1 + t_v^2)``), the numerator is kept and its factors
``1 + t_v^2`` are divided out, as :func:`certify.algebra.trig_to_tan` and
:func:`certify.algebra.strip_factor` do for the paper's S_C. Two trigonometric
polynomials are equal on the circles (modulo ``cos^2 + sin^2 = 1``) exactly
when these numerators are equal, they have the same sign away from
``v = pi`` (``1 + t^2 > 0``), and the numerators live in a polynomial ring
over Q, a unique factorisation domain, where divisibility and squarefree
parts are defined. Polynomials are read by :func:`certify.mechanism.parse_polynomial`
(the package's AST reader: never ``eval``).

Evidence: an ``equal`` that fails carries two rational points ``a, b`` of the
canonical variables with ``p(a) q(b) != p(b) q(a)`` (the claimed ``p`` over the
derived ``q`` is not constant), checkable with :class:`fractions.Fraction`; a
``divides`` that fails its exact remainder; a ``same_zero_set`` that fails the
factor of one squarefree part that does not divide the other and, when one is
found, a rational line on which that factor has a real root (a rational
interval where it changes sign) at which the other polynomial does not vanish.
A ``same_zero_set`` without such a line is UNDECIDED. A count that fails
has a joint point with more certified solutions, or a proved bound below it.
Counts come from the certified functions of the package:
:class:`certify.generic_exact.ExactMechanism` (exact real-root isolation of
the reduced polynomial at a rational joint point, each root taken back to a
solution with the degeneracy factor proved non-zero) and
:func:`certify.triple.find_cusps` (Krawczyk proofs, every other box excluded).
No floating point enters a verdict but the measures of the claims on maps
(float sums of leaf measures, widened outwards by a margin far above their
roundings: :mod:`certify.bounds`); a claim that cannot be decided is
reported undecided, never true.

Claims on maps
--------------
certify never builds a map (the maps are octree's): :func:`verify_claims`
takes a ``mapper`` from its caller (``udom verify`` passes
:func:`octree.claims.claim_mapper`), asks it for the fast map of a space or
slice at a depth, in a working mode, refined or not, and proves the map
itself (:func:`certify.maps.certify_map`: a status per leaf). A verdict TRUE
or FALSE comes from these proofs and from exact DKP solutions only; what the
fast map estimates (its own count of W-aspects, :func:`octree.regions.w_aspects`,
or of uniqueness domains, :func:`octree.domains.analyze_map`; its measure of
a label) is reported in the evidence as not proved. Without a mapper such a
claim is UNDECIDED with one line saying so (``uniqueness_domains`` needs a
map for its evidence only). When the derivation proved the workspace labels
the same in every working mode (:attr:`certify.derive.Derivation.mode_independent`,
the RPR-2PRR, docs/model.md fact 4) one map, the first mode's, stands for all
of them; otherwise each working mode has its own map.

* ``region_measure``: the measure of the set of points of the map's domain
  whose label has the claimed fields (all the regions of that label, not one
  connected region: a connected region of a fast map is not a proved set),
  in the map's coordinates (angles in radians: the numbers ``udom map``
  prints). :func:`certify.bounds.measure_enclosure` encloses it in
  ``[lower, upper]``: ``lower`` the measure of the leaves proved to carry
  it (CERTIFIED leaves of that label; in the workspace also leaves whose
  reachability and sign of det A alone are proved, for a label of these
  fields only), ``upper`` the domain's measure minus that of the leaves
  proved not to carry it, widened outwards by a margin above every rounding.
  TRUE when ``[lower, upper]`` lies in ``[value - tolerance, value +
  tolerance]``, FALSE when the two are disjoint (compared as arb balls, the
  value an exact expression), else UNDECIDED with both intervals. Every
  leaf the proofs leave open counts in ``upper``, wherever it lies: a piece
  of the set may hide in it; a deeper map or ``levels`` narrow the enclosure.
* ``w_aspects``: a proved lower bound per working mode
  (:func:`certify.bounds.w_aspect_bound`): the leaves proved reachable with a
  proved sign of det A, counted in pieces that no connected set of that sign
  can join (each way between them closed by leaves proved of the other sign
  or unreachable). Leaves of different signs of det A lie in different
  aspects, and so do two such pieces; so ``at_least`` is TRUE when the bound
  reaches ``value`` in every working mode of the claim, ``equal`` FALSE when
  it exceeds ``value`` in one, and otherwise UNDECIDED: no upper bound is
  proved (a small aspect can hide in one undecided leaf, and pieces not
  proved apart may still be apart; certify_map's ``count_components_proved``
  counts components of the DKP count, not aspects, and octree's joins are
  the fast map's).
* ``uniqueness_domains``: a uniqueness domain of working mode ``i`` is a
  maximal connected set of the workspace of that mode on which the DKP of
  the mode has one solution (the definition of Wenger and Chablat; the paper,
  and :mod:`octree.domains`, build them as unions of basic regions). No
  domain holds two DKP solutions of one joint point in mode ``i``, and a
  non-singular solution (det A and the legs' dF_i/dq_i proved non-zero, as
  every exact solution here is) lies in one (a connected neighbourhood of it
  is such a set, and is held in a maximal one). So ``n`` certified solutions of one joint point in mode ``i``
  (:meth:`certify.generic_exact.ExactMechanism.solutions`, each solution's
  mode read from the signs of its legs' dF_i/dq_i) prove at least ``n``
  uniqueness domains in mode ``i``, even where the list of solutions might
  be incomplete. The bound of a mode is the largest over the claim's points;
  the verdicts are those of ``w_aspects``. With ``slice``, ``depth`` or
  ``levels`` the fast map's count (:func:`octree.domains.analyze_map`, of
  the slice when one is given: a slice's uniqueness domains are not the
  sections of the 3D ones) is in the evidence, not proved.
"""
from __future__ import annotations

import random
import re
import time
import tomllib
from dataclasses import dataclass, field
from fractions import Fraction
from importlib import resources
from pathlib import Path

import flint

from .algebra import strip_factor
from .errors import InputError
from .mechanism import (BUILTINS, Mechanism, cos_name, exact_number, load,
                        parse_polynomial, sin_name)

POLY_KINDS = ("det_a", "det_b", "dkp", "dkp_discriminant", "workspace_discriminant",
              "characteristic_surface", "serial_singularity_image")
COUNT_KINDS = ("max_assembly_modes", "dkp_count", "working_modes", "cusps",
               "w_aspects", "uniqueness_domains", "region_measure")
#: the kinds read from a map (and exact points): see the module notes, "Claims on maps"
MAP_KINDS = ("w_aspects", "uniqueness_domains", "region_measure")
POLY_RELATIONS = ("equal", "same_zero_set", "divides", "factorisation", "degree", "free_of")
#: keys a claim may have, per kind family (anything else is refused: a typo
#: such as ``polynomal`` must not silently drop the statement)
_COMMON = {"id", "source", "kind", "relation", "note", "stated_for"}
_POLY_KEYS = _COMMON | {"polynomial", "polynomials", "factors", "constant", "value",
                        "variable", "variables", "fixed", "form"}
_COUNT_KEYS = {"max_assembly_modes": _COMMON | {"value", "point", "scope"},
               "dkp_count": _COMMON | {"value", "point", "det_a_positive", "det_a_negative"},
               "working_modes": _COMMON | {"value"},
               "cusps": _COMMON | {"value", "slice"},
               "w_aspects": _COMMON | {"value", "slice", "mode", "depth", "levels"},
               "uniqueness_domains": _COMMON | {"value", "point", "mode", "slice", "depth",
                                                "levels"},
               "region_measure": _COMMON | {"space", "slice", "label", "value", "tolerance",
                                            "mode", "depth", "levels"}}
#: relations of the count kinds (the first is the default)
_COUNT_RELATIONS = {"max_assembly_modes": ("at_most", "equal"),
                    "w_aspects": ("equal", "at_least"),
                    "uniqueness_domains": ("equal", "at_least"),
                    "region_measure": ("equal",)}
#: the depth of a claim's map when it gives none, by the map's dimension
#: (2D slices and 2-DOF spaces; 3D spaces), and the deepest a claim may ask
MAP_DEPTH = {2: 8, 3: 4}
MAP_DEPTH_MAX = {2: 14, 3: 8}
#: refinement levels (``levels``) a claim may ask, at most
MAP_LEVELS_MAX = 4
#: label fields of the two spaces as the maps print them (certify.labels.decode)
LABEL_FIELDS = {"workspace": ("reachable", "sp_sign", "dkp", "dkp_in_aspect"),
                "joint": ("mode", "dkp", "dkp_pos", "dkp_neg")}
_TAN = re.compile(r"^\s*tan\(\s*([A-Za-z_][A-Za-z_0-9]*)\s*/\s*2\s*\)\s*$")
#: what a ``max_assembly_modes`` claim is about: ``every`` joint point (the
#: default, the strict reading), or every joint point where the real DKP
#: solutions are ``finite`` in number (assembly modes as isolated solutions)
SCOPES = ("every", "finite")
#: a discriminant in t of a 3-DOF mechanism with more than two free joints is
#: computed only below this many coefficient terms (certify.derive does the same)
DISC_TERMS_MAX = 40


def tan_name(v: str) -> str:
    """Canonical-ring variable standing for ``tan(v/2)`` of an angle ``v``."""
    return f"t_{v}"


# --- results -----------------------------------------------------------------
@dataclass
class ClaimResult:
    """The verdict on one claim.

    Attributes
    ----------
    id, kind, relation, source, note : str
        As in the claims file.
    verdict : bool or None
        True (proved), False (refuted, with evidence) or None (undecided, or
        not applicable: ``status`` says which).
    status : str
        ``"true"``, ``"false"``, ``"undecided"`` or ``"not applicable"``.
    detail : str
        One line: what was computed.
    evidence : dict
        JSON-able evidence (exact numbers as strings).
    claimed, derived : python-flint polynomials or None
        The two sides in the canonical tan-half form (module notes), for a
        polynomial claim; kept out of :meth:`as_json` (strings are there).
    factor : python-flint polynomial or None
        For a ``same_zero_set`` that fails: the factor of one side that does
        not divide the other (the evidence's ``witness`` line is about it).
    """

    id: str
    kind: str
    relation: str
    source: str
    verdict: bool | None
    status: str
    detail: str
    evidence: dict = field(default_factory=dict)
    note: str = ""
    seconds: float = 0.0
    claimed: object = field(default=None, repr=False)
    derived: object = field(default=None, repr=False)
    factor: object = field(default=None, repr=False)

    def line(self) -> str:
        """One line of text: tag, id, source, detail."""
        tag = {"true": "TRUE", "false": "FALSE", "undecided": "UNDECIDED",
               "not applicable": "N/A"}[self.status]
        return " ".join(f"{tag}  {self.id} ({self.source}): {self.detail}".split())

    def as_json(self) -> dict:
        """A JSON-able dict (exact numbers as strings)."""
        return _jsonable({"id": self.id, "kind": self.kind, "relation": self.relation,
                          "source": self.source, "verdict": self.verdict,
                          "status": self.status, "detail": self.detail,
                          "evidence": self.evidence, "note": self.note,
                          "seconds": self.seconds})


def _jsonable(v):
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, flint.fmpz):
        return int(v)
    return str(v)


def _status(verdict) -> str:
    return {True: "true", False: "false", None: "undecided"}[verdict]


# --- the canonical form ------------------------------------------------------
class Algebra:
    """Rings, claim parsing and the canonical tan-half form for one mechanism.

    Parameters
    ----------
    m : Mechanism
    aliases : dict
        Claim variable name -> its definition (``"tan(v/2)"`` or a polynomial
        in the mechanism's variables and parameters).
    where : str
        Prefix of error messages (the claims file).
    """

    def __init__(self, m: Mechanism, aliases: dict, where: str):
        self.m = m
        self.where = where
        self.angles = [v.name for v in m.variables if v.is_angle]
        self.lengths = [v.name for v in m.variables if not v.is_angle]
        self.canon_names = tuple(tan_name(v.name) if v.is_angle else v.name
                                 for v in m.variables)
        self.C = flint.fmpq_mpoly_ctx.get(self.canon_names, "lex")
        reserved = set(m.ring_names) | set(self.canon_names) | set(m.param_values) \
            | {v.name for v in m.variables} | {"pi", "cos", "sin", "tan", "sqrt"}
        for name in aliases:
            if not re.fullmatch(r"[A-Za-z_][A-Za-z_0-9]*", name) or name in reserved:
                raise InputError(f"{where}: [variables] {name!r} is not a free name (it is "
                                 f"reserved, a variable or a parameter of {m.name})")
        self.alias_names = tuple(aliases)
        # input ring: the mechanism's ring, tan-halves, and the claim's own names
        names = tuple(m.ring_names) + tuple(tan_name(v) for v in self.angles) \
            + self.alias_names
        self.I = flint.fmpq_mpoly_ctx.get(names, "lex")
        self.alias_values = {}
        for name, text in aliases.items():
            if not isinstance(text, str):
                raise InputError(f"{where}: [variables] {name} must be a string such as "
                                 "\"cos(phi)\" or \"tan(phi/2)\"")
            mt = _TAN.match(text)
            if mt:
                v = mt.group(1)
                if v not in self.angles:
                    raise InputError(f"{where}: [variables] {name} = {text!r}: {v!r} is "
                                     f"not an angle of {m.name} ({', '.join(self.angles)})")
                self.alias_values[name] = self._gen(tan_name(v))
            else:
                self.alias_values[name] = self._parse(text, f"[variables] {name}",
                                                      with_aliases=False)

    def _gen(self, name):
        return self.I.gen(self.I.variable_to_index(name))

    def _parse(self, text, what, with_aliases=True):
        if not isinstance(text, str) or not text.strip():
            raise InputError(f"{self.where}: {what}: give the polynomial as a string")
        free = self.lengths + [tan_name(v) for v in self.angles]
        if with_aliases:
            free += list(self.alias_names)
        # a claim's text may span lines (TOML multi-line strings): one line first
        flat = " ".join(text.split())
        try:
            p = parse_polynomial(flat, self.I, self.m.param_values, free, self.angles, what)
        except InputError as exc:
            # one line, without the polynomial's (long) text
            msg = str(exc).replace(" " + repr(flat), "")
            raise InputError(" ".join(f"{self.where}: {msg}".split()))
        return p

    def parse(self, text, what):
        """A claim's polynomial text, its claim variables substituted, in the input ring."""
        p = self._parse(text, what)
        if self.alias_names and any(p.degrees()[self.I.variable_to_index(a)]
                                    for a in self.alias_names):
            subs = [self.alias_values.get(n, self.I.gen(i))
                    for i, n in enumerate(self.I.names())]
            p = p.compose(*subs, ctx=self.I)
        return p

    def uses(self, p, names) -> bool:
        R = p.context()
        degs = p.degrees()
        return any(degs[R.variable_to_index(n)] > 0 for n in names if n in R.names())

    def canon(self, p):
        """The canonical tan-half form (module notes) of a polynomial in the
        mechanism's ring, the input ring or the canonical ring."""
        if p.is_zero():
            return self.C.constant(0)
        R = p.context()
        names = R.names()
        idx = {n: i for i, n in enumerate(names)}
        tg = {v: self.C.gen(self.C.variable_to_index(tan_name(v))) for v in self.angles}
        roles = []
        for v in self.angles:
            ic, is_ = idx.get(cos_name(v)), idx.get(sin_name(v))
            if ic is None and is_ is None:
                continue
            d = max((mon[ic] if ic is not None else 0) + (mon[is_] if is_ is not None else 0)
                    for mon in p.monoms())
            roles.append((v, ic, is_, d))
        plain = [(i, self.C.gen(self.C.variable_to_index(n))) for i, n in enumerate(names)
                 if n in self.canon_names]
        pw = {}

        def power(key, base, e):
            k = (key, e)
            if k not in pw:
                pw[k] = base ** e
            return pw[k]
        out = self.C.constant(0)
        for mon, cf in p.terms():
            term = self.C.constant(cf)
            for v, ic, is_, d in roles:
                ec = mon[ic] if ic is not None else 0
                es = mon[is_] if is_ is not None else 0
                t = tg[v]
                term *= power(("c", v), 1 - t * t, ec) * power(("s", v), 2 * t, es) \
                    * power(("o", v), 1 + t * t, d - ec - es)
            for i, g in plain:
                if mon[i]:
                    term *= power(("g", i), g, mon[i])
            out += term
        if out.is_zero():
            return out
        for v in self.angles:
            t = tg[v]
            out, _ = strip_factor(out, 1 + t * t)
        return out

    def fix(self, p, fixed: dict):
        """Substitute exact values (canonical variable -> fmpq) into a canonical polynomial."""
        if not fixed:
            return p
        subs = [self.C.constant(fixed[n]) if n in fixed else self.C.gen(i)
                for i, n in enumerate(self.C.names())]
        return p.compose(*subs, ctx=self.C)


def _fq(q: Fraction):
    return flint.fmpq(q.numerator, q.denominator)


def ratio(p, q):
    """The non-zero rational ``k`` with ``p == k q``, or None (certify.paper.ratio)."""
    if q.is_zero():
        return flint.fmpq(1) if p.is_zero() else None
    if p.is_zero():
        return None
    k = p.leading_coefficient() / q.leading_coefficient()
    return k if (p - q * k).is_zero() else None


def _short(p, n=120) -> str:
    s = str(p)
    return s if len(s) <= n else s[:n] + f"... ({len(p)} terms)"


def _point_eval(p, point: dict):
    """Exact value of a canonical polynomial at ``{name: fmpq}``."""
    names = p.context().names()
    return p(*[point.get(n, flint.fmpq(0)) for n in names])


def _random_point(names, rng):
    return {n: flint.fmpq(rng.randint(-9, 9), rng.randint(1, 7)) for n in names}


def _ratio_witness(p, q, k=None, tries=200):
    """Rational points where ``p / q`` is not constant (or not ``k``), or None.

    With ``k``: one point ``a`` with ``p(a) != k q(a)``. Without: two points
    ``a, b`` with ``p(a) q(b) != p(b) q(a)``. When ``p`` is not a constant
    multiple of ``q`` the polynomial ``p(a) q(b) - p(b) q(a)`` is not zero, so
    random rational points find one (a seeded generator: reproducible).
    """
    rng = random.Random(20240530)
    names = p.context().names()
    fmt = lambda a: {n: str(v) for n, v in a.items()}           # noqa: E731
    if k is not None:
        for _ in range(tries):
            a = _random_point(names, rng)
            pa, qa = _point_eval(p, a), _point_eval(q, a)
            if pa != k * qa:
                return {"points": [fmt(a)], "claimed": [str(pa)], "derived": [str(qa)],
                        "why": f"claimed != {k} * derived at this point"}
        return None
    for _ in range(tries):
        a, b = _random_point(names, rng), _random_point(names, rng)
        pa, pb, qa, qb = _point_eval(p, a), _point_eval(p, b), _point_eval(q, a), _point_eval(q, b)
        if pa * qb != pb * qa:
            return {"points": [fmt(a), fmt(b)], "claimed": [str(pa), str(pb)],
                    "derived": [str(qa), str(qb)],
                    "why": "claimed(a) * derived(b) != claimed(b) * derived(a): "
                           "no constant k gives claimed = k * derived"}
    return None


def _dyadic(x) -> Fraction:
    """An arb midpoint or radius (a dyadic number) as an exact Fraction."""
    m, e = x.man_exp()
    return Fraction(int(m)) * Fraction(2) ** int(e)


def _zero_witness(f, q, tries=40):
    """A rational line where ``f`` has a real root at which ``q`` is not zero.

    All variables of ``f`` but one (the one of highest degree) are given small
    rational values; on that line ``h``, the squarefree part of ``f`` with its
    common factor with ``q`` divided out, shares no root with ``q``; a real
    root of ``h`` (isolated by arb, an imaginary part exactly zero) is then a
    real zero of ``f`` where ``q`` does not vanish. Returns the line, the
    root's rational isolating interval ``[lo, hi]`` (``f`` changes sign on it)
    or None.
    """
    rng = random.Random(20240531)
    names = f.context().names()
    degs = f.degrees()
    if f.is_constant():
        return None
    j = max(range(len(names)), key=lambda i: degs[i])
    var = names[j]
    old = flint.ctx.prec
    flint.ctx.prec = 256
    try:
        for _ in range(tries):
            pt = {n: flint.fmpq(rng.randint(-9, 9), rng.randint(1, 5))
                  for n in names if n != var}

            def uni(p):
                c = [flint.fmpq(0)] * (p.degrees()[j] + 1)
                for mon, cf in p.terms():
                    v = cf
                    for i, e in enumerate(mon):
                        if i != j and e:
                            v *= pt[names[i]] ** e
                    c[mon[j]] += v
                return flint.fmpq_poly(c)
            f1, q1 = uni(f), uni(q)
            if f1.degree() < 1 or q1.is_zero():
                continue
            sf = f1 / f1.gcd(f1.derivative())
            h = sf / sf.gcd(q1) if q1.degree() > 0 else sf
            if h.degree() < 1:
                continue
            for z, _ in h.numer().complex_roots():
                if not z.imag.is_zero():
                    continue
                # a rational interval around the ball (mid and radius are dyadic)
                midq, radq = _dyadic(z.real.mid()), _dyadic(z.real.rad())
                radq = max(radq * 2, Fraction(1, 10 ** 30))
                lo, hi = midq - radq, midq + radq
                vl, vh = f1(_fq(lo)), f1(_fq(hi))
                if vl * vh >= 0:
                    continue
                # q has no root in [lo, hi]: its real roots' balls lie outside
                if q1.degree() > 0 and any(
                        w.imag.is_zero() and not (w.real < flint.arb(_fq(lo))
                                                  or w.real > flint.arb(_fq(hi)))
                        for w, _ in q1.numer().complex_roots()):
                    continue
                return {"line": {n: str(v) for n, v in pt.items()}, "variable": var,
                        "interval": [str(lo), str(hi)],
                        "why": "the factor changes sign on the interval (a real root) "
                               "and the other polynomial has no root there"}
    finally:
        flint.ctx.prec = old
    return None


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


def _squarefree(p):
    """Product of the distinct irreducible factors of ``p`` (its squarefree part)."""
    _, fs = p.factor_squarefree()
    out = p.context().constant(1)
    for f, _ in fs:
        out *= f
    return out


# --- the claims file -----------------------------------------------------------
@dataclass
class Claim:
    """One validated claim: its table and everything parsed from it."""

    id: str
    kind: str
    relation: str
    source: str
    note: str
    applicable: bool
    stated_for: dict
    data: dict
    claimed: object = None         # canonical polynomial (polynomial kinds)
    claimed_list: tuple = ()       # canonical polynomials of ``set``
    factors: tuple = ()            # (canonical factor, multiplicity) of ``factorisation``
    constant: object = None        # fmpq
    fixed: dict = field(default_factory=dict)    # canonical name -> fmpq
    point: dict = field(default_factory=dict)    # ring name -> fmpq
    point_text: dict = field(default_factory=dict)
    variable: str | None = None    # canonical variable (degree) or reduced pose variable
    variables: tuple = ()          # canonical variables (free_of)
    reduction: str | None = None   # the DKP reduction's pose variable (None: the first)
    points: tuple = ()             # (ring values, text) of each joint point (uniqueness_domains)
    modes: tuple = ()              # indices of the working modes the claim is about
    map: dict = field(default_factory=dict)   # space, slice, depth, levels of its map
    label: dict = field(default_factory=dict)  # region_measure: the label's fields
    number: object = None          # region_measure: value and tolerance (arb balls)


def shipped(name: str):
    """Path of a claims file shipped with the package (``certify/claim_files/NAME.toml``)."""
    return resources.files("certify").joinpath("claim_files", f"{name}.toml")


def _read(path) -> tuple:
    p = str(path)
    if p in BUILTINS or (not p.endswith(".toml") and shipped(p).is_file()):
        res = shipped(p)
        return res.read_text(), f"claims {p}"
    fp = Path(p)
    if fp.suffix != ".toml" or not fp.is_file():
        raise InputError(f"claims file {p!r} not found: give a .toml file that exists or "
                         f"a shipped one ({', '.join(BUILTINS)})")
    return fp.read_text(), str(fp)


def _int(value, what) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise InputError(f"{what}: value must be a whole number >= 0, got {value!r}")
    return value


def _angle_tan(v, spec, what) -> Fraction:
    """The rational tan-half of an angle given as ``{tan_half}`` or ``{cos, sin}``."""
    if not isinstance(spec, dict) or not (set(spec) == {"tan_half"}
                                          or set(spec) == {"cos", "sin"}):
        raise InputError(f"{what}: the angle {v} is given as {{ tan_half = \"p/q\" }} or "
                         "{ cos = \"p/q\", sin = \"r/s\" } (a rational point of the circle)")
    if "tan_half" in spec:
        return exact_number(spec["tan_half"])
    c, s = exact_number(spec["cos"]), exact_number(spec["sin"])
    if c * c + s * s != 1:
        raise InputError(f"{what}: cos^2 + sin^2 = {c * c + s * s}, not 1, for {v}")
    if c == -1:
        raise InputError(f"{what}: {v} = pi has no tan-half; give a point near it")
    return s / (1 + c)


def _joint_point(m: Mechanism, spec, what, partial=False):
    """``(ring values, canonical values, text)`` of a joint point given exactly."""
    if not isinstance(spec, dict) or not spec:
        raise InputError(f"{what}: give the joint point as a table {{ joint = value }}")
    joints = {v.name: v for v in m.joints}
    unknown = set(spec) - set(joints)
    if unknown:
        raise InputError(f"{what}: {', '.join(sorted(unknown))} is not a joint of "
                         f"{m.name} ({', '.join(joints)})")
    if not partial and set(spec) != set(joints):
        raise InputError(f"{what}: the point needs every joint of {m.name} "
                         f"({', '.join(joints)})")
    ring, canon, text = {}, {}, {}
    for name, val in spec.items():
        v = joints[name]
        if v.is_angle:
            T = _angle_tan(name, val, what)
            d = 1 + T * T
            ring[cos_name(name)], ring[sin_name(name)] = _fq((1 - T * T) / d), _fq(2 * T / d)
            canon[tan_name(name)] = _fq(T)
            text[name] = f"tan_half {T}"
        else:
            if isinstance(val, dict):
                raise InputError(f"{what}: the length {name} is a number such as \"17\"")
            q = exact_number(val)
            ring[name] = canon[name] = _fq(q)
            text[name] = str(q)
    return ring, canon, text


def load_claims(m: Mechanism, path, overrides: dict | None = None) -> tuple:
    """Read and validate a claims file for the mechanism ``m`` (module notes).

    Everything is checked before any computation: unknown keys, kinds and
    relations, missing fields, polynomial texts (parsed), variable names,
    joint points, slices. A problem raises :class:`InputError` in one line
    that names the file and the claim. ``overrides``: ``{claim id: {key:
    value}}`` replaces fields of the file's tables (the transcriptions of
    :mod:`certify.paper` are kept as module attributes a caller may change).
    Returns ``(claims, algebra)``: the :class:`Claim` list and the
    :class:`Algebra` their polynomials were read in.
    """
    text, where = _read(path)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(" ".join(f"{where}: not valid TOML ({exc})".split()))
    unknown = set(doc) - {"mechanism", "title", "description", "source", "variables", "claim"}
    if unknown:
        raise InputError(f"{where}: unknown key(s) {', '.join(sorted(unknown))}; use "
                         "mechanism, title, source, [variables] and [[claim]] tables")
    if "mechanism" in doc and doc["mechanism"] != m.name:
        raise InputError(f"{where}: the claims are about {doc['mechanism']!r}, not "
                         f"{m.name!r}; give --mechanism {doc['mechanism']}")
    aliases = doc.get("variables", {})
    if not isinstance(aliases, dict):
        raise InputError(f"{where}: [variables] must be a table name = \"definition\"")
    tables = doc.get("claim")
    if not isinstance(tables, list) or not tables or not all(isinstance(t, dict) for t in tables):
        raise InputError(f"{where}: no claims; write each as a [[claim]] table")
    alg = Algebra(m, aliases, where)
    claims, seen = [], set()
    for k, raw in enumerate(tables):
        cid = raw.get("id")
        if not isinstance(cid, str) or not cid.strip():
            raise InputError(f"{where}: claim number {k + 1} has no id (id = \"...\")")
        if cid in seen:
            raise InputError(f"{where}: claim {cid!r} is given twice")
        seen.add(cid)
        raw = dict(raw, **(overrides or {}).get(cid, {}))
        claims.append(_claim(m, alg, raw, f"{where}: claim {cid!r}"))
    unused = set(overrides or {}) - seen
    if unused:
        raise InputError(f"{where}: no claim {', '.join(sorted(unused))} to override")
    return claims, alg


def _claim(m, alg, raw, what) -> Claim:
    for key in ("source", "kind"):
        if not isinstance(raw.get(key), str) or not raw[key].strip():
            raise InputError(f"{what}: missing field {key!r} (a string)")
    kind = raw["kind"]
    if kind in POLY_KINDS:
        allowed = _POLY_KEYS
        rel = raw.get("relation")
        rels = ("set",) if kind == "serial_singularity_image" else POLY_RELATIONS
        if rel not in rels:
            raise InputError(f"{what}: relation must be one of {', '.join(rels)} for "
                             f"kind {kind}, got {rel!r}")
    elif kind in COUNT_KINDS:
        allowed = _COUNT_KEYS[kind]
        rels = _COUNT_RELATIONS.get(kind, ("equal",))
        rel = raw.get("relation", rels[0])
        if rel not in rels:
            raise InputError(f"{what}: relation must be one of {', '.join(rels)} for "
                             f"kind {kind}, got {rel!r}")
    else:
        raise InputError(f"{what}: unknown kind {kind!r}; use one of "
                         f"{', '.join(POLY_KINDS + COUNT_KINDS)}")
    extra = set(raw) - allowed
    if extra:
        raise InputError(f"{what}: unknown field(s) {', '.join(sorted(extra))} for kind "
                         f"{kind}")
    note = raw.get("note", "")
    if not isinstance(note, str):
        raise InputError(f"{what}: note must be a string")
    stated = raw.get("stated_for", {})
    if not isinstance(stated, dict):
        raise InputError(f"{what}: stated_for must be a table {{ param = \"value\" }}")
    pv = m.param_values
    for p_, v_ in stated.items():
        if p_ not in pv:
            raise InputError(f"{what}: stated_for names {p_!r}, not a parameter of "
                             f"{m.name} ({', '.join(pv)})")
    stated = {p_: exact_number(v_) for p_, v_ in stated.items()}
    applicable = all(pv[p_] == v_ for p_, v_ in stated.items())
    c = Claim(id=raw["id"], kind=kind, relation=rel, source=raw["source"], note=note,
              applicable=applicable, stated_for=stated, data=raw)

    def need(key):
        if key not in raw:
            raise InputError(f"{what}: missing field {key!r} for kind {kind}, relation {rel}")
        return raw[key]

    def poly(text, w):
        p = alg.parse(text, f"claim {c.id!r} {w}")
        form = raw.get("form", "trig")
        if form not in ("trig", "tan-half"):
            raise InputError(f"{what}: form must be \"trig\" or \"tan-half\", got {form!r}")
        if form == "tan-half" and m.dof == 3 and alg.uses(p, ("cos_phi", "sin_phi")):
            raise InputError(f"{what}: form = \"tan-half\" but the {w} has cos(phi) or "
                             "sin(phi); write it in tan(phi/2) (a [variables] name)")
        return alg.canon(p)

    def canon_var(name, w):
        if not isinstance(name, str):
            raise InputError(f"{what}: {w} must be a variable name")
        if name in alg.alias_values:
            q = alg.canon(alg.alias_values[name])
            gens = [n for n in alg.canon_names if q.degrees()[alg.C.variable_to_index(n)]]
            if len(gens) != 1 or q != alg.C.gen(alg.C.variable_to_index(gens[0])):
                raise InputError(f"{what}: {w} {name!r} is not one variable of {m.name} "
                                 "(or the tan-half of one)")
            return gens[0]
        try:
            v = m.variable(name)
        except InputError:
            raise InputError(f"{what}: {w} {name!r} is not a variable of {m.name} "
                             f"({', '.join(x.name for x in m.variables)}) or of [variables]")
        return tan_name(name) if v.is_angle else name

    if kind in POLY_KINDS:
        if "fixed" in raw:
            _, c.fixed, _ = _joint_point(m, raw["fixed"], f"{what}: fixed", partial=True)
        if rel in ("equal", "same_zero_set", "divides"):
            c.claimed = poly(need("polynomial"), "polynomial")
            if c.claimed.is_zero():
                raise InputError(f"{what}: the polynomial is zero")
        elif rel == "factorisation":
            fs = need("factors")
            if not isinstance(fs, list) or not fs or not all(
                    isinstance(f, list) and len(f) == 2 and isinstance(f[0], str)
                    for f in fs):
                raise InputError(f"{what}: factors must be a list [[\"text\", multiplicity], ...]")
            c.factors = tuple((poly(f, f"factor {i + 1}"), _int(e, f"{what}: factor {i + 1}"))
                              for i, (f, e) in enumerate(fs))
        elif rel == "set":
            ps = need("polynomials")
            if not isinstance(ps, list) or not all(isinstance(p, str) for p in ps):
                raise InputError(f"{what}: polynomials must be a list of strings")
            c.claimed_list = tuple(poly(p, f"polynomial {i + 1}") for i, p in enumerate(ps))
        elif rel == "degree":
            c.variable = canon_var(need("variable"), "variable")
            _int(need("value"), what)
        elif rel == "free_of":
            vs = need("variables")
            if not isinstance(vs, list) or not vs:
                raise InputError(f"{what}: variables must be a list of names")
            c.variables = tuple(canon_var(v, "variable") for v in vs)
        if "constant" in raw:
            if rel not in ("equal", "factorisation"):
                raise InputError(f"{what}: constant applies to equal and factorisation only")
            k = exact_number(raw["constant"])
            if k == 0:
                raise InputError(f"{what}: the constant must be non-zero")
            c.constant = _fq(k)
        if "variable" in raw and rel != "degree":
            if kind not in ("dkp", "dkp_discriminant", "workspace_discriminant"):
                raise InputError(f"{what}: variable (the reduced pose variable) applies to "
                                 "the dkp kinds only")
            c.reduction = _reduced_var(m, alg, raw["variable"], what)
        if rel == "degree" and kind in ("dkp", "dkp_discriminant", "workspace_discriminant"):
            if c.variable == tan_name("phi") and m.dof == 3:
                c.reduction = "phi"
            elif c.variable in ("x", "y") and m.dof == 2 and kind == "dkp":
                c.reduction = c.variable
    elif kind in MAP_KINDS:
        _map_claim(m, c, raw, what, need)
    else:
        _int(need("value"), what)
        if kind == "dkp_count" or (kind == "max_assembly_modes" and rel == "equal"):
            c.point, _, c.point_text = _joint_point(m, need("point"), f"{what}: point")
        elif "point" in raw:
            c.point, _, c.point_text = _joint_point(m, raw["point"], f"{what}: point")
        for key in ("det_a_positive", "det_a_negative"):
            if key in raw:
                _int(raw[key], f"{what}: {key}")
        if kind == "max_assembly_modes" and raw.get("scope", "every") not in SCOPES:
            raise InputError(f"{what}: scope must be \"every\" (every joint point) or "
                             f"\"finite\" (every joint point with finitely many real "
                             f"solutions), got {raw.get('scope')!r}")
        if kind == "cusps":
            from .triple import parse_slice
            try:
                parse_slice(m, raw.get("slice"))
            except InputError as exc:
                raise InputError(f"{what}: {exc}")
    return c


def _map_claim(m, c, raw, what, need) -> None:
    """Validate a claim on maps (module notes, "Claims on maps") into ``c``:
    its map (space, slice, depth, levels), working modes, label, numbers and
    joint points. Only the mechanism's derivation is computed (its working
    modes; a few milliseconds, cached)."""
    from .derive import derive
    kind = c.kind
    space = need("space") if kind == "region_measure" else "workspace"
    if space not in ("workspace", "joint"):
        raise InputError(f"{what}: space must be \"workspace\" or \"joint\", got {space!r}")
    slice_text = _map_slice(m, space, raw.get("slice"), what)
    ndim = m.dof - (1 if slice_text is not None else 0)
    depth = raw.get("depth", MAP_DEPTH[ndim])
    if isinstance(depth, bool) or not isinstance(depth, int) \
            or not 1 <= depth <= MAP_DEPTH_MAX[ndim]:
        raise InputError(f"{what}: depth must be a whole number from 1 to "
                         f"{MAP_DEPTH_MAX[ndim]} for a {ndim}D map, got {depth!r}")
    levels = raw.get("levels", 0)
    if isinstance(levels, bool) or not isinstance(levels, int) \
            or not 0 <= levels <= MAP_LEVELS_MAX:
        raise InputError(f"{what}: levels (refinement of the map's undecided and boundary "
                         f"leaves) must be a whole number from 0 to {MAP_LEVELS_MAX}, got "
                         f"{levels!r}")
    d = derive(m)
    mode = _mode_index(m, d, raw["mode"], what) if "mode" in raw else None
    if kind == "region_measure":
        if space == "joint" and mode is not None:
            raise InputError(f"{what}: a joint label holds its own working mode: give it in "
                             "the label (label = { mode = [...] }), not as mode")
        if space == "workspace" and mode is None:
            if not d.mode_independent:
                raise InputError(f"{what}: the workspace labels of {m.name} depend on the "
                                 "working mode: give mode = one of "
                                 f"{[list(n) for n in d.mode_names]}")
            mode = 0
        c.label = _label(d, space, need("label"), what)
        v, t = _real(need("value"), f"{what}: value"), _real(need("tolerance"),
                                                             f"{what}: tolerance")
        if not t >= 0:
            raise InputError(f"{what}: tolerance must be >= 0")
        c.number = (v, t)
    else:
        _int(need("value"), what)
    c.modes = (mode,) if mode is not None else tuple(range(len(d.modes)))
    c.map = {"space": space, "slice": slice_text, "depth": depth, "levels": levels,
             "ndim": ndim,
             "asked": any(k in raw for k in ("depth", "slice", "levels"))}
    if kind == "uniqueness_domains":
        pts = raw.get("point", [])
        if isinstance(pts, dict):
            pts = [pts]
        if not isinstance(pts, list) or not all(isinstance(p, dict) for p in pts):
            raise InputError(f"{what}: point must be a joint point {{ joint = value }} or a "
                             "list of them")
        out = []
        for i, p in enumerate(pts):
            ring, _, text = _joint_point(m, p, f"{what}: point {i + 1}")
            out.append((ring, text))
        c.points = tuple(out)


def _map_slice(m, space, text, what):
    """A claim's slice of a map, checked as :meth:`octree.generic.Pipeline.region`
    checks it (None: the whole space)."""
    from .expressions import parse_value, split_slice
    if text is None:
        return None
    if not isinstance(text, str) or not text.strip():
        raise InputError(f"{what}: slice must be a string NAME=VALUE, e.g. \"y=0.5\"")
    if m.dof == 2:
        raise InputError(f"{what}: {m.name} has 2 degrees of freedom: its spaces are 2D, "
                         "give no slice")
    try:
        name, expr = split_slice(text)
    except InputError as exc:
        raise InputError(f"{what}: {exc}")
    names = [v.name for v in (m.pose if space == "workspace" else m.joints)]
    if name not in names:
        raise InputError(f"{what}: cannot slice the {space} of {m.name} at {name!r}; its "
                         f"coordinates are {', '.join(names)}")
    v = m.variable(name)
    try:
        value = parse_value(expr, angle=v.is_angle)
    except InputError as exc:
        raise InputError(f"{what}: slice {text!r}: {exc}")
    if not v.is_angle:
        lo, hi = m.domain(name)
        if not lo <= value <= hi:
            raise InputError(f"{what}: slice {text!r} lies outside the domain "
                             f"[{lo:g}, {hi:g}] of {name}")
    return text


def _mode_index(m, d, spec, what) -> int:
    """The index (in the derivation's order) of a working mode named as the
    maps name it: the signs of the two-branch legs, e.g. ``[1, -1]``."""
    names = [list(n) for n in d.mode_names]
    if not isinstance(spec, list) or not all(
            isinstance(x, int) and not isinstance(x, bool) and x in (1, -1) for x in spec):
        raise InputError(f"{what}: mode must be a list of signs, one of {names}")
    if tuple(spec) not in d.mode_names:
        raise InputError(f"{what}: mode {spec} is not a working mode of {m.name} "
                         f"(its modes: {names})")
    return d.mode_names.index(tuple(spec))


def _label(d, space, spec, what) -> dict:
    """A label of a map as a table of its fields, checked against the fields
    the maps print (:data:`LABEL_FIELDS`)."""
    allowed = LABEL_FIELDS[space]
    if not isinstance(spec, dict) or not spec:
        raise InputError(f"{what}: label must be a table of {space} label fields, e.g. "
                         + ("{ sp_sign = 1, dkp = 4 }" if space == "workspace"
                            else "{ dkp = 2 }") + f" (fields: {', '.join(allowed)})")
    unknown = sorted(set(spec) - set(allowed))
    if unknown:
        raise InputError(f"{what}: {', '.join(unknown)} is not a field of a {space} label "
                         f"(its fields: {', '.join(allowed)})")
    bits = sum(len(leg.branches) == 2 for leg in d.legs) if d.joint_modes else 0
    for name, v in spec.items():
        if name == "reachable":
            ok = isinstance(v, bool)
            want = "true or false"
        elif name == "sp_sign":
            ok = isinstance(v, int) and not isinstance(v, bool) and v in (1, -1)
            want = "1 or -1"
        elif name == "mode":
            ok = isinstance(v, list) and len(v) == bits and all(
                isinstance(x, int) and not isinstance(x, bool) and x in (1, -1) for x in v)
            want = (f"a list of {bits} signs (one per two-branch leg)" if bits else
                    "[] (the working mode depends on the pose: a joint label has none)")
        else:
            ok = isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 7
            want = "a whole number from 0 to 7 (the maps count to 7)"
        if not ok:
            raise InputError(f"{what}: label field {name} must be {want}, got {v!r}")
    if spec.get("reachable") is False and len(spec) > 1:
        raise InputError(f"{what}: an unreachable pose has no other label field than "
                         "reachable = false")
    return dict(spec)


def _real(v, what):
    """An exact real number (an arb ball) of a number or an expression such as
    ``"12*pi"`` (:func:`certify.expressions.parse_value`)."""
    from .expressions import parse_value
    if isinstance(v, bool) or not isinstance(v, (int, float, str)):
        raise InputError(f"{what} must be a number or an expression such as \"12*pi\"")
    try:
        return parse_value(v if isinstance(v, str) else repr(v), exact=True)
    except InputError as exc:
        raise InputError(f"{what}: {exc}")


def _reduced_var(m, alg, name, what) -> str:
    """The pose variable of a DKP reduction named by a claim (``phi``, its
    tan-half alias, or ``x``/``y`` of a 2-DOF mechanism)."""
    if name in alg.alias_values:
        q = alg.canon(alg.alias_values[name])
        if m.dof == 3 and q == alg.C.gen(alg.C.variable_to_index(tan_name("phi"))):
            return "phi"
    if m.dof == 3 and name == "phi":
        return "phi"
    if m.dof == 2 and name in ("x", "y"):
        return name
    raise InputError(f"{what}: variable {name!r} is not a reduced DKP variable of {m.name} "
                     f"({'phi' if m.dof == 3 else 'x or y'})")


# --- the derived objects -------------------------------------------------------
class Derived:
    """The mechanism's derived objects in canonical form, computed on first use."""

    def __init__(self, m: Mechanism, alg: Algebra):
        from .derive import derive
        self.m, self.alg = m, alg
        self._d = None
        self._derive = derive
        self.cache = {}

    @property
    def d(self):
        if self._d is None:
            self._d = self._derive(self.m)
        return self._d

    def _memo(self, key, fn):
        if key not in self.cache:
            self.cache[key] = fn()
        return self.cache[key]

    def reduction(self, var):
        reds = self.d.reductions
        if var is None:
            return reds[0]
        for r in reds:
            if r.var == var:
                return r
        return None

    def red_var(self, red) -> str:
        """The canonical variable of a reduction (``t_phi`` or ``x``/``y``)."""
        return tan_name("phi") if red.var == "phi" else red.var

    def _input(self, p):
        """A polynomial of the derivation's rings (``t`` for tan(phi/2) in
        :func:`certify.derive.t_context`) in the input ring, by names."""
        I = self.alg.I
        names = p.context().names()
        subs = [I.gen(I.variable_to_index(tan_name("phi") if n == "t" else n)) for n in names]
        return p.compose(*subs, ctx=I)

    def obj(self, kind, red_var=None):
        """``(polynomial or None, note)`` for a polynomial kind."""
        return self._memo((kind, red_var), lambda: self._obj(kind, red_var))

    def _obj(self, kind, red_var):
        alg, m, d = self.alg, self.m, self.d
        if kind == "det_a":
            return alg.canon(d.det_a), "det A = det(dF/dX), derived"
        if kind == "det_b":
            return alg.canon(d.det_b), "det B = det(dF/dq), derived"
        red = self.reduction(red_var)
        if red is None:
            return None, f"no DKP reduction in {red_var}"
        if kind == "dkp":
            return alg.canon(red.G), (f"the reduced DKP polynomial in {red.var} "
                                      f"(degree {red.degree}"
                                      + (" in t = tan(phi/2))" if red.var == "phi" else ")"))
        if kind == "dkp_discriminant":
            P, _ = self.obj("dkp", red_var)
            free = len(m.joints)
            if m.dof == 3 and free > 2 and sum(len(c) for c in red.coeffs) > DISC_TERMS_MAX:
                return None, ("the discriminant in all joints is too large to compute "
                              "here; fix a joint (fixed = { joint = \"value\" })")
            # canonical again: the coefficients' common powers of 1 + t_v^2
            # (joint angles) come out of the discriminant as such powers
            return alg.canon(P.discriminant(self.red_var(red))), \
                f"disc_{self.red_var(red)} of the reduced DKP polynomial"
        if kind == "workspace_discriminant":
            from .derive import substitute_ik, t_context, tan_half, trig
            if not d.mode_independent:
                return None, ("the DKP discriminant is not a polynomial of the pose in "
                              "every working mode (the IK does not substitute it)")
            if m.dof == 3:
                Gt = tan_half(red.G, m, t_context(m))
                disc = Gt.discriminant("t")
            else:
                disc = red.G.discriminant(red.var)
            g = substitute_ik(trig(disc.project_to_context(m.ring), m), m, d.ik_polynomial)
            if g is None:
                return None, "the inverse kinematics does not substitute the discriminant"
            return alg.canon(trig(g, m)), ("the DKP discriminant composed with the inverse "
                                           "kinematics, in the pose")
        if kind == "characteristic_surface":
            from .derive import characteristic_surfaces
            sc = characteristic_surfaces(m)
            if not sc:
                return None, "no characteristic surface derived (certify.derive notes)"
            out = alg.C.constant(1)
            for f in sc:
                out *= alg.canon(self._input(f))
            return out, f"product of the {len(sc)} derived characteristic surface factor(s)"
        raise AssertionError(kind)

    def serial_image(self):
        """``(factors, notes)``: pi_W(S_s), the pose polynomials where a leg's
        dF_i/dq_i = 0 has a solution, one list of irreducible canonical factors.

        A leg ``a q^2 + b q + c = 0`` has ``dF/dq = 2 a q + b = 0`` on its
        discriminant ``b^2 - 4 a c = 0``; a leg ``P cos q + Q sin q + R0 = 0``
        has ``dF/dq = Q cos q - P sin q = 0`` on ``P^2 + Q^2 - R0^2 = 0``. A
        leg whose polynomial is a constant times a sum of two squares
        ``(x - p)^2 + (y - q)^2`` (a circle leg of radius rho at rho = 0) has a
        curve there, not a surface: it is left out, with a note.
        """
        return self._memo("serial", self._serial)

    def _serial(self):
        from .derive import trig
        m, alg = self.m, self.alg
        out, notes = [], []
        for leg in self.d.legs:
            if leg.kind == "length":
                a, b, c = leg.coeffs
                g = trig(b * b - 4 * a * c, m)
            else:
                P, Q, R0 = leg.coeffs
                g = trig(P * P + Q * Q - R0 * R0, m)
            if g.is_zero() or g.is_constant():
                continue
            if _two_squares(g, m):
                notes.append(f"leg {leg.name} ({leg.joint.name} = 0): {_short(g, 80)} = 0 "
                             "is a sum of two squares, a curve of the workspace, left out")
                continue
            for f, _ in alg.canon(g).factor()[1]:
                if alg.uses(f, alg.canon_names[:m.dof]) and not any(
                        ratio(f, h) is not None for h in out):
                    out.append(f)
        return tuple(out), notes


def _two_squares(g, m) -> bool:
    """Is ``g = k ((x - p)^2 + (y - q)^2)`` exactly, with ``p, q`` free of x, y?"""
    from .derive import trig
    R = g.context()
    ix, iy = R.variable_to_index("x"), R.variable_to_index("y")
    if any(mon[ix] + mon[iy] > 2 for mon in g.monoms()):
        return False
    quad = R.from_dict({mon: cf for mon, cf in g.terms() if mon[ix] + mon[iy] == 2})
    x, y = R.gen(ix), R.gen(iy)
    if quad.is_zero() or quad != quad.leading_coefficient() * (x * x + y * y):
        return False
    k = quad.leading_coefficient()
    lx = R.from_dict({tuple(0 if i == ix else e for i, e in enumerate(mon)): cf
                      for mon, cf in g.terms() if mon[ix] == 1})
    ly = R.from_dict({tuple(0 if i == iy else e for i, e in enumerate(mon)): cf
                      for mon, cf in g.terms() if mon[iy] == 1})
    if any(mon[ix] or mon[iy] for p in (lx, ly) for mon in p.monoms()):
        return False
    rest = g - quad - lx * x - ly * y
    # g = k (x + lx/2k)^2 + k (y + ly/2k)^2 + rest - (lx^2 + ly^2)/4k
    return trig(rest * 4 * k - lx * lx - ly * ly, m).is_zero()


# --- the checks ----------------------------------------------------------------
def _equal(p, q, k_claimed=None):
    """``(verdict, detail, evidence)`` of ``p == k q`` (k non-zero, or k_claimed)."""
    if q.is_zero():
        return False, "the derived polynomial is zero", {}
    k = ratio(p, q)
    if k is not None and (k_claimed is None or k == k_claimed):
        return True, f"claimed = {k} * derived exactly ({len(q)} terms, total degree " \
                     f"{q.total_degree()})", {"constant": str(k)}
    k0 = k_claimed if k_claimed is not None else p.leading_coefficient() / q.leading_coefficient()
    rem = p - q * k0
    ev = {"constant_tried": str(k0), "remainder_terms": len(rem),
          "remainder": _short(rem, 400)}
    if k is not None:
        ev["constant"] = str(k)
        w = _ratio_witness(p, q, k_claimed)
        if w:
            ev["witness"] = w
        return False, f"claimed = {k} * derived, not {k_claimed} * derived", ev
    w = _ratio_witness(p, q, k_claimed)
    if w:
        ev["witness"] = w
    return False, (f"not a constant multiple: claimed - {k0} * derived has {len(rem)} "
                   f"terms, e.g. {_short(rem, 60)}"
                   + ("; rational witness points in the evidence" if w else "")), ev


def _check_poly(c: Claim, der: Derived):
    alg = der.alg
    if c.relation == "set":
        derived, notes = der.serial_image()
        claimed = [alg.fix(p, c.fixed) for p in c.claimed_list]
        derived = [alg.fix(p, c.fixed) for p in derived]
        match = match_both_ways(claimed, derived)
        ev = {"derived": [_short(f, 200) for f in derived], "left_out": notes}
        if match is not None:
            ev["match"] = match
        unmatched = [i + 1 for i, p in enumerate(claimed)
                     if not any(ratio(p, d) is not None for d in derived)]
        missing = [str(d) for d in derived if not any(ratio(p, d) is not None for p in claimed)]
        if unmatched:
            ev["claimed_without_partner"] = unmatched
        if missing:
            ev["derived_without_partner"] = missing
        detail = (f"{len(claimed)} claimed, {len(derived)} derived, one to one up to "
                  f"constants: {match is not None}"
                  + (f"; claimed {unmatched} match no derived one" if unmatched else "")
                  + (f"; {len(missing)} derived with no claimed partner" if missing else "")
                  + ("; " + "; ".join(notes) if notes else ""))
        return match is not None, detail, ev, None, None
    q, what = der.obj(c.kind, c.reduction)
    if q is None:
        return None, what, {}, None, None
    if c.fixed:
        if c.kind == "dkp_discriminant":
            # the discriminant of the substituted polynomial is the substituted
            # discriminant while the leading coefficient does not vanish there
            P, _ = der.obj("dkp", c.reduction)
            red = der.reduction(c.reduction)
            v = der.red_var(red)
            Pf = alg.fix(P, c.fixed)
            i = alg.C.variable_to_index(v)
            if Pf.degrees()[i] != P.degrees()[i]:
                return None, ("the leading coefficient vanishes on the slice: its "
                              "discriminant is not the slice of the discriminant"), {}, None, None
            q = alg.canon(Pf.discriminant(v))
        else:
            q = alg.fix(q, c.fixed)
        what += " on " + ", ".join(f"{k} = {v}" for k, v in c.fixed.items())
    if c.relation == "degree":
        i = alg.C.variable_to_index(c.variable)
        deg = int(q.degrees()[i])
        value = c.data["value"]
        return deg == value, f"degree {deg} in {c.variable} ({what}); claimed {value}", \
            {"degree": deg}, None, q
    if c.relation == "free_of":
        used = [v for v in c.variables if q.degrees()[alg.C.variable_to_index(v)]]
        return not used, (f"{what} involves {', '.join(used)}" if used else
                          f"{what} involves none of {', '.join(c.variables)}"), \
            {"involves": used}, None, q
    if c.relation == "factorisation":
        p = alg.C.constant(1)
        for f, e in c.factors:
            p *= alg.fix(f, c.fixed) ** e
        v, detail, ev = _equal(p, q, c.constant)
        irr = [len(f.factor()[1]) == 1 and f.factor()[1][0][1] == 1 for f, _ in c.factors]
        ev["factors_irreducible"] = irr
        return v, f"product of the {len(c.factors)} factors: {detail}", ev, p, q
    p = alg.fix(c.claimed, c.fixed)
    if c.relation == "equal":
        v, detail, ev = _equal(p, q, c.constant)
        return v, detail, ev, p, q
    if c.relation == "divides":
        if q.is_zero():
            return True, "the derived polynomial is zero", {}, p, q
        quo, rem = divmod(q, p)
        if rem.is_zero():
            return True, (f"derived = claimed * quotient exactly (quotient {len(quo)} terms, "
                          f"total degree {quo.total_degree()})"), \
                {"quotient": _short(quo, 400)}, p, q
        return False, (f"derived / claimed leaves a remainder of {len(rem)} terms, e.g. "
                       f"{_short(rem, 60)}"), {"remainder": _short(rem, 400),
                                               "remainder_terms": len(rem)}, p, q
    # same_zero_set
    sp, sq = _squarefree(p), _squarefree(q)
    k = ratio(sp, sq)
    if k is not None:
        return True, (f"same squarefree part up to {k} ({len(sq)} terms, total degree "
                      f"{sq.total_degree()})"), {"constant": str(k)}, p, q
    ev = {}
    for name, a, b in (("claimed", sp, sq), ("derived", sq, sp)):
        for f, _ in a.factor()[1]:
            if not divmod(b, f)[1].is_zero():
                ev["factor"] = {"of": name, "factor": _short(f, 400)}
                ev["_factor"] = f
                w = _zero_witness(f, b)
                if w:
                    ev["witness"] = w
                break
        if ev:
            break
    f = ev.get("factor", {})
    if "witness" not in ev:
        # different complex zero sets need not differ over the reals (x^2 + y^2
        # and x^2 + 2 y^2 both vanish at the origin only): without a real
        # witness nothing is proved
        return None, (f"the squarefree parts differ (a factor of the {f.get('of')} "
                      f"polynomial, {_short(f.get('factor', ''), 60)}, does not divide the "
                      "other), so the complex zero sets differ; no real point of one zero "
                      "set off the other was found: the real zero sets are not "
                      "compared"), ev, p, q
    return False, (f"the squarefree parts differ: a factor of the {f.get('of')} polynomial, "
                   f"{_short(f.get('factor', ''), 60)}, does not divide the other"
                   + "; a rational line where it has a real zero and the other does not "
                   "is in the evidence"), ev, p, q


def _bound(der: Derived):
    """``(bound, detail, reasons)``: at most ``bound`` real DKP solutions at every
    joint point where the real solutions are finitely many (``bound`` None:
    no reduction meets the conditions below; ``reasons`` says why).

    What is proved, and where (the elimination of certify.derive: the linear
    equations ``a_i x + b_i y = e_i`` solved by Cramer, ``D = a1 b2 - a2 b1``,
    ``G = D^2 rest(Nx/D, Ny/D)`` for the remaining equation ``rest``).
    A reduction counts only when ``rest``'s quadratic part is ``k (x^2 + y^2)``
    with a rational ``k != 0`` (``definite``) and, 3 DOF, ``D`` involves no
    joint (so ``D(., q)`` is not identically zero at any joint point ``q``).
    At a joint point ``q``:

    * if the full ``G(., q)`` (before the joint-only content is divided out)
      is identically zero, every phi (every y) with ``D != 0`` gives a real
      solution ``(Nx/D, Ny/D)``: infinitely many, outside the statement; a
      2-DOF ``D(q) = 0`` with ``G = k (b y + e)^2 = 0`` identically leaves
      ``rest = 0``: a circle (infinitely many), one point or none;
    * else every real solution has its reduced value among the real roots of
      ``G(., q)``. At a root with ``D != 0`` there is exactly one solution; at
      a root phi0 with ``D(phi0) = 0``, ``G(phi0) = k (Nx^2 + Ny^2) = 0`` forces
      ``Nx = Ny = 0`` and then ``G'(phi0) = 0`` too (every term of
      ``G = k (Nx^2 + Ny^2) + D L + D^2 c`` vanishes to second order): a root
      of multiplicity >= 2 carrying at most 2 solutions (a line meets the
      circle ``rest = 0`` twice; a rank-0 linear system there gives a circle,
      infinitely many, or at most one point). So the finite count is at most
      the number of real roots with multiplicity: the degree ``n`` of the
      reduced polynomial in t = tan(phi/2) (or in x, y), the joint-only
      content not vanishing (where it vanishes the full ``G`` is zero:
      the first case).
    * 3 DOF, phi = pi (t = infinity): when ``G(pi)`` is not the zero
      polynomial, a root at pi lowers the degree in t by its multiplicity:
      still ``n`` in all. When ``G(pi) = 0`` for every joint point
      (``extra``), phi = pi adds its solutions: 1 where ``D(pi) != 0``, at
      most 2 where ``D(pi) = 0`` (the line of the rank-1 system).

    Not proved here: that no joint point has infinitely many solutions (an
    architecture or joint point with a curve of solutions, such as the
    five-bar's coincident distal joints B1 = B2). That needs the common real
    zeros of the coefficients of ``G``, an elimination this module does not
    do: an unqualified "at most N at every joint point" is never TRUE from
    the degree (module ``_check_count``). The smallest bound over the
    qualifying reductions is kept.
    """
    from .derive import uses
    m = der.m
    jv = [n for v in m.joints for n in ((cos_name(v.name), sin_name(v.name))
                                         if v.is_angle else (v.name,))]
    out, reasons = [], []
    for red in der.d.reductions:
        if not red.definite:
            reasons.append(f"reduction in {red.var}: the remaining equation's quadratic part "
                           "is not k (x^2 + y^2): solutions where D = 0 are not bounded")
            continue
        if m.dof == 3 and uses(red.D, jv):
            reasons.append(f"reduction in {red.var}: D involves the joints (D may vanish "
                           "for every phi at some joint point)")
            continue
        n, extra = red.degree, 0
        if red.var == "phi":
            R = red.G.context()
            pi = [R.constant(-1) if nm == "cos_phi" else R.constant(0) if nm == "sin_phi"
                  else R.gen(i) for i, nm in enumerate(R.names())]
            if red.G.compose(*pi, ctx=R).is_zero():
                Dpi = red.D.compose(*pi, ctx=R)
                extra = 2 if Dpi.is_zero() else 1
        out.append((n + extra, red.var, n, extra))
    if not out:
        return None, "no reduction meets the conditions of the bound", reasons
    b, var, n, extra = min(out)
    what = (f"degree {n} in t = tan(phi/2)" if var == "phi" else f"degree {n} in {var}") \
        + (f" plus at most {extra} at phi = pi (a root of every joint point)" if extra else "")
    return b, what, reasons


def _content_nonzero(der: Derived, point: dict):
    """Is the joint-only content divided out of every reduced polynomial non-zero at
    ``point`` (ring values)? True, False, or None (not decided).

    Where that content vanishes the full ``G(., q)`` is identically zero and the
    roots of the reduced polynomial are not all the solutions (every phi, or
    every y, with D != 0 is one): a count there is no count of the DKP.
    """
    from .derive import linear_in, substitute_xy, t_context, tan_half, trig
    m = der.m
    R = m.ring
    xs = (R.variable_to_index("x"), R.variable_to_index("y"))
    for red in der.d.reductions:
        if m.dof == 3:
            tctx = t_context(m)
            full = tan_half(red.G, m, tctx)
            t = tctx.gen(tctx.variable_to_index("t"))
            red_p = tctx.constant(0)
            for i, c in enumerate(red.coeffs):
                red_p += c * t ** i
        else:
            quad = [e for e in m.polynomials if not linear_in(e, xs)]
            if not quad:
                return None
            full = trig(substitute_xy(quad[0], xs, red.num, red.D), m)
            red_p = red.G
        if red_p.is_zero():
            return None
        content, rem = divmod(full, red_p)
        if not rem.is_zero():
            return None
        names = content.context().names()
        degs = content.degrees()
        if any(degs[i] and n not in point for i, n in enumerate(names)):
            return None                     # the content is not a joint polynomial
        if content(*[point.get(n, flint.fmpq(0)) for n in names]) == 0:
            return False
    return True


def _solutions(der: Derived, point: dict):
    from .generic_exact import exact_mechanism
    return exact_mechanism(der.m).solutions(point)


def _count_text(c: Claim) -> str:
    return ", ".join(f"{k} = {v}" for k, v in c.point_text.items())


def _check_count(c: Claim, der: Derived, maps=None):
    if c.kind == "w_aspects":
        return _check_w_aspects(c, der, maps)
    if c.kind == "uniqueness_domains":
        return _check_domains(c, der, maps)
    if c.kind == "region_measure":
        return _check_measure(c, der, maps)
    value = c.data["value"]
    if c.kind == "working_modes":
        n = len(der.d.modes)
        return n == value, (f"{n} working modes (products of the legs' IK branches, "
                            f"signs of dF_i/dq_i); claimed {value}"), {"working_modes": n}
    if c.kind == "dkp_count":
        sols = _solutions(der, c.point)
        if sols is None:
            return None, (f"the DKP solutions at {_count_text(c)} are not certified (a "
                          "multiple root, D = 0 at a root, or a solution on the pose "
                          "domain's boundary)"), {}
        n = len(sols)
        pos = sum(s.det_a > 0 for s in sols)
        ev = {"solutions": n, "det_a_positive": pos, "det_a_negative": n - pos,
              "poses": [[str(b) for b in s.pose] for s in sols]}
        complete = _content_nonzero(der, c.point)
        if complete is not True:
            # the certified solutions are solutions, but maybe not all of them
            more = n > value or any(key in c.data and (pos if key == "det_a_positive"
                                                       else n - pos) > c.data[key]
                                    for key in ("det_a_positive", "det_a_negative"))
            return (False if more else None), (
                f"{n} real DKP solutions certified at {_count_text(c)}, but the reduced "
                "polynomial's joint-only content "
                + ("vanishes there (the full one is zero: more solutions)" if complete
                   is False else "is not decided there")
                + f"; claimed {value}"), ev
        ok = n == value
        parts = [f"{n} real DKP solutions certified at {_count_text(c)} ({pos} with det A "
                 f"> 0, {n - pos} with det A < 0); claimed {value}"]
        for key, have in (("det_a_positive", pos), ("det_a_negative", n - pos)):
            if key in c.data:
                ok = ok and have == c.data[key]
                parts.append(f"claimed {key} = {c.data[key]}")
        return ok, "; ".join(parts), ev
    if c.kind == "max_assembly_modes":
        # Soundness (see _bound): the degree bound b is proved at every joint
        # point with finitely many real solutions. Joint points with infinitely
        # many (a curve of solutions: degenerate architectures, or the five-bar
        # at B1 = B2) are not excluded here, so a claim about every joint point
        # ("scope = every", the default) is never TRUE from the bound: it is
        # UNDECIDED with what was proved, or FALSE on a point with more
        # certified solutions. "scope = finite" (the literature's assembly
        # modes: isolated solutions) is TRUE from the bound.
        scope = c.data.get("scope", "every")
        b, what, reasons = _bound(der)
        ev = {"bound": b, "bound_from": what, "scope": scope}
        if reasons:
            ev["reductions_left_out"] = reasons
        n = None
        if c.point:
            sols = _solutions(der, c.point)
            n = None if sols is None else len(sols)
            ev["solutions_at_point"] = n
            if n is not None:
                ev["solutions_complete"] = _content_nonzero(der, c.point) is True
        at = f"; {n} certified at {_count_text(c)}" if n is not None else (
            f"; the solutions at {_count_text(c)} are not certified" if c.point else "")
        proved = (f"at most {b} real DKP solutions at every joint point where they are "
                  f"finitely many ({what})" if b is not None else
                  f"no bound proved ({what})")
        head = proved + at + "; claimed "
        unproved = ("; joint points with infinitely many solutions (a curve) are not "
                    "excluded: not proved for every joint point")
        if c.relation == "at_most":
            if n is not None and n > value:
                return False, head + f"at most {value}, exceeded at the point", ev
            if b is not None and b <= value:
                if scope == "finite":
                    return True, head + f"at most {value} where finitely many", ev
                return None, head + f"at most {value} at every joint point" + unproved, ev
            return None, head + (f"at most {value}: the proved bound is larger and no "
                                 "point with more is given"), ev
        # relation equal: the maximum over the joint points is value
        if n is not None and n > value:
            return False, head + f"a maximum of {value}, exceeded at the point", ev
        if b is not None and b < value:
            # at most b where finite, infinitely many elsewhere: never exactly value
            return False, head + f"a maximum of {value}: no joint point has {value}", ev
        if b == value and n == value and ev.get("solutions_complete"):
            if scope == "finite":
                return True, head + f"a maximum of {value} where finitely many (bound " \
                                    "reached)", ev
            return None, head + f"a maximum of {value} at every joint point" + unproved, ev
        return None, head + f"a maximum of {value}: not both reached and bounded", ev
    if c.kind == "cusps":
        from .triple import find_cusps
        out = find_cusps(der.m, c.data.get("slice"))
        n = len(out["cusps"])
        exc = out["excluded_elsewhere"]
        where = c.data.get("slice") or "the joint space"
        ev = {"cusps": n, "excluded_elsewhere": exc, "undecided": len(out["undecided"]),
              "notes": out.get("notes", []), "seconds": out.get("seconds")}
        detail = (f"{n} certified cusp points in {where}, other cusps "
                  f"{'excluded elsewhere (proved)' if exc else 'NOT excluded everywhere'}"
                  f"; claimed {value}")
        if exc:
            return n == value, detail, ev
        if n > value:
            return False, detail, ev
        return None, detail, ev
    raise AssertionError(c.kind)


# --- claims on maps ---------------------------------------------------------------
class MapSource:
    """The maps of one :func:`verify_claims` run: built by the caller's
    ``mapper`` (module notes, "Claims on maps"), each certified here once
    (:func:`certify.maps.certify_map`, with the proofs of its periodic ends on
    widened boxes kept for :func:`certify.bounds.w_aspect_bound`)."""

    def __init__(self, mapper=None):
        self.mapper = mapper
        self._done = {}

    def get(self, space, slice_text, depth, mode=0, levels=0, estimate=()):
        """``(map, certificate, widened signs, estimates)`` of one map."""
        from .maps import certify_map, prover_for
        m, est = self.mapper(space, slice_text, depth, mode=mode, levels=levels,
                             estimate=tuple(estimate))
        key = id(m)
        if key not in self._done:
            prover = prover_for(m)
            cert = certify_map(m, prover=prover)
            seam = getattr(prover, "seam", None)
            self._done[key] = (m, cert, cert.signs if seam is None else seam[1])
        _, cert, wide = self._done[key]
        return m, cert, wide, dict(est or {})


def _where(c: Claim) -> str:
    mp = c.map
    at = (f"{mp['space']} slice {mp['slice']}" if mp["slice"] else
          f"whole {mp['space']} ({mp['ndim']}D)")
    return (f"{at}, depth {mp['depth']}"
            + (f" refined {mp['levels']} level(s)" if mp["levels"] else ""))


def _no_mapper(c: Claim):
    return None, (f"needs a map of the {_where(c)}, and no map builder was given "
                  "(udom verify passes one; verify_claims(..., mapper=...)): not "
                  "checked"), {"map": None}


def _mode_text(d, k) -> str:
    return str(list(d.mode_names[k]))


def _map_modes(c: Claim, d) -> tuple:
    """``(modes to map, note)``: one map stands for every mode of the claim
    when the derivation proved the workspace labels the same in every working
    mode (:attr:`certify.derive.Derivation.mode_independent`)."""
    if d.mode_independent and len(c.modes) > 1:
        return (0,), (f"one map for the {len(c.modes)} working modes: the workspace labels "
                      "are the same in every working mode (derivation)")
    if d.mode_independent:
        return (0,), ""
    return c.modes, ""


def _verdict_bound(c: Claim, lows: list):
    """TRUE / FALSE / None of a claim on a count with proved lower bounds only."""
    value = c.data["value"]
    if c.relation == "at_least":
        return True if min(lows) >= value else None
    return False if max(lows) > value else None


def _check_w_aspects(c: Claim, der: Derived, maps: MapSource):
    from .bounds import w_aspect_bound
    from .leaves import CONTRADICTED
    if maps is None or maps.mapper is None:
        return _no_mapper(c)
    d = der.d
    value = c.data["value"]
    todo, note = _map_modes(c, d)
    rows = []
    for k in todo:
        mp = c.map
        m, cert, wide, est = maps.get("workspace", mp["slice"], mp["depth"], k, mp["levels"],
                                      ("w_aspects",))
        b = w_aspect_bound(m, cert, wide)
        rows.append({"mode": "every mode" if note else list(d.mode_names[k]),
                     "leaves": int(m.n_leaves),
                     "contradicted_leaves": int((cert.status == CONTRADICTED).sum()),
                     **b.as_dict(), "fast_map_not_proved": est})
    lows = [r["proved_at_least"] for r in rows]
    verdict = _verdict_bound(c, lows)
    fast = [r["fast_map_not_proved"].get("w_aspects") for r in rows]
    if len(rows) == 1:
        which = ("in every working mode" if note else
                 f"in working mode {rows[0]['mode']}" if len(d.modes) > 1 else "")
        proved = f"at least {lows[0]} W-aspects proved {which}".rstrip()
        seen = f"the fast map counts {fast[0]} (not proved)"
    else:
        proved = "W-aspects proved per working mode: " + ", ".join(
            f"{r['mode']} at least {r['proved_at_least']}" for r in rows)
        seen = "the fast maps count " + ", ".join(str(f) for f in fast) + " (not proved)"
    how = ("certified leaves of each sign of det A, in pieces proved apart"
           if all(r["method"] == "pieces proved apart" for r in rows) else
           "certified leaves of each sign of det A")
    rel = "at least" if c.relation == "at_least" else "exactly"
    detail = (f"{_where(c)}: {proved} ({how}); {seen}; claimed {rel} {value}"
              + ("" if verdict is not None or c.relation == "at_least" else
                 "; no upper bound is proved (a small aspect can hide in an undecided "
                 "leaf, and pieces not proved apart may still be apart)"))
    ev = {"map": dict(c.map), "per_mode": rows, "proved_at_least": min(lows)}
    if note:
        ev["modes_note"] = note
    return verdict, detail, ev


def _solution_mode(d, s) -> tuple:
    """The working mode of an exact DKP solution (its name, as the maps give it)."""
    two = [i for i, leg in enumerate(d.legs) if len(leg.branches) == 2]
    return tuple(int(s.legs[j]) * d.legs[i].mode_sign for j, i in enumerate(two))


def _check_domains(c: Claim, der: Derived, maps: MapSource):
    d = der.d
    value = c.data["value"]
    best = {k: 0 for k in c.modes}
    where = {k: None for k in c.modes}
    pts = []
    for ring, text in c.points:
        sols = _solutions(der, ring)
        t = ", ".join(f"{k} = {v}" for k, v in text.items())
        if sols is None:
            pts.append({"point": text, "certified": False})
            continue
        per = {}
        for s in sols:
            name = _solution_mode(d, s)
            per[name] = per.get(name, 0) + 1
        pts.append({"point": text, "certified": True, "solutions": len(sols),
                    "per_mode": {str(list(k)): n for k, n in per.items()}})
        for name, n in per.items():
            k = d.mode_names.index(name)
            if k in best and n > best[k]:
                best[k], where[k] = n, t
    lows = [best[k] for k in c.modes]
    verdict = _verdict_bound(c, lows)
    ev = {"proved_at_least": {_mode_text(d, k): best[k] for k in c.modes},
          "points": pts}
    if len(c.modes) == 1:
        k = c.modes[0]
        mode = f" in working mode {_mode_text(d, k)}" if len(d.modes) > 1 else ""
        proved = (f"at least {best[k]} uniqueness domains{mode} proved ("
                  + (f"{best[k]} certified DKP solutions of that mode at {where[k]}"
                     if where[k] else "no joint point with certified solutions given") + ")")
    else:
        proved = ("uniqueness domains proved per working mode (certified DKP solutions of "
                  "the mode at one joint point): " + ", ".join(
                      f"{_mode_text(d, k)} at least {best[k]}" for k in c.modes))
    bad = [p for p in pts if not p["certified"]]
    if bad:
        proved += f"; {len(bad)} point(s) without certified solutions"
    seen = ""
    if c.map["asked"] or c.map["slice"] is not None:
        if maps is None or maps.mapper is None:
            ev["fast_map_not_proved"] = None
            seen = "; the fast map's count not computed (no map builder given)"
        else:
            todo, note = _map_modes(c, d)
            counts = {}
            for k in todo:
                mp = c.map
                _, _, _, est = maps.get("workspace", mp["slice"], mp["depth"], k,
                                        mp["levels"], ("uniqueness_domains",))
                counts[_mode_text(d, k) if not note else "every mode"] = \
                    est.get("uniqueness_domains")
            ev["fast_map_not_proved"] = counts
            ev["map"] = dict(c.map)
            if note:
                ev["modes_note"] = note
            seen = (f"; the fast map of the {_where(c)} counts "
                    + ", ".join(f"{v} ({k})" for k, v in counts.items()) + " (not proved)")
    rel = "at least" if c.relation == "at_least" else "exactly"
    detail = (proved + seen + f"; claimed {rel} {value}"
              + ("" if verdict is not None or c.relation == "at_least" else
                 "; no upper bound is proved"))
    return verdict, detail, ev


def _check_measure(c: Claim, der: Derived, maps: MapSource):
    from .bounds import measure_enclosure
    from .leaves import CONTRADICTED
    if maps is None or maps.mapper is None:
        return _no_mapper(c)
    mp = c.map
    m, cert, _, _ = maps.get(mp["space"], mp["slice"], mp["depth"], c.modes[0], mp["levels"])
    enc = measure_enclosure(m, cert, c.label)
    v, t = c.number
    lo, hi = v - t, v + t
    a, b = flint.arb(enc.lower), flint.arb(enc.upper)
    if a >= lo and b <= hi:
        verdict = True
    elif b < lo or a > hi:
        verdict = False
    else:
        verdict = None
    label = ", ".join(f"{k} = {str(x).lower() if isinstance(x, bool) else x}"
                      for k, x in c.label.items())
    mode = (f" (working mode {_mode_text(der.d, c.modes[0])})"
            if mp["space"] == "workspace" and not der.d.mode_independent else "")
    detail = (f"the points labelled {label}, {_where(c)}{mode}: measure in "
              f"[{enc.lower:.6g}, {enc.upper:.6g}] proved (domain {enc.domain:.6g}, "
              f"{enc.domain - enc.proved_in - enc.proved_out:.4g} not decided); the fast "
              f"map's leaves of the label: {enc.fast:.6g} (not proved); claimed "
              f"{_num(v)} +- {_num(t)}, [{_num(lo)}, {_num(hi)}]")
    ev = {"map": dict(mp), "label": dict(c.label), "enclosure": enc.as_dict(),
          "claimed": [_num(lo), _num(hi)], "leaves": int(m.n_leaves),
          "contradicted_leaves": int((cert.status == CONTRADICTED).sum())}
    return verdict, detail, ev


def _num(x) -> str:
    """A short decimal of an arb ball (its midpoint)."""
    return f"{float(x.mid()):.6g}"


def check(c: Claim, der: Derived, maps: MapSource | None = None) -> ClaimResult:
    """The verdict on one validated claim (``maps``: the maps of the claims on
    maps, :class:`MapSource`)."""
    t0 = time.perf_counter()
    p = q = None
    if not c.applicable:
        stated = ", ".join(f"{k} = {v}" for k, v in c.stated_for.items())
        have = ", ".join(f"{k} = {der.m.param_values[k]}" for k in c.stated_for)
        return ClaimResult(c.id, c.kind, c.relation, c.source, None, "not applicable",
                           f"stated for {stated}; the mechanism has {have}", {}, c.note)
    if c.kind in POLY_KINDS:
        verdict, detail, ev, p, q = _check_poly(c, der)
    else:
        verdict, detail, ev = _check_count(c, der, maps)
    note = c.note
    factor = ev.pop("_factor", None)
    rn = der.m.rational_note()
    if rn:
        ev["rational_parameters"] = rn
    return ClaimResult(c.id, c.kind, c.relation, c.source, verdict, _status(verdict),
                       detail, ev, note, time.perf_counter() - t0, claimed=p, derived=q,
                       factor=factor)


def _mechanism(mechanism) -> Mechanism:
    if isinstance(mechanism, Mechanism):
        return mechanism
    return load(mechanism)


def verify_claims(mechanism, path, *, select=None, overrides=None, mapper=None) -> list:
    """Check every claim of a claims file against a mechanism (module notes).

    Parameters
    ----------
    mechanism : str or Mechanism
        A built-in name (``rpr2prr``, ``3rpr``, ``fivebar``), a mechanism TOML
        file (what ``--mechanism`` accepts, :func:`certify.mechanism.load`) or
        a :class:`Mechanism` (e.g. with other parameters).
    path : str or Path
        The claims file, or the name of a shipped one (``certify/claim_files/``).
    select : iterable of str, optional
        Run only the claims with these ids or kinds (the file is still
        validated whole).
    overrides : dict, optional
        ``{claim id: {field: value}}`` replacing fields of the file.
    mapper : callable, optional
        Builds the maps of the claims on maps (module notes, "Claims on
        maps"): ``mapper(space, slice_text, depth, mode=k, levels=n,
        estimate=names) -> (map, estimates)``. Without one such a claim is
        UNDECIDED (certify never builds a map: the maps are octree's;
        ``udom verify`` passes :func:`octree.claims.claim_mapper`).

    Returns
    -------
    list of ClaimResult
        In the file's order. Exit status of ``udom verify``: 0 when every
        verdict is true, 1 when one is false, 2 for a malformed file
        (:class:`InputError`).
    """
    m = _mechanism(mechanism)
    claims, alg = load_claims(m, path, overrides)
    der = Derived(m, alg)
    sel = None if select is None else set(select)
    if sel is not None:
        unknown = sel - {c.id for c in claims} - {c.kind for c in claims}
        if unknown:
            raise InputError(f"no claim or kind {', '.join(sorted(unknown))} in the claims "
                             "file")
    maps = MapSource(mapper)
    return [check(c, der, maps) for c in claims
            if sel is None or c.id in sel or c.kind in sel]

"""Compiled kernels for polynomial banks: straight-line interval code, cached on disk.

:func:`compile_bank` turns a :class:`certify.algebra.PolyBank` (the value and
gradient rows the box tests evaluate, full or sliced:
:func:`certify.algebra.kernel_polynomials`, :func:`certify.algebra.slice_bank`)
into a Numba kernel that encloses every polynomial of the bank over a block of
boxes. The interpreter (:func:`certify.intervals.power_table` and
:func:`certify.intervals.poly_enclose_table`, a loop over a monomial list with
a branch per operation) stays the reference; ``tests/test_codegen.py``
compares the two. The idea is that of IGen (Rivera,
Franchetti and Pueschel, CGO 2021): interval code generated per expression,
straight-line, is several times faster than an interval library.

What is generated
-----------------
One module per bank, written as a real ``.py`` file into a cache folder and
imported from there (so Numba's on-disk cache keeps its machine code):

* ``enclose(L, H, OL, OH)``: structure-of-arrays boxes, ``L[j, i]``,
  ``H[j, i]`` the bounds of variable ``j`` on box ``i``; ``OL[k, i]``,
  ``OH[k, i]`` the enclosure of polynomial ``k``. One loop over the boxes,
  no branch in its body (the sign cases of an interval product are ``min`` /
  ``max`` of its four end products, compiled to selects), no call, no
  allocation;
* ``enclose_box(vl, vh, ol, oh)``: the same body for one box (compiled on
  first use), for other kernels to call;
* ``_reference``: the interpreter on one box, for the boxes outside the
  fast path's preconditions (below).

``compile_bank(bank, rows=(0, 4))`` compiles some polynomials only
(:func:`sub_bank`: the value rows a box test tries before the gradients).

Evaluation order
----------------
Per polynomial the generator chooses among the power form (each monomial a
product of tight power enclosures: what the interpreter computes) and the
sparse multivariate Horner schemes in every order of the variables and every
depth (Horner in the first ``d`` variables of the order, the power form for
the coefficients left): ``p = v^e0 (q0 + v^(e1-e0) (q1 + ...))``, each gap
``v^g`` a tight power. Horner is tighter on boxes away from 0 (``x (x a) =
a x^2`` there, and the dependency between the terms of one variable is
removed) and looser on a box that straddles 0 (``x x`` is not ``x^2``). The
choice is measured, not guessed: every candidate is evaluated in plain float
intervals on :data:`SAMPLES` random boxes of the domain at widths from a half
to ``2^-12`` of it, scored by its mean log width relative to the power form,
and the tightest is kept unless a candidate within :data:`TIE` (1 %) of it
costs less (:func:`choose_form`). A candidate that is wider than the power
form by more than :data:`MAX_RATIO` on any sample box is not admitted, so the
compiled enclosure stays close to the interpreter's everywhere (the tests
check a stated factor on fresh boxes). Common subexpressions (powers,
monomials) are computed once per box within one loop of the block kernel
(consecutive polynomials share a loop while it stays short enough for LLVM to
vectorise it: :data:`LOOP_ARRAYS`, :data:`LOOP_LINES`) and across the whole
bank in the one-box kernel.

Rigour
------
Constants are the bank's own enclosures ``[clo, chi]`` of the exact
coefficients, written with ``float.hex`` (exact round trip); a coefficient
whose enclosure is a single float is used as that exact float. Every operation
is computed in round-to-nearest and its lower end moved down and its upper end
up by the primitive of :mod:`certify.intervals`: ``x - (phi |x| + eta)``
(Rump et al., BIT 49, 2009), strictly beyond the rounded value. It is
emitted as three Numba intrinsics (:func:`_rdn`, :func:`_rup`, :func:`_rdnp`)
that write those instructions (``fabs``, ``fmul``, ``fadd``, ``fsub``, no
fast-math flag) inline: one typed call per rounded end instead of four
operations roughly halves Numba's compile time; the tests check them against
:func:`certify.intervals.round_down` / ``round_up`` bit for bit. Taking one
rounding after the ``min`` of the four end products is sound: round-to-nearest
is monotone, so the ``min`` of the rounded products is the rounded exact
``min``. Quantities that are nonnegative by construction (even powers,
products and sums of such) get their lower end clamped at 0, as the
interpreter's powers do. Fastmath is off (:mod:`certify.jit`): no FMA
contraction, no reassociation.

The primitive's infinity branch (``_dn(+inf)``) is not in the generated code.
Instead the fast path is used only on boxes whose ends are ordered and at most
:attr:`CompiledBank.safe_magnitude` ``= M`` in magnitude: with ``M' = max(1,
M)``, every intermediate of either evaluation order (a Horner partial or a
monomial is a sub-polynomial of ``p``) is then at most ``C M'^D`` with ``C``
the largest sum of coefficient magnitudes and ``D`` the largest total degree,
and ``M`` is chosen so that ``2 C M'^D < 2^1021``: no overflow, hence no
infinity and no NaN anywhere in the fast path. Every other box (a NaN or
infinite end, a reversed box, huge ends) is enclosed by the interpreter
itself, which handles them (IEEE 1788 semantics of :mod:`certify.intervals`).

Cache
-----
The module is named by a SHA-256 of the bank (names, exponents, coefficient
enclosures, offsets), the sampling domain, the mode, the generator's own
source, the rounding constants and the Numba and Python versions; it is
written to a temporary file and renamed (atomic on POSIX). The folder is
``$UDOM_KERNEL_DIR``, else ``$UDOM_CACHE_DIR/kernels``, else the user cache
folder of ``platformdirs`` (``~/.cache/udom/kernels`` on Linux). A second
:func:`compile_bank` of the same bank, in any process, imports the file
without generating anything, and Numba loads the machine code from its own
cache (:mod:`certify.jit` names that folder by a hash of every kernel source,
so a changed interpreter recompiles the fallback).

``rigorous=False`` generates the same code without any rounding: plain float
intervals, the roofline reference of the benchmarks, never a proof (its
:class:`CompiledBank` says ``rigorous=False``).

Kernels with the coefficients at run time
-----------------------------------------
The box tests do not use the baked kernels: a baked kernel is one module per
bank (4-8 s of compilation for each geometry and slice value), and a Numba
function taking a kernel as an argument is compiled again for each kernel
and not cached across processes. :func:`compile_runtime` (one box per call),
:func:`compile_block` (a block of boxes per call, what the box tests of
:mod:`certify.boxes` call; the same statements, so the same floats) and
:func:`compile_rows` (one polynomial per call, the fibre test's) generate the
same straight-line code with each
coefficient's enclosure read from an array ``cf = [clo, chi, M]`` passed at
run time: the emitter's branches on a constant's sign are taken on the sign
class of the enclosure (:func:`sign_class`: a single float >= 0 or < 0,
``lo >= 0``, ``hi <= 0``, either sign), which is part of the kernel's key
with the exponents, so one kernel serves every bank of one pattern and
classes (every geometry of a mechanism, every value of a slice) and the
safe magnitude ``M`` is the bank's own; a row kernel assumes either sign of
every coefficient and serves every bank of its pattern (:func:`kernel_class`). Each is exported as a cached
``numba.cfunc``, whose Numba type is a first-class function type: the box
tests (:func:`certify.boxes.box_kernels`, :func:`certify.fibre.bank_args`)
take it as an argument and are compiled once for all kernels. A one-box or
row kernel returns 1, having written nothing, for a box outside its fast
path, and a block kernel gives such a box ``(-inf, inf)``; the caller then
decides nothing on that box (a fallback to the interpreter inside the kernel
cost 80 ns on every call, taken or not).

Examples
--------
>>> import flint
>>> from certify.algebra import PolyBank
>>> R = flint.fmpq_mpoly_ctx.get(("x",), "lex")
>>> (x,) = R.gens()
>>> cb = compile_bank(PolyBank.from_flint([x**2 - 2, 2*x], ("x",)))
>>> lo, hi = cb.enclose(np.array([[1.0], [-1.0]]), np.array([[2.0], [1.0]]))
>>> bool(lo[0, 0] <= -1.0 and 2.0 <= hi[0, 0])     # x^2 - 2 on [1, 2]
True
>>> bool(lo[1, 1] <= -2.0 and 2.0 <= hi[1, 1])     # 2 x on [-1, 1]
True
"""
from __future__ import annotations

import hashlib
import importlib.util
import itertools
import math
import os
import sys
import threading
import time
from dataclasses import dataclass, field

import numba
import numpy as np
from llvmlite import ir as llvmir
from numba import types
from numba.extending import intrinsic

from . import intervals as ia
from .files import replaced
from .jit import JIT_OPTIONS

#: bump when the generated code changes meaning (the source hash changes anyway)
GENERATOR_VERSION = 1
#: random boxes on which the evaluation orders are compared
SAMPLES = 1536
#: a cheaper candidate is preferred when its mean log2 width is within this
TIE = math.log2(1.01)
#: no candidate may be wider than the power form by more than this on a sample box
MAX_RATIO = 2.0
#: arrays (inputs and outputs) one loop of the block kernel may touch (see generate_source)
LOOP_ARRAYS = 12
#: statements (counted without sharing) one loop of the block kernel may hold
LOOP_LINES = 480
#: the sampling's seed (the choice, hence the generated source, is deterministic)
SEED = 20261213

PHI = ia.PHI
ETA = ia.ETA
_HERE = os.path.abspath(__file__)
_LOCK = threading.Lock()
_MEMORY: dict = {}
# read at import: the key names the generator that runs, not the file after an edit
with open(_HERE, "rb") as _fh:
    _SOURCE = _fh.read()


# --- the rounding primitive as LLVM instructions ----------------------------------------
def _step(builder, x):
    # RN(RN(phi |x|) + eta): certify.intervals._step, the same instructions
    fabs = builder.module.declare_intrinsic("llvm.fabs", [llvmir.DoubleType()])
    m = builder.fmul(builder.call(fabs, [x]), llvmir.Constant(llvmir.DoubleType(), PHI))
    return builder.fadd(m, llvmir.Constant(llvmir.DoubleType(), ETA))


@intrinsic
def _rdn(typingctx, x):
    """``x - (phi |x| + eta)``: :func:`certify.intervals.round_down` for finite ``x``
    (no fast-math flag: no contraction into an FMA)."""
    def codegen(context, builder, signature, args):
        return builder.fsub(args[0], _step(builder, args[0]))
    return types.float64(types.float64), codegen


@intrinsic
def _rup(typingctx, x):
    """``x + (phi |x| + eta)``: :func:`certify.intervals.round_up` for finite ``x``."""
    def codegen(context, builder, signature, args):
        return builder.fadd(args[0], _step(builder, args[0]))
    return types.float64(types.float64), codegen


@intrinsic
def _rdnp(typingctx, x):
    """``max(x - (phi |x| + eta), 0)``: a lower bound of a nonnegative quantity."""
    def codegen(context, builder, signature, args):
        r = builder.fsub(args[0], _step(builder, args[0]))
        zero = llvmir.Constant(llvmir.DoubleType(), 0.0)
        return builder.select(builder.fcmp_ordered(">", r, zero), r, zero)
    return types.float64(types.float64), codegen


# --- expression trees ---------------------------------------------------------------
# Nodes are hashable tuples, so that equal subexpressions are emitted once:
#   ("v", j)            variable j
#   ("p", j, e)         v_j ** e (e >= 2), tight
#   ("c", lo, hi)       a constant enclosure
#   ("m", a, b)         a * b
#   ("s", a, b)         a + b
def _terms(bank, k, runtime=False, kind="runtime"):
    """Polynomial ``k`` of a bank as a list of (exponent tuple, clo, chi, coef).

    ``runtime``: each coefficient is a representative of its class for a
    kernel of ``kind`` (:func:`kernel_class`) and the tuple ends with the
    term's row in the bank, the index of its enclosure in the kernel's
    coefficient array.
    """
    a, b = int(bank.offsets[k]), int(bank.offsets[k + 1])
    if runtime:
        return [(tuple(int(e) for e in bank.exps[i]),
                 *_REPRESENTATIVE[kernel_class(kind, bank.clo[i], bank.chi[i])], 0.0, i)
                for i in range(a, b)]
    return [(tuple(int(e) for e in bank.exps[i]), float(bank.clo[i]), float(bank.chi[i]),
             float(bank.coef[i])) for i in range(a, b)]


def sign_class(lo, hi) -> int:
    """What a runtime-coefficient kernel assumes of a coefficient enclosure [lo, hi]:
    0 a single float >= 0, 1 a single float < 0, 2 lo >= 0, 3 hi <= 0, 4 either
    sign. The emitted products branch on these (the constant's sign known at
    generation), so a kernel serves exactly the banks of its classes."""
    lo, hi = float(lo), float(hi)
    if lo == hi:
        return 0 if lo >= 0.0 else 1
    if lo >= 0.0:
        return 2
    if hi <= 0.0:
        return 3
    return 4


def kernel_class(kind: str, lo, hi) -> int:
    """The class a runtime kernel of ``kind`` assumes of a coefficient [lo, hi].

    One-box and block kernels (``"runtime"``, ``"block"``: the RPR-2PRR's box
    tests, :mod:`certify.boxes`) take :func:`sign_class`. Row kernels
    (``"rows"``: the fibre test of every mechanism, :mod:`certify.fibre`) take
    class 4, either sign, for every coefficient: the kernel depends on the
    exponents alone, so every design of a mechanism with the same terms shares
    it (25 designs of the RPR-2PRR in both spaces: 5 row kernels against 31
    with sign classes, each 10-30 s to compile). The rejected alternative, sign
    classes, saved no measurable time (the derived RPR-2PRR's joint and
    workspace slices at depth 10 took 2.06 s and 1.31 s with them, 2.03 s and
    1.23 s without: a product's four end products cost selects, not branches).
    """
    return 4 if kind == "rows" else sign_class(lo, hi)


# a coefficient of each class, for the emitter's sign decisions (_scale, _nonneg):
# cl == ch, cl >= 0, ch <= 0 decide as they would on any member of the class
_REPRESENTATIVE = {0: (1.0, 1.0), 1: (-1.0, -1.0), 2: (1.0, 2.0), 3: (-2.0, -1.0),
                   4: (-1.0, 1.0)}


def _power(j, e):
    return ("v", j) if e == 1 else ("p", j, e)


def _monomial(exp):
    node = None
    for j, e in enumerate(exp):
        if e:
            node = _power(j, e) if node is None else ("m", node, _power(j, e))
    return node


def _sum(nodes):
    out = None
    for n in nodes:
        out = n if out is None else ("s", out, n)
    return out


def power_form(terms):
    """The natural extension in the monomial basis (the interpreter's order)."""
    nodes = []
    for t in terms:
        exp, lo, hi = t[:3]
        mono = _monomial(exp)
        # a runtime coefficient carries its index: equal classes are not one node
        c = ("c", lo, hi) + tuple(t[4:])
        nodes.append(c if mono is None else ("m", c, mono))
    return _sum(nodes) if nodes else ("c", 0.0, 0.0)


def horner(terms, order, depth):
    """Sparse Horner scheme in ``order[:depth]``, the power form below.

    ``p = v^e0 (q_e0 + v^(e1-e0) (q_e1 + ...))`` for the exponents
    ``e0 < e1 < ...`` of ``v = order[0]`` in ``p``, each ``q`` in the rest of
    the order; the gaps are tight powers.
    """
    if depth == 0 or not order:
        return power_form(terms)
    v = order[0]
    groups: dict = {}
    for t in terms:
        exp = t[0]
        rest = exp[:v] + (0,) + exp[v + 1:]
        groups.setdefault(exp[v], []).append((rest,) + tuple(t[1:]))
    if len(groups) == 1 and 0 in groups:
        return horner(terms, order[1:], depth)        # v absent: next variable
    es = sorted(groups)
    acc = horner(groups[es[-1]], order[1:], depth - 1)
    for k in range(len(es) - 2, -1, -1):
        acc = ("s", horner(groups[es[k]], order[1:], depth - 1),
               ("m", _power(v, es[k + 1] - es[k]), acc))
    if es[0] > 0:
        acc = ("m", _power(v, es[0]), acc)
    return acc


def candidates(terms, nv):
    """Distinct evaluation orders of one polynomial: power form first, then Horner."""
    used = [j for j in range(nv) if any(t[0][j] for t in terms)]
    out = {power_form(terms): "power"}
    for depth in range(1, len(used) + 1):
        for order in itertools.permutations(used, depth):
            node = horner(terms, order, depth)
            out.setdefault(node, "horner(" + ",".join(str(j) for j in order) + ")")
    return list(out.items())


def _nonneg(node, memo):
    """Is the node's value nonnegative by construction (even power, products/sums of such)?"""
    if node in memo:
        return memo[node]
    kind = node[0]
    if kind == "p":
        r = node[2] % 2 == 0
    elif kind == "c":
        r = node[1] >= 0.0
    elif kind in ("m", "s"):
        r = _nonneg(node[1], memo) and _nonneg(node[2], memo)
    else:
        r = False
    memo[node] = r
    return r


def _cost(root, seen):
    """Rough flop count of the nodes of ``root`` not in ``seen`` (products,
    comparisons and the three flops of a rounding)."""
    total = 0
    stack = [root]
    sign: dict = {}
    while stack:
        n = stack.pop()
        if n in seen:
            continue
        seen.add(n)
        kind = n[0]
        if kind == "p":
            total += 8            # one step of the two power chains, a select
        elif kind == "s":
            total += 8
        elif kind == "m":
            a, b = n[1], n[2]
            if a[0] == "c" and a[1] == a[2]:
                total += 8
            elif _nonneg(a, sign) and _nonneg(b, sign):
                total += 8
            elif _nonneg(a, sign) or _nonneg(b, sign) or a[0] == "c":
                total += 12
            else:
                total += 16
        if kind in ("m", "s"):
            stack += [n[1], n[2]]
    return total


# --- choosing the order (plain float intervals, NumPy) --------------------------------
def _np_eval(node, L, H, memo):
    """Plain float-interval value of a node on sample boxes (no rounding: only for
    comparing widths, never for a proof)."""
    if node in memo:
        return memo[node]
    kind = node[0]
    if kind == "v":
        r = L[node[1]], H[node[1]]
    elif kind == "c":
        r = np.full(L.shape[1], node[1]), np.full(L.shape[1], node[2])
    elif kind == "p":
        lo, hi, e = L[node[1]], H[node[1]], node[2]
        a, b = np.abs(lo) ** e, np.abs(hi) ** e
        if e % 2 == 0:
            r = np.where((lo > 0) | (hi < 0), np.minimum(a, b), 0.0), np.maximum(a, b)
        else:
            r = lo ** e, hi ** e
    elif kind == "m":
        al, ah = _np_eval(node[1], L, H, memo)
        bl, bh = _np_eval(node[2], L, H, memo)
        p = (al * bl, al * bh, ah * bl, ah * bh)
        r = np.minimum(np.minimum(p[0], p[1]), np.minimum(p[2], p[3])), \
            np.maximum(np.maximum(p[0], p[1]), np.maximum(p[2], p[3]))
    else:
        al, ah = _np_eval(node[1], L, H, memo)
        bl, bh = _np_eval(node[2], L, H, memo)
        r = al + bl, ah + bh
    memo[node] = r
    return r


def sample_boxes(domain, n=SAMPLES, seed=SEED):
    """(L, H), (nv, n): random boxes in ``domain``, widths 2^-1 .. 2^-12 of it.

    One width exponent per box (the axes of a quadtree box shrink together),
    jittered by up to a factor 2 per axis; a fifth of the boxes are centred
    on 0 along one axis, the case where Horner and the power form differ most.
    """
    rng = np.random.default_rng(seed)
    d = np.asarray(domain, float)
    nv = d.shape[0]
    span = d[:, 1] - d[:, 0]
    scale = 2.0 ** -rng.uniform(1, 12, n)
    w = span[:, None] * scale[None, :] * 2.0 ** -rng.uniform(0, 1, (nv, n))
    lo = d[:, :1] + (span[:, None] - w) * rng.uniform(0, 1, (nv, n))
    centred = rng.uniform(0, 1, n) < 0.2
    axis = rng.integers(0, nv, n)
    for i in np.nonzero(centred)[0]:
        j = axis[i]
        if d[j, 0] < 0 < d[j, 1]:
            lo[j, i] = -w[j, i] * rng.uniform(0.2, 0.8)
    return lo, lo + w


def choose_form(terms, L, H):
    """(node, name, info) of the evaluation order chosen for one polynomial.

    See the module notes: the tightest admitted candidate by mean log2 width
    relative to the power form, a cheaper one within :data:`TIE` preferred.
    """
    nv = L.shape[0]
    cands = candidates(terms, nv)
    memo: dict = {}
    with np.errstate(all="ignore"):
        ref_l, ref_h = _np_eval(cands[0][0], L, H, memo)
        ref = np.maximum(ref_h - ref_l, 1e-300)
        rows = []
        for node, name in cands:
            lo, hi = _np_eval(node, L, H, memo)
            ratio = np.maximum(hi - lo, 1e-300) / ref
            ok = np.all(np.isfinite(ratio)) and float(ratio.max()) <= MAX_RATIO
            rows.append((float(np.mean(np.log2(ratio))), _cost(node, set()), node, name,
                         float(ratio.max()), ok))
    rows = [r for r in rows if r[5]] or rows[:1]
    best = min(r[0] for r in rows)
    near = [r for r in rows if r[0] <= best + TIE]
    score, cost, node, name, worst, _ = min(near, key=lambda r: (r[1], r[0]))
    return node, name, {"mean_log2_ratio": score, "max_ratio": worst, "cost": cost,
                        "power_cost": rows[0][1] if rows[0][3] == "power" else None,
                        "candidates": len(cands)}


def default_domain(names, geom=None):
    """Sampling box of a bank's variables: the paper's ranges for the names of
    :mod:`certify.algebra` (``x, y, c, s, T, rho1, K``), ``[-1, 1]`` otherwise."""
    from .geometry import Geometry
    g = geom or Geometry()
    known = {"x": (-(g.l3 + g.b), g.l3 + g.b), "y": (-g.l2, g.l2), "c": (-1.0, 1.0),
             "s": (-1.0, 1.0), "T": (-1.0, 1.0), "K": (-g.l3, g.l3),
             "rho1": (0.0, math.hypot(g.l3 + g.a + g.b, g.l2 + g.a))}
    return tuple(known.get(n, (-1.0, 1.0)) for n in names)


# --- emission --------------------------------------------------------------------------
def _hex(v: float) -> str:
    return f"float.fromhex({float(v).hex()!r})"


class _Emitter:
    """Straight-line statements for a set of nodes, one temporary per line."""

    def __init__(self, nv, rigorous):
        self.nv = nv
        self.rigorous = rigorous
        self.lines: list = []
        self.names: dict = {}
        self.consts: dict = {}
        self.chain: dict = {}
        self.sign: dict = {}
        self.runtime: set = set()
        self.n = 0

    def _new(self):
        self.n += 1
        return f"t{self.n}"

    def _round(self, expr, step, pos=False):
        # one statement per rounded end: the primitive of certify.intervals as an
        # intrinsic (_rdn / _rup / _rdnp below), so Numba types one call where the
        # written-out form cost four operations and a name each
        t = self._new()
        if self.rigorous:
            fn = "_rup" if step == "+" else ("_rdnp" if pos else "_rdn")
            self.lines.append(f"{t} = {fn}({expr})")
        elif pos:
            self.lines.append(f"{t} = max({expr}, 0.0)")
        else:
            self.lines.append(f"{t} = {expr}")
        return t

    def _dn(self, expr):
        return self._round(expr, "-")

    def _up(self, expr):
        return self._round(expr, "+")

    def _dn_pos(self, expr):
        # rounded down, then clamped at 0: the exact value is >= 0 (even power,
        # products and sums of such)
        return self._round(expr, "-", pos=True)

    def _let(self, expr):
        t = self._new()
        self.lines.append(f"{t} = {expr}")
        return t

    # min / max of two or four floats: builtins, lowered to compare-and-select
    # (a Python conditional expression would add blocks and SSA work per use)
    def _min(self, xs):
        return xs[0] if len(xs) == 1 else self._let(f"min({', '.join(xs)})")

    def _max(self, xs):
        return xs[0] if len(xs) == 1 else self._let(f"max({', '.join(xs)})")

    def _const_names(self, node):
        """Names of a constant node's ends: baked floats, or for a runtime
        coefficient (a node with its bank row) the locals read from ``cf``."""
        if len(node) == 4:
            self.runtime.add(node[3])
            return f"cl{node[3]}", f"ch{node[3]}"
        return self.const(node[1]), self.const(node[2])

    def const(self, v):
        if v not in self.consts:
            self.consts[v] = f"_K{len(self.consts)}"
        return self.consts[v]

    def _chains(self, j, e):
        """|lo_j|^k and |hi_j|^k rounded down and up, k <= e (the interpreter's table)."""
        if (j, 1) not in self.chain:
            al = self._let(f"abs(l{j})")
            ah = self._let(f"abs(h{j})")
            self.chain[(j, 1)] = (al, al, ah, ah)
        k = max(kk for (jj, kk) in self.chain if jj == j)
        al, _, ah, _ = self.chain[(j, 1)]
        while k < e:
            ld, lu, hd, hu = self.chain[(j, k)]
            ld2 = self._dn_pos(f"{ld} * {al}")
            lu2 = self._up(f"{lu} * {al}")
            hd2 = self._dn_pos(f"{hd} * {ah}")
            hu2 = self._up(f"{hu} * {ah}")
            k += 1
            self.chain[(j, k)] = (ld2, lu2, hd2, hu2)
        return self.chain[(j, e)]

    def emit(self, node):
        """Names (lo, hi) of the node's enclosure, emitting what it needs."""
        if node in self.names:
            return self.names[node]
        kind = node[0]
        if kind == "v":
            r = (f"l{node[1]}", f"h{node[1]}")
        elif kind == "c":
            r = self._const_names(node)
        elif kind == "p":
            j, e = node[1], node[2]
            ld, lu, hd, hu = self._chains(j, e)
            if e % 2 == 0:
                # 0 inside: the minimum 0; else the smaller end's power
                m = self._min([ld, hd])
                # times a 0/1 flag (exact): 0 when 0 is inside the box
                lo = self._let(f"{m} * ((l{j} > 0.0) | (h{j} < 0.0))")
                hi = self._max([lu, hu])
            else:
                # one of the two terms is an exact 0
                lo = self._let(f"{ld} * (l{j} >= 0.0) - {lu} * (l{j} < 0.0)")
                hi = self._let(f"{hu} * (h{j} >= 0.0) - {hd} * (h{j} < 0.0)")
            r = (lo, hi)
        elif kind == "s":
            (al, ah), (bl, bh) = self.emit(node[1]), self.emit(node[2])
            if _nonneg(node, self.sign):
                lo = self._dn_pos(f"{al} + {bl}")
            else:
                lo = self._dn(f"{al} + {bl}")
            r = (lo, self._up(f"{ah} + {bh}"))
        else:
            r = self._mul(node)
        self.names[node] = r
        return r

    def _mul(self, node):
        a, b = node[1], node[2]
        if b[0] == "c":
            a, b = b, a
        if a[0] == "c":
            return self._scale(a, b, node)
        (al, ah), (bl, bh) = self.emit(a), self.emit(b)
        pa, pb = _nonneg(a, self.sign), _nonneg(b, self.sign)
        if pa and pb:
            return self._dn_pos(f"{al} * {bl}"), self._up(f"{ah} * {bh}")
        if pb:
            (al, ah), (bl, bh), pa, pb = (bl, bh), (al, ah), True, False
        if pa:
            # a >= 0: min over a of a * bl, max over a of a * bh
            lo = self._dn(self._min([self._let(f"{al} * {bl}"), self._let(f"{ah} * {bl}")]))
            hi = self._up(self._max([self._let(f"{al} * {bh}"), self._let(f"{ah} * {bh}")]))
            return lo, hi
        p = [self._let(f"{x} * {y}") for x in (al, ah) for y in (bl, bh)]
        return self._dn(self._min(p)), self._up(self._max(p))

    def _scale(self, a, b, node):
        """[cl, ch] * b with the constant's sign known here."""
        cl, ch = a[1], a[2]
        bl, bh = self.emit(b)
        kl, kh = self._const_names(a)
        pb = _nonneg(b, self.sign)
        if cl == ch:
            if cl >= 0.0:
                lo = self._dn_pos(f"{kl} * {bl}") if pb else self._dn(f"{kl} * {bl}")
                return lo, self._up(f"{kl} * {bh}")
            return self._dn(f"{kl} * {bh}"), self._up(f"{kl} * {bl}")
        if cl >= 0.0:
            if pb:
                return self._dn_pos(f"{kl} * {bl}"), self._up(f"{kh} * {bh}")
            lo = self._dn(self._min([self._let(f"{kl} * {bl}"), self._let(f"{kh} * {bl}")]))
            hi = self._up(self._max([self._let(f"{kl} * {bh}"), self._let(f"{kh} * {bh}")]))
            return lo, hi
        if ch <= 0.0:
            if pb:
                return self._dn(f"{kl} * {bh}"), self._up(f"{kh} * {bl}")
            lo = self._dn(self._min([self._let(f"{kl} * {bh}"), self._let(f"{kh} * {bh}")]))
            hi = self._up(self._max([self._let(f"{kl} * {bl}"), self._let(f"{kh} * {bl}")]))
            return lo, hi
        p = [self._let(f"{x} * {y}") for x in (kl, kh) for y in (bl, bh)]
        return self._dn(self._min(p)), self._up(self._max(p))


def _abs_bound(bank):
    """(C, D): the largest sum of coefficient magnitudes of a polynomial and the
    largest total degree of a monomial in the bank (module notes, Rigour)."""
    npoly = len(bank.offsets) - 1
    C = 0.0
    for k in range(npoly):
        a, b = int(bank.offsets[k]), int(bank.offsets[k + 1])
        mags = np.maximum(np.abs(bank.clo[a:b]), np.abs(bank.chi[a:b]))
        C = max(C, float(mags.sum()) if b > a else 0.0)
    D = int(bank.exps.sum(axis=1).max()) if bank.exps.size else 0
    return C, D


def safe_magnitude(bank) -> float:
    """The largest box end magnitude ``M`` the fast path takes (module notes):
    ``4 max(C, 1) max(1, M)^D <= 2^1020``; -1 when no box qualifies.

    ``max(C, 1)``: the powers and monomials are computed before any
    coefficient multiplies them, so they must stay finite on their own
    (``M'^D <= 2^1018``) however small the coefficients are; with ``C`` alone
    a bank of tiny coefficients admitted boxes whose powers overflowed, and
    an infinite end turned into a NaN that ``min`` / ``max`` dropped, giving a
    finite enclosure that missed the value (found by review, tested).
    """
    C, D = _abs_bound(bank)
    limit = 2.0 ** 1020
    if not C <= limit / 4:
        return -1.0
    if C == 0.0 or D == 0:
        return 2.0 ** 1000
    # margin for the rounding of this bound itself
    return min(2.0 ** 1000, max(1.0, math.exp((math.log(limit) - math.log(4 * max(C, 1.0)))
                                              / D) * (1 - 1e-6)))


def generate_source(bank, domain=None, rigorous=True, *, key=""):
    """(source, forms): the module of a bank (module notes) and the chosen orders."""
    nv = len(bank.names)
    npoly = len(bank.offsets) - 1
    domain = tuple(domain) if domain is not None else default_domain(bank.names)
    L, H = sample_boxes(domain)
    em = _Emitter(nv, rigorous)
    forms, roots = [], []
    for k in range(npoly):
        terms = _terms(bank, k)
        if not terms:
            roots.append(("c", 0.0, 0.0))
            forms.append({"row": k, "form": "zero"})
            continue
        node, name, info = choose_form(terms, L, H)
        roots.append(node)
        forms.append(dict(row=k, form=name, terms=len(terms), **info))
    # the block kernel: consecutive polynomials share a loop (and its common
    # subexpressions) while the loop touches at most LOOP_ARRAYS arrays and its
    # body stays under LOOP_LINES statements: LLVM vectorises such a loop (behind
    # a few runtime alias checks) and left longer ones, or one loop over the 14
    # arrays of the joint bank, scalar (measured with Numba 0.68 / LLVM 20)
    used = [sorted({j for j in range(nv) if any(t[0][j] for t in _terms(bank, k))})
            for k in range(npoly)]
    size = []
    for k in range(npoly):
        e = _Emitter(nv, rigorous)
        e.emit(roots[k])
        size.append(len(e.lines))
    groups, cur, cur_vars, cur_size = [], [], set(), 0
    for k in range(npoly):
        vs = cur_vars | set(used[k])
        if cur and (2 * len(vs) + 2 * (len(cur) + 1) > LOOP_ARRAYS
                    or cur_size + size[k] > LOOP_LINES):
            groups.append(cur)
            cur, vs, cur_size = [], set(used[k]), 0
        cur.append(k)
        cur_vars = vs
        cur_size += size[k]
    groups.append(cur)
    loops, n_names = [], 0
    for rows_k in groups:
        e = _Emitter(nv, rigorous)
        e.n, e.consts = n_names, em.consts
        res = [e.emit(roots[k]) for k in rows_k]
        n_names = e.n
        loops.append((rows_k, e.lines, res))
    em.n = n_names
    outs = [em.emit(node) for node in roots]
    body = list(em.lines)
    M = safe_magnitude(bank)
    guard = " and ".join(f"abs(L[{j}, i]) <= _M and abs(H[{j}, i]) <= _M and "
                         f"L[{j}, i] <= H[{j}, i]" for j in range(nv))
    rows = lambda a: ", ".join(f"{int(v)}" for v in a)      # noqa: E731
    src = [
        f'"""Generated by certify.codegen (version {GENERATOR_VERSION}); key {key}.',
        "",
        f"Bank variables {bank.names}, {npoly} polynomials, "
        f"{'rigorous (outward rounded)' if rigorous else 'NAIVE: plain float intervals, NOT rigorous'}.",
        "Evaluation orders: " + "; ".join(f"{f['row']}: {f['form']}" for f in forms) + ".",
        "Do not edit: regenerated from the bank when the generator changes.",
        '"""',
        "import numba",
        "import numpy as np",
        "",
        "from certify import intervals as _ia",
        "from certify.codegen import _rdn, _rdnp, _rup",
        "from certify.jit import JIT_OPTIONS as _OPTIONS",
        "",
        f"PHI = {_hex(PHI)}",
        f"ETA = {_hex(ETA)}",
        f"_M = {_hex(M)}",
        f"NV = {nv}",
        f"NPOLY = {npoly}",
        f"RIGOROUS = {bool(rigorous)}",
        "",
        "",
    ]
    for v, name in em.consts.items():
        src.append(f"{name} = {_hex(v)}")
    src += [
        f"_EXPS = np.array([{rows(bank.exps.ravel())}], dtype=np.int64).reshape({bank.exps.shape[0]}, {nv})",
        f"_CLO = np.array([{', '.join(_hex(v) for v in bank.clo)}])",
        f"_CHI = np.array([{', '.join(_hex(v) for v in bank.chi)}])",
        f"_OFFS = np.array([{rows(bank.offsets)}], dtype=np.int64)",
        f"_DMAX = {max(int(bank.dmax), 1)}",
        "",
        "",
        "@numba.njit(**_OPTIONS)",
        "def _reference(L, H, OL, OH, i):",
        '    """The interpreter on box i (ends beyond the fast path\'s preconditions)."""',
        "    vlo = np.empty(NV)",
        "    vhi = np.empty(NV)",
        "    for j in range(NV):",
        "        vlo[j] = L[j, i]",
        "        vhi[j] = H[j, i]",
        "    plo = np.empty((NV, _DMAX + 1))",
        "    phi = np.empty((NV, _DMAX + 1))",
        "    _ia.power_table(vlo, vhi, _DMAX, plo, phi)",
        "    for k in range(NPOLY):",
        "        r = _ia.poly_enclose_table(_EXPS, _CLO, _CHI, _OFFS[k], _OFFS[k + 1], plo, phi)",
        "        OL[k, i] = r[0]",
        "        OH[k, i] = r[1]",
        "",
        "",
        '@numba.njit("void(float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[:, ::1])",',
        "            **_OPTIONS)",
        "def enclose(L, H, OL, OH):",
        '    """Enclosures OL[k, i], OH[k, i] of every polynomial k on boxes L[:, i], H[:, i]."""',
        "    n = L.shape[1]",
    ]
    for j in range(nv):
        src.append(f"    L{j} = L[{j}]")
        src.append(f"    H{j} = H[{j}]")
    for k in range(npoly):
        src.append(f"    OL{k} = OL[{k}]")
        src.append(f"    OH{k} = OH[{k}]")
    for rows_k, lines, res in loops:
        vs = sorted(set().union(*(used[k] for k in rows_k)))
        src.append(f"    for i in range(n):      # polynomials {rows_k}")
        for j in vs:
            src.append(f"        l{j} = L{j}[i]")
            src.append(f"        h{j} = H{j}[i]")
        src += ["        " + ln for ln in lines]
        for k, (lo, hi) in zip(rows_k, res):
            src.append(f"        OL{k}[i] = {lo}")
            src.append(f"        OH{k}[i] = {hi}")
    src += [
        "    # the boxes outside the fast path's preconditions: the interpreter",
        "    for i in range(n):",
        f"        if not ({guard}):",
        "            _reference(L, H, OL, OH, i)",
        "",
        "",
        "@numba.njit(**_OPTIONS)",
        "def enclose_box(vl, vh, ol, oh):",
        '    """One box: enclosures ol[k], oh[k] over [vl, vh] (compiled on first use)."""',
    ]
    for j in range(nv):
        src.append(f"    l{j} = vl[{j}]")
        src.append(f"    h{j} = vh[{j}]")
    src.append(f"    if not ({guard.replace('L[', 'vl[').replace('H[', 'vh[').replace(', i]', ']')}):")
    src += [
        "        vlo = np.empty(NV)",
        "        vhi = np.empty(NV)",
        "        for j in range(NV):",
        "            vlo[j] = vl[j]",
        "            vhi[j] = vh[j]",
        "        plo = np.empty((NV, _DMAX + 1))",
        "        phi = np.empty((NV, _DMAX + 1))",
        "        _ia.power_table(vlo, vhi, _DMAX, plo, phi)",
        "        for k in range(NPOLY):",
        "            r = _ia.poly_enclose_table(_EXPS, _CLO, _CHI, _OFFS[k], _OFFS[k + 1], plo, phi)",
        "            ol[k] = r[0]",
        "            oh[k] = r[1]",
        "        return",
    ]
    src += ["    " + ln for ln in body]
    for k, (lo, hi) in enumerate(outs):
        src.append(f"    ol[{k}] = {lo}")
        src.append(f"    oh[{k}] = {hi}")
    return "\n".join(src) + "\n", forms


def _runtime_module_head(key, what, nv, npoly, nt):
    """The first lines of a runtime or row kernel's module: its docstring
    (``what``, lines of text), imports and sizes."""
    return [f'"""Generated by certify.codegen (version {GENERATOR_VERSION}); key {key}.', "",
            *what,
            "Do not edit: regenerated from the bank when the generator changes.",
            '"""',
            "import numba",
            "from numba import types as _t",
            "",
            "from certify.codegen import _rdn, _rdnp, _rup",
            "from certify.jit import JIT_OPTIONS as _OPTIONS",
            "",
            f"NV = {nv}",
            f"NPOLY = {npoly}",
            f"NT = {nt}"]


def _runtime_module_tail(name, py_name, doc):
    """The last lines: the function as a Numba kernel for Python (compiled on
    first use) and as the C callback other kernels take (first-class function
    type: one compiled caller serves every bank)."""
    return ["", "", f"#: {doc}, as a Numba function (compiled on first use from Python)",
            f"{py_name} = numba.njit(**_OPTIONS)({name})",
            "#: the same as a C callback: its Numba type is a first-class function type,",
            "#: so a kernel taking it is compiled (and cached) once for every bank",
            f"kernel = numba.cfunc(SIGNATURE, cache=True, error_model=_OPTIONS['error_model'])({name})"]


def _pattern_forms(bank):
    """(nodes, names): the evaluation order of each polynomial of a runtime
    bank, chosen on its pattern (:func:`generate_runtime_source`); ``None``
    and ``"zero"`` for an empty polynomial. The one-box and block kernels take
    the same orders, so they give the same floats."""
    L, H = sample_boxes(default_domain(bank.names))
    nodes, forms = [], []
    for k in range(len(bank.offsets) - 1):
        terms = _terms(bank, k, runtime=True)
        if not terms:
            nodes.append(None)
            forms.append("zero")
            continue
        node, name, _ = choose_form(terms, L, H)
        nodes.append(node)
        forms.append(name)
    return nodes, forms


def generate_runtime_source(bank, *, key=""):
    """The module of a runtime-coefficient kernel (see :func:`compile_runtime`).

    The evaluation order of each polynomial is chosen by :func:`choose_form`
    on the pattern itself, every coefficient the representative of its sign
    class (:data:`_REPRESENTATIVE`, magnitudes 1 and 2): a choice made on the
    coefficients of whichever bank generated the kernel first would make the
    maps depend on the order in which a cache was filled. The choice decides
    tightness only; every order is an enclosure.
    """
    nv = len(bank.names)
    npoly = len(bank.offsets) - 1
    nt = int(bank.offsets[-1])
    nodes, forms = _pattern_forms(bank)
    em = _Emitter(nv, True)
    # an empty polynomial is 0 (no constants in a runtime module)
    outs = [em.emit(node) if node is not None else ("0.0", "0.0") for node in nodes]
    guard = " and ".join(f"abs(l{j}) <= m and abs(h{j}) <= m and l{j} <= h{j}"
                         for j in range(nv))
    src = _runtime_module_head(key, [
        f"Runtime-coefficient kernel: bank variables {bank.names}, {npoly} polynomials,",
        f"{nt} terms, rigorous (outward rounded). The coefficients'",
        "enclosures come at run time (cf = [clo, chi, M]); their sign classes are",
        "fixed here (certify.codegen.sign_class).",
        "Evaluation orders: " + "; ".join(f"{k}: {f}" for k, f in enumerate(forms)) + "."],
        nv, npoly, nt) + [
        "_A = _t.float64[::1]",
        "#: the signature of every runtime kernel: (vl, vh, cf, ol, oh) -> status",
        "SIGNATURE = _t.int64(_A, _A, _A, _A, _A)",
        "",
        "",
        "def _box(vl, vh, cf, ol, oh):",
        '    """Enclosures ol[k], oh[k] of every polynomial over [vl, vh]; returns 1',
        "    (nothing written) for a box outside the fast path's preconditions, 0 else.",
        "",
        "    The caller handles the rare box outside (the interpreter, or no decision):",
        "    a fallback in here, with its allocations, cost 80 ns on every call.",
        '    """',
        "    m = cf[2 * NT]",
    ]
    for j in range(nv):
        src.append(f"    l{j} = vl[{j}]")
        src.append(f"    h{j} = vh[{j}]")
    src += [
        f"    if not ({guard}):",
        "        return 1",
    ]
    for i in sorted(em.runtime):
        src.append(f"    cl{i} = cf[{i}]")
        src.append(f"    ch{i} = cf[{nt + i}]")
    src += ["    " + ln for ln in em.lines]
    for k, (lo, hi) in enumerate(outs):
        src.append(f"    ol[{k}] = {lo}")
        src.append(f"    oh[{k}] = {hi}")
    src.append("    return 0")
    src += _runtime_module_tail("_box", "enclose_box", "the kernel")
    return "\n".join(src) + "\n"


def generate_row_source(bank, *, key=""):
    """The module of a row kernel (see :func:`compile_rows`): one branch per
    polynomial, each straight-line code of its own (no sharing across rows),
    the order chosen on the pattern as in :func:`generate_runtime_source`."""
    nv = len(bank.names)
    npoly = len(bank.offsets) - 1
    nt = int(bank.offsets[-1])
    L, H = sample_boxes(default_domain(bank.names))
    src = _runtime_module_head(key, [
        f"Row kernel: bank variables {bank.names}, {npoly} polynomials, {nt} terms,",
        "rigorous (outward rounded); row(k, V, cf, out) encloses polynomial k over",
        "the variable box V (nv x 2) with the coefficients cf = [clo, chi, M], or",
        "returns 1 (nothing written) outside its fast path."], nv, npoly, nt) + [
        "#: the signature of every row kernel: (k, V, cf, out)",
        "SIGNATURE = _t.int64(_t.int64, _t.float64[:, ::1], _t.float64[::1], _t.float64[::1])",
        "",
        "",
        "def _row(k, V, cf, out):",
        '    """Enclosure [out[0], out[1]] of polynomial k over V; returns 1 (nothing',
        "    written) outside the fast path's preconditions or for no such row, 0 else.",
        '    """',
        "    m = cf[2 * NT]",
    ]
    for k in range(npoly):
        terms = _terms(bank, k, runtime=True, kind="rows")
        src.append(f"    {'if' if k == 0 else 'elif'} k == {k}:")
        if not terms:
            src += ["        out[0] = 0.0", "        out[1] = 0.0", "        return 0"]
            continue
        node, name, _ = choose_form(terms, L, H)
        em = _Emitter(nv, True)
        lo, hi = em.emit(node)
        used = sorted({j for t in terms for j in range(nv) if t[0][j]})
        for j in used:
            src.append(f"        l{j} = V[{j}, 0]")
            src.append(f"        h{j} = V[{j}, 1]")
        if used:
            guard = " and ".join(f"abs(l{j}) <= m and abs(h{j}) <= m and l{j} <= h{j}"
                                 for j in used)
            src += [f"        if not ({guard}):", "            return 1"]
        for i in sorted(em.runtime):
            src.append(f"        cl{i} = cf[{i}]")
            src.append(f"        ch{i} = cf[{nt + i}]")
        src.append(f"        # {name}")
        src += ["        " + ln for ln in em.lines]
        src += [f"        out[0] = {lo}", f"        out[1] = {hi}", "        return 0"]
    src.append("    return 1")
    src += _runtime_module_tail("_row", "row", "the row kernel")
    return "\n".join(src) + "\n"


def generate_block_source(bank, *, key=""):
    """The module of a block kernel (see :func:`compile_block`): the statements
    of :func:`generate_runtime_source`, each polynomial in the same order, in
    loops over a block of boxes in structure-of-arrays layout.

    The polynomials share a loop while it touches at most
    :data:`LOOP_ARRAYS` arrays, the box's ``2 nv`` and two per polynomial
    (LLVM vectorises such a loop and left one over the 24 arrays of a whole
    workspace bank scalar, as for the baked kernels), each loop with its own
    common subexpressions: the floats are those of the
    one-box kernel (an expression's value does not depend on where it is
    computed). The fast path's test is a select, not a branch (a branch per
    box kept LLVM from vectorising): a box outside it gets ``(-inf, inf)``,
    which decides nothing.
    """
    nv = len(bank.names)
    npoly = len(bank.offsets) - 1
    nt = int(bank.offsets[-1])
    nodes, forms = _pattern_forms(bank)
    # every loop reads all nv variables: the fast path's test is on the whole box,
    # as in the one-box kernel (a loop testing only its own variables would give a
    # constant row a value on a box the other rows refuse: sound, but two meanings
    # of "refused")
    per_loop = max(1, (LOOP_ARRAYS - 2 * nv) // 2)
    groups = [list(range(a, min(npoly, a + per_loop))) for a in range(0, npoly, per_loop)]
    src = _runtime_module_head(key, [
        f"Block kernel: bank variables {bank.names}, {npoly} polynomials, {nt} terms,",
        "rigorous (outward rounded), over m boxes L[:, i], H[:, i] (structure of",
        "arrays); the coefficients' enclosures come at run time (cf = [clo, chi, M]),",
        "their sign classes fixed here (certify.codegen.sign_class).",
        "Evaluation orders: " + "; ".join(f"{k}: {f}" for k, f in enumerate(forms)) + "."],
        nv, npoly, nt) + [
        "_M2 = _t.float64[:, ::1]",
        "#: the signature of every block kernel: (L, H, m, cf, OL, OH) -> 0",
        "SIGNATURE = _t.int64(_M2, _M2, _t.int64, _t.float64[::1], _M2, _M2)",
        "_INF = float('inf')",
        "",
        "",
        "def _block(L, H, m, cf, OL, OH):",
        '    """Enclosures OL[k, i], OH[k, i] of every polynomial over the boxes',
        "    i < m; (-inf, inf) for a box outside the fast path's preconditions.",
        '    """',
        "    mag = cf[2 * NT]",
    ]
    runtime = set()
    loops = []
    for rows_k in groups:
        em = _Emitter(nv, True)
        res = [em.emit(nodes[k]) if nodes[k] is not None else ("0.0", "0.0") for k in rows_k]
        runtime |= em.runtime
        loops.append((rows_k, em.lines, res))
    for i in sorted(runtime):
        src.append(f"    cl{i} = cf[{i}]")
        src.append(f"    ch{i} = cf[{nt + i}]")
    guard = " & ".join(f"(abs(l{j}) <= mag) & (abs(h{j}) <= mag) & (l{j} <= h{j})"
                       for j in range(nv))
    for rows_k, lines, res in loops:
        src.append(f"    for i in range(m):      # polynomials {rows_k}")
        for j in range(nv):
            src.append(f"        l{j} = L[{j}, i]")
            src.append(f"        h{j} = H[{j}, i]")
        src.append(f"        ok = {guard}")
        src += ["        " + ln for ln in lines]
        for k, (lo, hi) in zip(rows_k, res):
            src.append(f"        OL[{k}, i] = {lo} if ok else -_INF")
            src.append(f"        OH[{k}, i] = {hi} if ok else _INF")
    src.append("    return 0")
    src += _runtime_module_tail("_block", "enclose_block", "the block kernel")
    return "\n".join(src) + "\n"


def runtime_key(bank, kind: str = "runtime") -> str:
    """SHA-256 (hex, 24 digits) of what a runtime kernel depends on: its kind
    (``"runtime"``, ``"rows"`` or ``"block"``), names, exponents, offsets, the coefficients'
    classes (:func:`kernel_class`), the generator."""
    h = hashlib.sha256()
    for part in (kind, repr(bank.names), numba.__version__, sys.version,
                 repr((PHI, ETA))):
        h.update(part.encode())
        h.update(b"\0")
    classes = np.array([kernel_class(kind, a, b) for a, b in zip(bank.clo, bank.chi)],
                       dtype=np.int8)
    for a in (np.ascontiguousarray(bank.exps, dtype=np.int64),
              np.ascontiguousarray(bank.offsets, dtype=np.int64), classes):
        h.update(repr(a.shape).encode())
        h.update(a.tobytes())
    h.update(_generator_source())
    return h.hexdigest()[:24]


def coefficients(bank) -> np.ndarray:
    """The ``cf`` array of a bank for its runtime kernel: ``[clo, chi, M]`` with
    ``M`` its :func:`safe_magnitude`."""
    return np.concatenate([np.asarray(bank.clo, np.float64), np.asarray(bank.chi, np.float64),
                           [safe_magnitude(bank)]])


@dataclass
class RuntimeBank:
    """A bank's runtime-coefficient kernel (:func:`compile_runtime`).

    Attributes
    ----------
    kernel : numba CFunc
        ``kernel(vl, vh, cf, ol, oh)``: the enclosures ``[ol[k], oh[k]]`` of
        every polynomial over the box ``[vl, vh]`` (1-D float64 arrays); its
        Numba type is a first-class function type, one for every bank.
    box : numba dispatcher
        The same function as a Numba kernel (callable from Python).
    cf : (2 T + 1,) float64
        This bank's coefficient enclosures and safe magnitude
        (:func:`coefficients`).
    kind : str
        ``"runtime"`` (every polynomial per call, :func:`compile_runtime`),
        ``"rows"`` (one polynomial per call, :func:`compile_rows`) or
        ``"block"`` (every polynomial over a block of boxes, :func:`compile_block`).
    bank : certify.algebra.PolyBank
        The bank (:meth:`enclose` hands a box outside the fast path to the
        interpreter on it).
    """

    key: str
    path: str
    generated: bool
    compile_seconds: float
    nv: int
    npoly: int
    kernel: object = field(repr=False)
    box: object = field(repr=False)
    cf: np.ndarray = field(repr=False)
    kind: str = "runtime"
    bank: object = field(default=None, repr=False)

    def enclose(self, lo, hi, /):
        """(lo, hi), (npoly,), of every polynomial over one box ``[lo, hi]`` (nv,)."""
        lo = np.ascontiguousarray(lo, np.float64)
        hi = np.ascontiguousarray(hi, np.float64)
        ol, oh = np.empty(self.npoly), np.empty(self.npoly)
        if self.kind == "block":
            OL, OH = np.empty((self.npoly, 1)), np.empty((self.npoly, 1))
            self.box(np.ascontiguousarray(lo[:, None]), np.ascontiguousarray(hi[:, None]), 1,
                     self.cf, OL, OH)
            if not np.isfinite(OL).all() or not np.isfinite(OH).all():
                return self._interpret(lo, hi)
            return OL[:, 0], OH[:, 0]
        if self.kind == "rows":
            V = np.ascontiguousarray(np.column_stack([lo, hi]))
            out = np.empty(2)
            for k in range(self.npoly):
                if self.box(k, V, self.cf, out):
                    return self._interpret(lo, hi)
                ol[k], oh[k] = out
        elif self.box(lo, hi, self.cf, ol, oh):
            return self._interpret(lo, hi)
        return ol, oh

    def _interpret(self, lo, hi):
        # a box outside the fast path: the interpreter, as the kernels' callers do
        IL, IH = interpret(self.bank, lo[None], hi[None])
        return IL[0], IH[0]


def compile_rows(bank, /) -> RuntimeBank:
    """A row kernel of a bank: ``kernel(k, V, cf, out)`` encloses polynomial
    ``k`` alone over the variable box ``V`` (nv x 2, C order), the
    coefficients at run time as in :func:`compile_runtime`.

    For the tests that evaluate one polynomial of a bank at a time (the fibre
    test of :mod:`certify.fibre`): each row is straight-line code over the
    variables it uses, with no power table of the others.
    """
    return _compile_kind(bank, "rows", generate_row_source, lambda mod: mod.row)


def compile_runtime(bank, /, *, rows=None) -> RuntimeBank:
    """Compile a bank into a kernel whose coefficients come at run time.

    One kernel serves every bank with the same variables, exponents and
    coefficient sign classes: the banks of every geometry of a mechanism
    and every value of a slice (the coefficients are arb enclosures of the
    geometry's rationals), so a design-space atlas or a test suite compiles
    a handful of kernels, not one per design (a baked kernel,
    :func:`compile_bank`, takes 4-8 s per bank). The cost is the power form
    (module notes; the interpreter's order) and loads of the coefficients.

    Parameters
    ----------
    bank : certify.algebra.PolyBank
    rows : sequence of int, optional
        Only these polynomials (:func:`sub_bank`).
    """
    return _compile_kind(bank, "runtime", generate_runtime_source,
                         lambda mod: mod.enclose_box, rows)


def compile_block(bank, /, *, rows=None) -> RuntimeBank:
    """A block kernel of a bank: ``kernel(L, H, m, cf, OL, OH)`` encloses every
    polynomial over the boxes ``L[:, i], H[:, i]``, ``i < m`` (C-order arrays
    of nv and npoly rows), the coefficients at run time as in
    :func:`compile_runtime`, each polynomial in the same evaluation order
    (the same floats, box by box). For the box tests' blocks of boxes
    (:func:`certify.boxes.ws_signs_block`): one call per block, vectorised.

    Parameters
    ----------
    bank : certify.algebra.PolyBank
    rows : sequence of int, optional
        Only these polynomials (:func:`sub_bank`).
    """
    return _compile_kind(bank, "block", generate_block_source,
                         lambda mod: mod.enclose_block, rows)


def _compile_kind(bank, kind, generate, box, rows=None):
    if rows is not None:
        bank = sub_bank(bank, [int(k) for k in rows])
    key = runtime_key(bank, kind)
    cf = coefficients(bank)
    with _LOCK:
        hit = _MEMORY.get(key)
        if hit is None:
            t = time.perf_counter()
            path = os.path.join(cache_dir(), f"udom_kernel_{key}.py")
            generated = not os.path.exists(path)
            if generated:
                _write_atomic(path, generate(bank, key=key))
            mod = _import(key, path)
            hit = RuntimeBank(key=key, path=path, generated=generated,
                              compile_seconds=time.perf_counter() - t, nv=mod.NV,
                              npoly=mod.NPOLY, kernel=mod.kernel, box=box(mod), cf=cf,
                              kind=kind, bank=bank)
            _MEMORY[key] = hit
    return hit if np.array_equal(hit.cf, cf) else RuntimeBank(
        key=key, path=hit.path, generated=False, compile_seconds=0.0, nv=hit.nv,
        npoly=hit.npoly, kernel=hit.kernel, box=hit.box, cf=cf, kind=kind, bank=bank)


# --- the reference -----------------------------------------------------------------
def _interpret_block(exps, clo, chi, offs, dmax, L, H, OL, OH):
    """The interpreter on a block of boxes, in the layout of the generated
    ``enclose``: a power table per box (:func:`certify.intervals.power_table`),
    then every polynomial of the bank term by term
    (:func:`certify.intervals.poly_enclose_table`), as the box tests do."""
    nv, n = L.shape
    vlo = np.empty(nv)
    vhi = np.empty(nv)
    plo = np.empty((nv, dmax + 1))
    phi = np.empty((nv, dmax + 1))
    for i in range(n):
        for j in range(nv):
            vlo[j] = L[j, i]
            vhi[j] = H[j, i]
        ia.power_table(vlo, vhi, dmax, plo, phi)
        for k in range(offs.shape[0] - 1):
            r = ia.poly_enclose_table(exps, clo, chi, offs[k], offs[k + 1], plo, phi)
            OL[k, i] = r[0]
            OH[k, i] = r[1]


# compiled with the project's options (no fastmath), cached like every kernel
interpret_block = numba.njit(**JIT_OPTIONS)(_interpret_block)


def interpret(bank, lo, hi, /):
    """The interpreter's enclosures (N, npoly) of a bank over boxes (N, nv): the
    reference the compiled kernels are tested against."""
    L = np.ascontiguousarray(np.asarray(lo, dtype=np.float64).T)
    H = np.ascontiguousarray(np.asarray(hi, dtype=np.float64).T)
    npoly = len(bank.offsets) - 1
    OL = np.empty((npoly, L.shape[1]))
    OH = np.empty((npoly, L.shape[1]))
    interpret_block(bank.exps, bank.clo, bank.chi, bank.offsets, max(int(bank.dmax), 1),
                    L, H, OL, OH)
    return OL.T, OH.T


# --- the cache -------------------------------------------------------------------------
def cache_dir() -> str:
    """The folder of generated kernels (module notes, Cache)."""
    d = os.environ.get("UDOM_KERNEL_DIR")
    if d:
        return d
    base = os.environ.get("UDOM_CACHE_DIR")
    if not base:
        try:
            import platformdirs
            base = platformdirs.user_cache_dir("udom", appauthor=False)
        except ImportError:      # not a dependency: the XDG default by hand
            base = os.path.join(os.environ.get("XDG_CACHE_HOME")
                                or os.path.join(os.path.expanduser("~"), ".cache"), "udom")
    return os.path.join(base, "kernels")


def _generator_source() -> bytes:
    return _SOURCE


def bank_key(bank, domain=None, rigorous=True) -> str:
    """SHA-256 (hex, 24 digits) of everything the generated module depends on."""
    domain = tuple(domain) if domain is not None else default_domain(bank.names)
    h = hashlib.sha256()
    for part in (repr(bank.names), repr(domain), repr(bool(rigorous)), numba.__version__,
                 sys.version, repr((PHI, ETA, SAMPLES, TIE, MAX_RATIO, SEED, LOOP_ARRAYS, LOOP_LINES))):
        h.update(part.encode())
        h.update(b"\0")
    for arr, dt in ((bank.exps, np.int64), (bank.clo, np.float64), (bank.chi, np.float64),
                    (bank.coef, np.float64), (bank.offsets, np.int64)):
        a = np.ascontiguousarray(arr, dtype=dt)
        h.update(repr(a.shape).encode())
        h.update(a.tobytes())
    h.update(_generator_source())
    return h.hexdigest()[:24]


def _write_atomic(path, text):
    with replaced(path, ".py", binary=False) as fh:
        fh.write(text)


@dataclass
class CompiledBank:
    """A bank's compiled kernels (see :func:`compile_bank`).

    Attributes
    ----------
    key : str
        The cache key (:func:`bank_key`); the module is ``udom_kernel_<key>``.
    path : str
        The generated source file.
    generated : bool
        True when this call generated the source; False when it was read from
        the cache.
    compile_seconds : float
        Wall time of :func:`compile_bank`: generation (if any), import and
        Numba compilation or cache load.
    forms : list of dict
        Per polynomial the chosen evaluation order and its sampled width
        ratio to the power form (read back from the cache as the module's
        header says it; empty when loaded).
    rigorous : bool
        False for the naive (no rounding) kernel of the benchmarks.
    safe_magnitude : float
        Box ends beyond it go to the interpreter (module notes).
    kernel, box_kernel : numba dispatchers
        ``enclose(L, H, OL, OH)`` on (nv, N) / (npoly, N) C-contiguous float64
        arrays, and ``enclose_box(vl, vh, ol, oh)`` for one box.
    """

    key: str
    path: str
    generated: bool
    compile_seconds: float
    rigorous: bool
    nv: int
    npoly: int
    safe_magnitude: float
    kernel: object = field(repr=False)
    box_kernel: object = field(repr=False)
    forms: list = field(default_factory=list, repr=False)

    def enclose(self, lo, hi, /):
        """(lo, hi) of every polynomial, (N, npoly), over boxes ``[lo, hi]`` (N, nv).

        Parameters
        ----------
        lo, hi : array_like, (N, nv) float
            Box ends per variable of the bank, ``lo <= hi``; other boxes (NaN or
            infinite ends, reversed ends) are enclosed by the interpreter.
        """
        L = np.ascontiguousarray(np.asarray(lo, dtype=np.float64).T)
        H = np.ascontiguousarray(np.asarray(hi, dtype=np.float64).T)
        if L.ndim != 2 or L.shape != H.shape or L.shape[0] != self.nv:
            raise ValueError(f"lo and hi must both have shape (N, {self.nv}), "
                             f"got {np.shape(lo)} and {np.shape(hi)}")
        OL = np.empty((self.npoly, L.shape[1]))
        OH = np.empty((self.npoly, L.shape[1]))
        self.kernel(L, H, OL, OH)
        return OL.T, OH.T


def _import(key, path):
    name = f"udom_kernel_{key}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    # Numba's cache pickles the module name and imports it on load
    sys.modules[name] = mod
    try:
        spec.loader.exec_module(mod)
    except BaseException:
        del sys.modules[name]
        raise
    return mod


def sub_bank(bank, rows):
    """The bank of polynomials ``rows`` of ``bank``, in that order (e.g. the value
    rows ``(0, 4)`` of a workspace bank: what a box test evaluates first)."""
    from .algebra import PolyBank
    offs = bank.offsets
    idx = [np.arange(offs[k], offs[k + 1]) for k in rows]
    take = np.concatenate(idx) if idx else np.zeros(0, dtype=np.int64)
    exps = bank.exps[take]
    offsets = np.cumsum([0] + [len(i) for i in idx]).astype(np.int64)
    return PolyBank(bank.names, exps, bank.clo[take], bank.chi[take], bank.coef[take],
                    offsets, int(exps.max()) if exps.size else 0)


def compile_bank(bank, /, *, domain=None, rigorous=True, rows=None) -> CompiledBank:
    """Compile a bank into a kernel (module notes), generating it only once.

    Parameters
    ----------
    bank : certify.algebra.PolyBank
    rows : sequence of int, optional
        Compile only these polynomials (:func:`sub_bank`); output column ``i``
        is polynomial ``rows[i]``.
    domain : sequence of (lo, hi), optional
        The box the evaluation orders are chosen on (:func:`default_domain`).
    rigorous : bool
        False: no rounding at all (benchmarks only; never a proof).

    Returns
    -------
    CompiledBank
        In one process the same key returns the same object.
    """
    if rows is not None:
        npoly = len(bank.offsets) - 1
        rows = [int(k) for k in rows]
        if not rows or not all(0 <= k < npoly for k in rows):
            raise ValueError(f"rows must be indices of the bank's {npoly} polynomials, "
                             f"got {rows}")
        bank = sub_bank(bank, rows)
    key = bank_key(bank, domain, rigorous)
    with _LOCK:
        if key in _MEMORY:
            return _MEMORY[key]
        t = time.perf_counter()
        path = os.path.join(cache_dir(), f"udom_kernel_{key}.py")
        generated = not os.path.exists(path)
        forms = []
        if generated:
            src, forms = generate_source(bank, domain, rigorous, key=key)
            _write_atomic(path, src)
        mod = _import(key, path)
        cb = CompiledBank(key=key, path=path, generated=generated,
                          compile_seconds=time.perf_counter() - t, rigorous=bool(mod.RIGOROUS),
                          nv=mod.NV, npoly=mod.NPOLY, safe_magnitude=float(mod._M),
                          kernel=mod.enclose, box_kernel=mod.enclose_box, forms=forms)
        _MEMORY[key] = cb
        return cb


def forget(key=None):
    """Drop compiled banks from this process's memory (all, or one key); the disk
    cache stays. For tests of the cache."""
    with _LOCK:
        keys = list(_MEMORY) if key is None else [key]
        for k in keys:
            _MEMORY.pop(k, None)
            sys.modules.pop(f"udom_kernel_{k}", None)

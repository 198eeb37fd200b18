"""Label codes: the bit layout of a label, its fields and the proven bits.

A label is a small integer code (``int16``), so leaves store one number:

* workspace X: bit 0 ``reachable``, bit 1 ``sp_sign > 0``, bits 2-4 ``dkp``,
  bits 5-7 ``dkp_in_aspect``; an unreachable pose is code 0.
* joint q: bit 0 ``cos alpha2 > 0``, bit 1 ``sin alpha3 > 0``, bits 2-4
  ``dkp``, bits 5-7 ``dkp_pos``, bits 8-10 ``dkp_neg``.

The fast map (:mod:`octree.labels`) encodes the labels of points with
:func:`ws_code` and :func:`jt_code`; the certifier (:mod:`certify.maps`) builds
the code its proofs give a leaf with :func:`expected_codes`. Both layouts are
written here, one beside the other. Each box also reports which fields were
proved (``proven`` bits, :func:`proven_bits`), so that coarser keys (the
aspects) are known on boxes whose full label is not.
"""
from __future__ import annotations

import numpy as np
from numba import prange

from .jit import jit, pjit
from .spaces import WORKSPACE

# proven bits
W_REACH, W_SP, W_DKP = 1, 2, 4
W_FULL = W_REACH | W_SP | W_DKP
J_MODE, J_DKP = 1, 2
J_FULL = J_MODE | J_DKP
FULL = (W_FULL, J_FULL)

WORKSPACE_FIELDS = ("reachable", "sp_sign", "dkp", "dkp_in_aspect")
JOINT_FIELDS = ("mode", "dkp", "dkp_pos", "dkp_neg")


@jit
def ws_code(fields):
    """Code of workspace fields ``(reachable, sp_sign, dkp, dkp_in_aspect)``."""
    r, sp, n, inside = fields
    if r == 0:
        return 0
    return 1 | ((1 if sp > 0 else 0) << 1) | (n << 2) | (inside << 5)


@jit
def jt_code(fields):
    """Code of joint fields ``(s2, s3, dkp, dkp_pos, dkp_neg)``."""
    s2, s3, n, pos, neg = fields
    return ((1 if s2 > 0 else 0) | ((1 if s3 > 0 else 0) << 1) | (n << 2)
            | (pos << 5) | (neg << 8))


def expected_codes(space, signs, count):
    """The label code the proofs give each leaf (-2 where not all is proved).

    ``signs`` are the proved signs of :mod:`certify.boxes`, ``count`` the
    proved DKP count (-1 where not proved); the layout is that of
    :func:`ws_code` and :func:`jt_code`, with ``dkp_in_aspect = dkp_pos =
    dkp_neg = dkp / 2``.
    """
    s0, s1, s2 = (signs[:, k].astype(np.int64) for k in range(3))
    n = count.astype(np.int64)
    half = n // 2
    if space == WORKSPACE:
        code = 1 | ((s1 > 0) << 1) | (n << 2) | (half << 5)
        code = np.where(s0 == -1, 0, code)
        full = (s0 == -1) | ((s0 == 1) & (s1 != 0) & (n >= 0))
    else:
        code = (s0 > 0) | ((s1 > 0) << 1) | (n << 2) | (half << 5) | (half << 8)
        full = (s0 != 0) & (s1 != 0) & (n >= 0)
    return np.where(full, code, -2)


@jit
def mode_bit(k):
    """The bit of leg ``k``'s mode sign in a joint code: bits 0 and 1 for the
    first two legs (the RPR-2PRR's ``cos alpha2``, ``sin alpha3``), bit 11 for
    a third (bits 2-10 hold the counts)."""
    return k if k < 2 else 11


def decode(space: int, code, n_modes: int = 2) -> dict:
    """The label fields of one code (``-1`` is a mixed / boundary leaf).

    ``n_modes``: the number of legs whose mode sign a joint code carries
    (:func:`mode_bit`); 2 for the RPR-2PRR, a mechanism's own number
    otherwise (0 when its working mode depends on the pose: ``mode = []``).

    >>> decode(1, 1 | 2 << 2 | 1 << 5 | 1 << 8)
    {'mode': [1, -1], 'dkp': 2, 'dkp_pos': 1, 'dkp_neg': 1}
    >>> decode(1, 1 << 11 | 2 << 2 | 1 << 5 | 1 << 8, n_modes=3)["mode"]
    [-1, -1, 1]
    """
    code = int(code)
    if code < 0:
        return {"boundary": True}
    if space == WORKSPACE:
        if not code & 1:
            return {"reachable": False}
        return {"reachable": True, "sp_sign": 1 if code & 2 else -1,
                "dkp": (code >> 2) & 7, "dkp_in_aspect": (code >> 5) & 7}
    return {"mode": [1 if (code >> mode_bit(k)) & 1 else -1 for k in range(n_modes)],
            "dkp": (code >> 2) & 7, "dkp_pos": (code >> 5) & 7, "dkp_neg": (code >> 8) & 7}


def valid_codes(space: int, codes) -> np.ndarray:
    """Which codes are labels of the layout above (or -1, a boundary leaf).

    A workspace code is 0 (unreachable) or has bit 0 set, at most 8 bits and
    ``dkp_in_aspect <= dkp``; a joint code has at most 12 bits (bit 11: the
    third leg's mode, :meth:`octree.generic.Pipeline.decode`) and
    ``dkp_pos + dkp_neg == dkp``.

    >>> valid_codes(WORKSPACE, np.array([-1, 0, 1 | 2 << 2 | 1 << 5, 99])).tolist()
    [True, True, True, False]
    """
    c = np.asarray(codes, dtype=np.int64)
    n, a, b = (c >> 2) & 7, (c >> 5) & 7, (c >> 8) & 7
    if space == WORKSPACE:
        ok = (c == 0) | (((c & 1) == 1) & (c < 256) & (a <= n))
    else:
        ok = (c >= 0) & (c < 4096) & (a + b == n)
    return ok | (c == -1)


#: (bit shift, mask) of each count field of a code, per space
_COUNTS = ({"dkp": (2, 7), "dkp_in_aspect": (5, 7)},
           {"dkp": (2, 7), "dkp_pos": (5, 7), "dkp_neg": (8, 7)})


def field(space: int, codes, name: str) -> np.ndarray:
    """One field of codes (:func:`fields`), in the codes' own integer type:
    a leaf's ``seen`` codes (int16, one per sample) decode without an int64
    copy of each (9 samples a leaf in 3D make that 72 bytes per leaf and field).

    Examples
    --------
    >>> field(1, np.array([0b100101], dtype=np.int16), "dkp_pos").tolist()
    [1]
    """
    c = np.asarray(codes)
    if not np.issubdtype(c.dtype, np.integer):
        c = c.astype(np.int64)
    one = c.dtype.type(1)
    if space == WORKSPACE and name == "reachable":
        return (c & 1).astype(bool)
    if space == WORKSPACE and name == "sp_sign":
        return np.where(c & 2, one, -one) * (c & 1)
    if space != WORKSPACE and name in ("s2", "s3"):
        return np.where(c & (1 if name == "s2" else 2), one, -one)
    shift, mask = _COUNTS[space][name]
    return (c >> shift) & mask


def fields(space: int, codes) -> dict:
    """Vectorised :func:`decode`: a dict of arrays, one per field."""
    c = np.asarray(codes, dtype=np.int64)
    names = (("reachable", "sp_sign", "dkp", "dkp_in_aspect") if space == WORKSPACE
             else ("s2", "s3", "dkp", "dkp_pos", "dkp_neg"))
    return {n: field(space, c, n) for n in names}


@jit
def signs_bits(space, s0, s1, s2):
    """Proven bits from the three proved signs of a box (:mod:`certify.boxes`)."""
    if space == WORKSPACE:
        if s0 == -1:
            return W_FULL        # unreachable throughout: every field is constant
        if s0 == 0:
            return 0
        if s1 == 0:
            return W_REACH
        if s2 == 0:
            return W_REACH | W_SP
        return W_FULL
    proven = J_MODE if (s0 != 0 and s1 != 0) else 0
    if s2 != 0:
        proven |= J_DKP
    return proven


@pjit
def _bits_batch(space, signs, out):
    for i in prange(signs.shape[0]):
        out[i] = signs_bits(space, signs[i, 0], signs[i, 1], signs[i, 2])


def proven_bits(space: int, signs) -> np.ndarray:
    """Proven bits of boxes from their proved signs, an (N, 3) array."""
    signs = np.ascontiguousarray(signs, dtype=np.int8)
    out = np.empty(signs.shape[0], dtype=np.uint8)
    _bits_batch(space, signs, out)
    return out


def uniform(space: int, signs) -> np.ndarray:
    """Boxes whose label fields are all proved constant (the count is proved later)."""
    return proven_bits(space, signs) == FULL[space]

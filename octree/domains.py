"""Basic regions, basic components and uniqueness domains (paper II.E-F, IV.E-F),
of the RPR-2PRR and of any mechanism.

Definitions (section II)
------------------------
* A *basic region* is a connected component of a W-aspect minus the
  characteristic surfaces S_C (II.E). By docs/model.md fact 3 the label
  (reachable, sign of det A, ``dkp``, ``dkp_in_aspect``) is constant on it, so
  basic regions are the label regions of the reachable leaves.
* Its *basic component* is its image in the joint space (per working mode).
  Two basic regions of one aspect *overlap* when their images meet: a joint
  point has DKP solutions in both.
* A *uniqueness domain* (II.F, eq. 9) is a maximal union of adjacent basic
  regions of one W-aspect whose images are pairwise disjoint, with the
  characteristic surfaces between them. Adjacent means sharing an arc of S_C:
  two regions of one W-aspect that touch (:func:`region_adjacency`).

How the overlap relation is established
---------------------------------------
From the DKP itself. For a pose X of a basic region R, the other DKP
solutions of g(X) with X's sign of det A are continuous functions of X on R
(the roots are simple off S_P and S_C, fact 3, and they keep their det A sign),
and none of them lies on S_P or S_C (their image is g(X), off the
discriminant). So each maps the connected set R into one basic region: the
relation is read from one sample and checked on every other sample (the
evidence kept is the joint point and both preimages). It does not depend on
the working mode: the DKP solutions of g_i(X) share y and K with X
(fact 4), whatever i.

Resolution
----------
Basic regions are the reachable regions of :func:`octree.regions.label_regions`:
components of leaves with a proved label, and the pieces cut off next to the
cusp projections (where a dkp = 4 region narrows below the leaf size) joined
to the rest of their region by chains of finer boxes proved to carry the
label (:mod:`octree.joins`). No measure threshold decides; a piece whose join
is neither proved nor excluded within the budget is *unresolved*
(``Analysis.unresolved``) and belongs to no basic region. W-aspects are joined
the same way (``w_aspects_unresolved`` counts their unresolved pieces). A
partner solution may fall in a boundary leaf; partners are then located by
label (:func:`overlap_evidence`). A region whose partners stay unlocated has
unknown overlaps (``Analysis.unread``).

Any mechanism
-------------
A map of :mod:`octree.generic` (``Map.geom`` a :class:`~octree.generic.Design`)
is analysed by the same functions; only the kinematics change
(:class:`PaperKinematics`, :class:`MechanismKinematics`: inverse kinematics in a
working mode, every real DKP solution of a joint point with its sign of det A
and whether it lies in the map's working mode). Nothing proved for the
RPR-2PRR is assumed for another mechanism:

* *Basic regions are the label regions of the map*, for every mechanism. The
  label of a workspace leaf is (reachable, sign of det A, ``dkp``: the real DKP
  solutions of ``g_i(X)``, ``dkp_in_aspect``: those with X's sign of det A and
  in X's working mode i). Where the characteristic surfaces are derived
  (:func:`certify.derive.characteristic_surfaces`) a uniform leaf is proved
  off them; where they are not (the five-bar, whose workspace labels depend
  on the mode; the 3-RPR, whose discriminant is too large), the fibre test of
  :mod:`certify.fibre` proves on the leaf that no joint point of its image has
  a real double DKP root, and, when the mode depends on the pose, that no
  solution changes its det A sign or its mode. The real double-root locus is
  S_C as a set (the preimage of the joint-space singular curves, paper II.E),
  so uniform leaves lie off S_P and S_C whether or not S_C has an equation, and
  off the set where an other DKP solution leaves the working mode, which only
  a mechanism with pose-dependent modes has. Off these sets the in-aspect
  in-mode DKP solutions are continuous and keep their number, which is the
  only property of basic regions the overlap relation uses (next point). A
  basic region is therefore a component of constant label, as for the
  RPR-2PRR; two components of an aspect minus S_C with one label would be one
  basic region only if they touch across an arc where the label does not
  change (a tangency), as in :func:`octree.maps.sampled_label`.
* *The overlap relation* is read as above (the argument needs only the
  continuity just stated): per sample X, the DKP of ``g_i(X)`` is solved, the
  solution nearest X is X itself (a sample whose nearest solution is not X
  within :data:`SELF_TOLERANCE` is counted as disagreeing), and the others with
  X's det A sign *and in mode i* (``g_i(X') = g_i(X)``: a solution in another
  mode is not a second preimage in mode i) are located. In a slice only the
  solutions in the slice are located; those outside are counted
  (``outside_slice``). The RPR-2PRR's slices y = c hold every solution (fact 4);
  a constant-orientation slice phi = c of a 3-RPR holds none but X itself for
  almost every c: two poses with one orientation and the same leg lengths put
  B1 on three circles (centres 0, A2 - R(c) B2, A3 - R(c) B3 in the platform
  frame) at two points, so the three centres are collinear, which happens for
  finitely many c. The DKP reading finds this, it is not assumed; the
  uniqueness domains of such a slice are then unions of whole W-aspect
  pieces of the slice, and they are *not* the sections of the 3D uniqueness
  domains (two 3D basic regions that overlap through poses of another
  orientation may both cross the slice).
* *Working modes*: one map serves every mode when the derivation proved the
  workspace labels the same in every mode and the mode a function of the
  joints (then the DKP solutions of ``g_i(X)`` are the same poses for every
  i, all in mode i); otherwise each mode has its own map and analysis
  (:func:`octree.report.analyze_mechanism`).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy.sparse import coo_matrix

from certify.adjacency import leaf_graph
from certify.angles import wrap_angle
from certify.boxes import WORKSPACE
from certify.labels import fields

from .generic import MAX_ROOTS, Design, fill_point, ik_point, value_of, dkp_points, pipeline
from .labels import point_labels
from .maps import Map, locate, sampled_label
from .model import MODES, det_a, dkp, ik
from .regions import components, label_regions, w_aspects
from .subdivision import build_map

#: pieces of a basic region's joint image below this fraction of its measure
#: are counted apart in ``image_pieces`` (:func:`basic_components`): they are
#: cut off by solutions that fall in boundary leaves, which a count of the
#: image's pieces does not prove anything about (it is a report, no region)
IMAGE_FRAGMENT = 1e-3
#: a sample's own DKP solution lies this close to it (sum of coordinate
#: differences, angles wrapped, relative to the domain's width)
SELF_TOLERANCE = 1e-6
#: a DKP solution lies in a slice when its fixed coordinate is this close to
#: the slice value (relative to the domain's width; radians for an angle)
SLICE_TOLERANCE = 1e-7
#: connected sets of basic regions enumerated per aspect before giving up
MAX_SETS = 200_000


# --- kinematics: the RPR-2PRR's model or any mechanism's derivation -----------------
class PaperKinematics:
    """The RPR-2PRR's dedicated model (:mod:`octree.model`); the workspace
    labels and the DKP solutions of ``g_i(X)`` are the same in every working
    mode (docs/model.md fact 4), so one map covers all four."""

    name = "rpr2prr"
    dof = 3
    pose_angles = (False, False, True)
    joint_names = ("rho1", "alpha2", "alpha3")

    def __init__(self, geom):
        self.geom = geom
        self.mode = 0
        self.mode_names = [list(mo) for mo in MODES]
        self.covered_modes = list(range(len(MODES)))

    def ik(self, P, mode: int | None = None):
        return ik(P, mode=MODES[self.mode if mode is None else mode], geom=self.geom)

    def dkp(self, q):
        """count (N,), poses (N, K, 3), det A sign (N, K), in the map's mode (N, K)."""
        count, poses = dkp(q, geom=self.geom)
        sign = np.zeros(poses.shape[:2])
        flat = poses.reshape(-1, 3)
        ok = np.isfinite(flat[:, 0])
        s = sign.reshape(-1)
        if ok.any():
            s[ok] = np.sign(det_a(flat[ok], geom=self.geom))
        return count, poses, sign, np.ones(poses.shape[:2], dtype=bool)

    def point_labels(self, X):
        return point_labels("workspace", X, geom=self.geom)


class MechanismKinematics:
    """Any mechanism through :mod:`octree.generic`: float IK and DKP from the
    derived polynomials (pictures and samples, never proofs)."""

    def __init__(self, design: Design):
        mech = design.mechanism
        self.design = design
        self.pipe = pipeline(mech)
        self.name = mech.name
        self.dof = mech.dof
        self.pose_angles = tuple(v.is_angle for v in mech.pose)
        self.joint_names = tuple(v.name for v in mech.joints)
        self.mode = design.mode
        d = self.pipe.derivation
        self.mode_names = [list(n) for n in d.mode_names]
        self.covered_modes = (list(range(len(d.modes))) if shared_modes(d)
                              else [design.mode])

    def ik(self, P, mode: int | None = None):
        """Joints (N, dof) of poses (N, >= dof) in a working mode, and reachability."""
        P = np.atleast_2d(np.asarray(P, dtype=np.float64))
        X = np.ascontiguousarray(P[:, :self.dof])
        bk, ints, roles, owner, lo, hi, br = self.pipe.args(self.mode if mode is None else mode)
        q = np.full((X.shape[0], self.dof), np.nan)
        ok = np.zeros(X.shape[0], dtype=np.bool_)
        v = np.zeros(roles.shape[0])
        for i in range(X.shape[0]):
            v[:] = 0.0
            for j in range(self.dof):
                fill_point(v, roles, owner, j, X[i, j])
            ok[i] = ik_point(bk, ints, roles, owner, lo, hi, br, v)
            if ok[i]:
                q[i] = [value_of(v, roles, owner, self.dof + j) for j in range(self.dof)]
        return q, ok

    def dkp(self, q):
        """count (N,), poses (N, K, 3; NaN padded, a 2-DOF pose padded with 0),
        det A sign (N, K) and "in the map's working mode" (N, K)."""
        Q = np.ascontiguousarray(np.atleast_2d(np.asarray(q, dtype=np.float64)))
        n = Q.shape[0]
        bk, ints, roles, owner, lo, hi, br = self.pipe.args(self.mode)
        count = np.zeros(n, dtype=np.int64)
        poses = np.full((n, MAX_ROOTS, 3), np.nan)
        if self.dof == 2:
            poses[:, :, 2] = 0.0
        signs = np.zeros((n, MAX_ROOTS))
        inmode = np.zeros((n, MAX_ROOTS), dtype=np.bool_)
        # the fast map's own solutions (octree.generic._solutions), one kernel
        dkp_points(Q, bk, ints, roles, owner, lo, hi, br, self.dof, count, poses, signs,
                   inmode)
        return count, poses, signs, inmode

    def point_labels(self, X):
        X = np.atleast_2d(np.asarray(X, dtype=np.float64))
        return self.pipe.point_labels("workspace", X[:, :self.dof], self.mode)


def shared_modes(derivation) -> bool:
    """Does one workspace analysis hold for every working mode? When the
    derivation proved the labels the same in every mode and the mode a
    function of the joints (module notes)."""
    return bool(derivation.mode_independent and derivation.joint_modes) \
        or len(derivation.modes) == 1


def kinematics(m: Map):
    """The kinematics of a map's mechanism."""
    if isinstance(m.geom, Design):
        return MechanismKinematics(m.geom)
    return PaperKinematics(m.geom)


def _pose_distance(kin, sols, p, width):
    d = np.zeros(sols.shape[0])
    for j in range(kin.dof):
        diff = sols[:, j] - p[j]
        if kin.pose_angles[j]:
            diff = wrap_angle(diff)
        d += np.abs(diff) / width[j]
    return d


def _widths(m: Map, kin) -> np.ndarray:
    """Width of each pose coordinate's domain (2 pi for an angle)."""
    w = np.ones(3)
    r = m.region
    for k, j in enumerate(r.axis_index):
        w[j] = r.hi[k] - r.lo[k]
    if isinstance(kin, MechanismKinematics):
        for j, v in enumerate(kin.design.mechanism.pose):
            lo, hi = kin.design.mechanism.domain(v.name)
            w[j] = hi - lo
    return np.where(w > 0, w, 1.0)


def in_slice(m: Map, kin, poses) -> np.ndarray:
    """Which poses (N, 3) lie in the map's slice (all of them without a slice)."""
    r = m.region
    if r.slice_name is None:
        return np.ones(poses.shape[0], dtype=bool)
    j = [k for k in range(kin.dof) if k not in set(int(a) for a in r.axis_index)][0]
    diff = poses[:, j] - r.fixed[j]
    if kin.pose_angles[j]:
        return np.abs(wrap_angle(diff)) <= SLICE_TOLERANCE
    return np.abs(diff) <= SLICE_TOLERANCE * _widths(m, kin)[j]


@dataclass
class BasicRegion:
    """One basic region (II.E) of the workspace map."""

    id: int
    aspect: int           # sign of det A (the W-aspect)
    dkp: int
    dkp_in_aspect: int
    measure: float
    leaves: int
    point: list
    bbox: list
    parts: list = field(default_factory=list)   # the label region it is (its id)

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass
class Analysis:
    """Basic regions, their overlaps and the uniqueness domains of one map."""

    map: Map
    region_of_leaf: np.ndarray
    regions: list
    adjacency: list            # [(i, j)] basic regions sharing an S_C arc, one aspect
    overlaps: list             # evidence dicts, one per (region, partner)
    partners: dict             # region id -> sorted partner ids (same aspect)
    domains: list              # uniqueness domains (dicts)
    w_aspects: int
    notes: list = field(default_factory=list)
    w_aspects_unresolved: int = 0   # pieces of W-aspects neither joined nor apart
    unresolved: list = field(default_factory=list)   # such pieces of label regions
    outside_slice: int = 0     # in-aspect DKP solutions of samples that left the slice
    unlocated: int = 0         # those in the slice that were not located
    unread: list = field(default_factory=list)   # regions whose overlaps are unknown
    w_aspect_of: list = field(default_factory=list)   # per basic region (region_w_aspects)
    kinematics: object = None

    def domain_of(self, region_id: int) -> list:
        """Ids of the uniqueness domains holding a basic region."""
        return [d["id"] for d in self.domains if region_id in d["basic_regions"]]


def basic_regions(m: Map, regions=None):
    """Basic regions of a workspace map: its reachable label regions, joins
    proved (:func:`octree.regions.label_regions`, module notes).

    Parameters
    ----------
    m : Map
    regions : octree.regions.Regions, optional
        ``label_regions(m)`` if already computed.

    Returns
    -------
    (region_of_leaf, regions) : the basic region of each leaf (-1 for
    boundary, unreachable and unresolved leaves) and the list of
    :class:`BasicRegion` (ids in the label regions' canonical order).
    """
    if m.region.space != WORKSPACE:
        raise ValueError("basic regions live in the workspace")
    lr = label_regions(m) if regions is None else regions
    reach = [r for r in lr.regions if r.label.get("reachable")]
    lut = np.full(len(lr.regions) + 1, -1, dtype=np.int64)
    out = []
    for n, r in enumerate(reach):
        lut[r.id] = n
        lab = r.label
        out.append(BasicRegion(
            id=n, aspect=int(lab["sp_sign"]), dkp=int(lab["dkp"]),
            dkp_in_aspect=int(lab["dkp_in_aspect"]), measure=r.measure, leaves=r.leaves,
            point=r.point, bbox=r.bbox, parts=[r.id]))
    region_of_leaf = lut[np.where(lr.component >= 0, lr.component, len(lr.regions))]
    return region_of_leaf, out


def count_w_aspects(m: Map) -> tuple[int, int]:
    """(W-aspects, unresolved pieces of W-aspects) of :func:`octree.regions.w_aspects`."""
    wa = w_aspects(m)
    return len(wa.regions), len(wa.unresolved)


def region_w_aspects(m: Map, region_of_leaf, regions, graph) -> list:
    """The W-aspect (component id of :func:`octree.regions.w_aspects`) of each
    basic region: the one holding most of its leaves, or, for a region none of
    whose leaves has its det A sign proved, the one of its sign holding most
    of the leaves next to it; None when there is none."""
    wa = w_aspects(m)
    comp, aspects = wa.component, wa.regions
    sign = np.array([a.label["sp_sign"] for a in aspects] + [0])
    src, nb = graph
    out = []
    for r in regions:
        own = region_of_leaf == r.id
        c = comp[own & (comp >= 0)]
        if not c.size:
            e = own[src] & (comp[nb] >= 0)
            c = comp[nb[e]]
            c = c[sign[c] == r.aspect]
        out.append(int(np.bincount(c).argmax()) if c.size else None)
    return out


def region_adjacency(m: Map, region_of_leaf, regions, graph, w_aspect_of=None):
    """Pairs of basic regions of one W-aspect that share an S_C arc.

    Two regions are adjacent when one boundary leaf, or two adjacent boundary
    leaves, touch both (the finest boundary layer between them is one or two
    leaves thick). A boundary leaf is one of no basic region that is not
    unreachable throughout (by proof or by every sample): two regions that
    only touch one unreachable leaf, or the unreachable set, are apart. With
    ``w_aspect_of`` (:func:`region_w_aspects`) the two must lie in one W-aspect:
    two W-aspects of one sign of det A can touch at a point where S_P crosses
    itself (the 3-RPR's S_P at phi = 0 is two crossing lines), and regions
    meeting there share no S_C arc.
    """
    src, nb = graph
    L = m.n_leaves
    R = len(regions)
    reg = region_of_leaf
    bnd = (reg < 0) & (sampled_label(m) != 0)
    e = bnd[src] & (reg[nb] >= 0)
    B = coo_matrix((np.ones(int(e.sum())), (src[e], reg[nb[e]])), shape=(L, R)).tocsr()
    bb = bnd[src] & bnd[nb]
    A = coo_matrix((np.ones(int(bb.sum())), (src[bb], nb[bb])), shape=(L, L)).tocsr()
    B2 = ((B + A @ B) > 0).astype(np.float64)
    touch = (B2.T @ B2).toarray()
    direct = (reg[src] >= 0) & (reg[nb] >= 0) & (reg[src] != reg[nb])
    for i, j in zip(reg[src[direct]], reg[nb[direct]]):
        touch[i, j] = touch[j, i] = 1
    wa = w_aspect_of or [None] * R
    pairs = []
    for i in range(R):
        for j in range(i + 1, R):
            if touch[i, j] > 0 and regions[i].aspect == regions[j].aspect \
                    and (wa[i] is None or wa[j] is None or wa[i] == wa[j]):
                pairs.append((i, j))
    return pairs


def _region_leaves(m: Map, region_of_leaf, ids):
    """Leaves of basic regions ``ids`` to sample: the uniform ones, or, where
    none is (a region made of boundary leaves whose sampled labels agree), all
    of them. Returns (indices, proved)."""
    members = np.isin(region_of_leaf, list(ids))
    idx = np.flatnonzero(members & (m.label >= 0))
    if idx.size:
        return idx, True
    return np.flatnonzero(members), False


def _sample_poses(m: Map, idx, n, rng):
    """``n`` poses drawn uniformly in distinct leaves of ``idx`` (full coordinates)."""
    lo, hi = m.box_bounds()
    pick = rng.choice(idx, min(n, idx.size), replace=False)
    P = np.tile(m.region.fixed, (pick.size, 1))
    P[:, m.region.axis_index] = rng.uniform(lo[pick], hi[pick])
    return P


def _same_label(codes, region) -> np.ndarray:
    """Do workspace label codes carry a basic region's label?"""
    f = fields(WORKSPACE, codes)
    return (f["reachable"] & (f["sp_sign"] == region.aspect) & (f["dkp"] == region.dkp)
            & (f["dkp_in_aspect"] == region.dkp_in_aspect))


def _locate_by_label(m: Map, region_of_leaf, regions, kin, X, leaf, csr):
    """Basic region of poses lying in leaves not proved uniform, or -1: the one
    region, among the leaf's and its neighbours' regions, whose label is the
    pose's own (float) label; -1 when none or several qualify."""
    codes = kin.point_labels(X)
    out = np.full(len(X), -1, dtype=np.int64)
    for k in range(len(X)):
        if leaf[k] < 0:
            continue
        near = np.append(csr.indices[csr.indptr[leaf[k]]:csr.indptr[leaf[k] + 1]], leaf[k])
        cand = {int(r) for r in region_of_leaf[near] if r >= 0
                and _same_label(codes[k:k + 1], regions[r])[0]}
        if len(cand) == 1:
            out[k] = cand.pop()
    return out


def _partner(seen, evidence, region, rid, q, pose, other, **extra):
    """Count partner region ``rid`` of basic region ``region`` and keep one piece
    of evidence per pair (the joint point, the pose and the other DKP solution)."""
    seen[rid] = seen.get(rid, 0) + 1
    if (region, rid) not in {(e["region"], e["partner"]) for e in evidence}:
        evidence.append({"region": region, "partner": rid,
                         "joint_point": [float(v) for v in q],
                         "pose": [float(v) for v in pose],
                         "other_pose": [float(v) for v in other], **extra})


def overlap_evidence(m: Map, region_of_leaf, regions, samples: int = 48, seed: int = 0,
                     kin=None, graph=None):
    """Partners of each basic region from the DKP of sampled poses (module notes).

    A partner solution is located in a leaf proved uniform. Only when none of
    a region's partner solutions falls in such a leaf (a coarse map, where
    most leaves are boundary leaves) are they located by label: in the leaf's
    or a neighbour's basic region whose label is the solution's own; such
    evidence says ``"located": "by label"``.

    Returns
    -------
    (evidence, partners, notes, outside, unlocated, unread): one evidence dict
    per (region, partner) pair found, the partner ids of each region,
    consistency notes, the number of in-aspect, in-mode DKP solutions of the
    samples that lie outside the map's slice, the number of those in the slice
    that were not located, and the regions whose partner solutions lie in the
    slice but none of which was located (their overlaps are unknown).
    """
    kin = kin or kinematics(m)
    rng = np.random.default_rng(seed)
    width = _widths(m, kin)
    evidence, partners, notes = [], {}, []
    outside = unlocated = 0
    unread, unproved = [], []
    csr = None
    for br in regions:
        idx, proved = _region_leaves(m, region_of_leaf, [br.id])
        if idx.size == 0:
            partners[br.id] = []
            continue
        if not proved:
            unproved.append(br.id)
        P = _sample_poses(m, idx, samples, rng)
        q, ok = kin.ik(P)
        count, poses, sign, inmode = kin.dkp(q[ok])
        P = P[ok]
        Q = q[ok]
        seen = {}
        bad_count = 0
        left = 0
        pending = []
        for i in range(P.shape[0]):
            if count[i] != br.dkp:
                bad_count += 1
            sols = poses[i, :count[i]]
            if sols.shape[0] == 0:
                continue
            dist = _pose_distance(kin, sols, P[i], width)
            self_j = int(np.argmin(dist))
            if dist[self_j] > SELF_TOLERANCE:
                bad_count += 1      # the DKP did not return the sample itself
                continue
            keep = np.ones(sols.shape[0], dtype=bool)
            keep[self_j] = False
            if not keep.any():
                continue
            same_mask = keep & inmode[i, :count[i]] & (sign[i, :count[i]] == br.aspect)
            same = sols[same_mask]
            if same.shape[0] != br.dkp_in_aspect - 1:
                bad_count += 1
            if same.shape[0] == 0:
                continue
            here = in_slice(m, kin, same)
            left += int((~here).sum())
            same = same[here]
            if same.shape[0] == 0:
                continue
            leaf = locate(m, same)
            # only leaves whose label is proved uniform locate a solution: a
            # boundary leaf joined to a region by its samples may straddle S_C
            where = np.where((leaf >= 0) & (m.label[leaf] >= 0), region_of_leaf[leaf], -1)
            for k, rid in enumerate(where):
                if rid < 0:
                    pending.append((i, same[k], leaf[k]))
                    continue  # the other solution lies in a boundary leaf
                _partner(seen, evidence, br.id, int(rid), Q[i], P[i], same[k])
        if pending and not seen:
            if csr is None:
                src, nb = graph if graph is not None else leaf_graph(m)
                csr = coo_matrix((np.ones(src.size), (src, nb)),
                                 shape=(m.n_leaves, m.n_leaves)).tocsr()
            X = np.array([p[1] for p in pending])
            rid2 = _locate_by_label(m, region_of_leaf, regions, kin, X,
                                    np.array([p[2] for p in pending]), csr)
            for (i, x, _), rid in zip(pending, rid2):
                if rid < 0:
                    continue
                _partner(seen, evidence, br.id, int(rid), Q[i], P[i], x, located="by label")
            unlocated += int((rid2 < 0).sum())
            if not seen:
                unread.append(br.id)
                notes.append(f"basic region {br.id}: none of its {len(pending)} in-aspect "
                             "DKP solutions in the map was located (boundary leaves): its "
                             "overlaps are unknown, and so are the uniqueness domains "
                             "holding it")
        else:
            unlocated += len(pending)
        partners[br.id] = sorted(seen)
        outside += left
        if len(seen) > br.dkp_in_aspect - 1:
            notes.append(f"basic region {br.id}: in-aspect DKP partners found in "
                         f"{sorted(seen)} (expected one region per partner solution); "
                         "the map may be too coarse there")
        if bad_count:
            notes.append(f"basic region {br.id}: {bad_count} of {P.shape[0]} samples "
                         "disagree with its label (samples near a boundary)")
        for e in evidence:
            if e["region"] == br.id:
                e["samples_agreeing"] = seen.get(e["partner"], 0)
                e["samples"] = int(P.shape[0])
    if unproved:
        notes.append(f"basic regions {unproved}: no leaf of them is proved uniform; their "
                     "samples are drawn from leaves whose sampled labels agree")
    return evidence, partners, notes, outside, unlocated, unread


def _maximal_connected_sets(nodes, adj, conflict):
    """Maximal sets of ``nodes``, connected through ``adj`` and free of
    ``conflict`` pairs.

    Every connected set is grown once from its smallest node, adding one
    neighbour at a time (Wernicke's ESU enumeration); a branch stops at the
    first conflict, since every larger set holding it has the conflict too.
    Sets are bit masks over ``nodes``.
    """
    pos = {v: k for k, v in enumerate(nodes)}
    nbr = [0] * len(nodes)
    bad = [0] * len(nodes)
    for v in nodes:
        for u in adj[v]:
            if u in pos:
                nbr[pos[v]] |= 1 << pos[u]
        for u in nodes:
            if (v, u) in conflict or (u, v) in conflict:
                bad[pos[v]] |= 1 << pos[u]
    found = []

    def grow(s, ext, around, v):
        found.append(s)
        if len(found) > MAX_SETS:
            raise ValueError(f"over {MAX_SETS} connected sets of basic regions in one "
                             "aspect: too many to enumerate their unions; use a coarser map")
        while ext:
            w = ext & -ext
            ext ^= w
            k = w.bit_length() - 1
            if bad[k] & s:
                continue
            new = nbr[k] & ~(s | around) & ~((1 << (v + 1)) - 1)
            grow(s | w, ext | new, around | nbr[k], v)

    for v in range(len(nodes)):
        grow(1 << v, nbr[v] & ~((1 << (v + 1)) - 1), nbr[v] | (1 << v), v)
    found.sort(key=lambda s: -bin(s).count("1"))
    maximal = []
    for s in found:
        if not any(s & t == s for t in maximal):
            maximal.append(s)
    return [{nodes[k] for k in range(len(nodes)) if s >> k & 1} for s in maximal]


def uniqueness_domains(regions, adjacency, partners):
    """Maximal connected unions of basic regions of one aspect with disjoint images."""
    adj = {r.id: set() for r in regions}
    for i, j in adjacency:
        adj[i].add(j)
        adj[j].add(i)
    conflict = {(i, j) for i, ps in partners.items() for j in ps}
    out = []
    for aspect in sorted({r.aspect for r in regions}, reverse=True):
        nodes = [r.id for r in regions if r.aspect == aspect
                 and (r.id, r.id) not in conflict]
        for s in _maximal_connected_sets(nodes, adj, conflict):
            out.append({"aspect": aspect, "basic_regions": sorted(s),
                        "separating_surfaces": [list(p) for p in adjacency
                                                if p[0] in s and p[1] in s]})
    by = {r.id: r for r in regions}
    for n, d in enumerate(sorted(out, key=lambda d: (-d["aspect"], d["basic_regions"]))):
        d["id"] = n
        d["measure"] = float(sum(by[i].measure for i in d["basic_regions"]))
    return sorted(out, key=lambda d: d["id"])


def joint_images(m: Map, region_of_leaf, domain, samples: int = 400, seed: int = 1,
                 kin=None):
    """Bounding boxes of a uniqueness domain's image in each working mode the
    analysis holds for (``kin.covered_modes``, in that order)."""
    kin = kin or kinematics(m)
    rng = np.random.default_rng(seed)
    idx, _ = _region_leaves(m, region_of_leaf, domain["basic_regions"])
    P = _sample_poses(m, idx, samples, rng)
    out = []
    for mode in kin.covered_modes:
        q, ok = kin.ik(P, mode)
        q = q[ok]
        box = {"mode": list(kin.mode_names[mode])}
        for j, name in enumerate(kin.joint_names):
            box[name] = [float(q[:, j].min()), float(q[:, j].max())] if q.size else []
        out.append(box)
    return out


def analyze_map(m: Map, *, samples: int = 48) -> Analysis:
    """Basic regions, overlaps and uniqueness domains of a workspace map (of
    the RPR-2PRR or of any mechanism, module notes)."""
    kin = kinematics(m)
    graph = leaf_graph(m)
    lr = label_regions(m)
    region_of_leaf, regions = basic_regions(m, lr)
    w_aspect_of = region_w_aspects(m, region_of_leaf, regions, graph)
    adjacency = region_adjacency(m, region_of_leaf, regions, graph, w_aspect_of)
    evidence, partners, notes, outside, unlocated, unread = overlap_evidence(
        m, region_of_leaf, regions, samples, kin=kin, graph=graph)
    domains = uniqueness_domains(regions, adjacency, partners)
    for d in domains:
        d["joint_images"] = joint_images(m, region_of_leaf, d, kin=kin)
    selfish = [r.id for r in regions if r.id in partners.get(r.id, [])]
    if selfish:
        notes.append(f"basic regions {selfish} overlap themselves: no union of whole "
                     "basic regions holding them is a uniqueness domain")
    if outside:
        notes.append(f"{outside} in-aspect DKP solutions of the samples lie outside the "
                     f"slice {m.region.slice_text}: the overlaps are those within the slice")
    n_asp, n_open = count_w_aspects(m)
    if lr.unresolved:
        notes.append(f"{len(lr.unresolved)} pieces of label regions are unresolved (their "
                     "join to a region of their label was neither proved nor excluded within "
                     "the budget of octree.joins); they belong to no basic region")
    return Analysis(map=m, region_of_leaf=region_of_leaf, regions=regions,
                    adjacency=adjacency, overlaps=evidence, partners=partners,
                    domains=domains, w_aspects=n_asp, notes=notes,
                    w_aspects_unresolved=n_open, unresolved=lr.unresolved,
                    outside_slice=outside,
                    unlocated=unlocated, unread=unread, w_aspect_of=w_aspect_of,
                    kinematics=kin)


def region_at(an: Analysis, X) -> np.ndarray:
    """Basic region of each pose (N, 3), -1 where there is none.

    A pose in a uniform leaf takes that leaf's region. A pose in a boundary
    leaf takes the region of the nearest uniform leaf that carries its own
    (point) label: basic regions with one label are apart, so near the pose
    that leaf is in the pose's region as soon as the map resolves it.
    """
    m = an.map
    kin = an.kinematics or kinematics(m)
    X = np.atleast_2d(np.asarray(X, dtype=np.float64))
    leaf = locate(m, X)
    out = np.where((leaf >= 0) & (m.label[leaf] >= 0), an.region_of_leaf[leaf], -1)
    todo = np.flatnonzero(out < 0)
    if todo.size:
        codes = kin.point_labels(X[todo])
        lo, hi = m.box_bounds()
        ax = m.region.axis_index
        for i, code in zip(todo, codes):
            cand = np.flatnonzero((m.label == code) & (an.region_of_leaf >= 0))
            if cand.size == 0:
                continue
            p = X[i, ax]
            gap = np.maximum(0, np.maximum(lo[cand] - p, p - hi[cand]))
            out[i] = an.region_of_leaf[cand[np.argmin((gap ** 2).sum(1))]]
    return out


def preimages_in(an: Analysis, domain_id: int, q, mode=(1, 1)) -> np.ndarray:
    """Number of DKP solutions of joint points ``q`` inside a domain.

    For the RPR-2PRR the solutions are those of every mode (``mode`` is
    accepted for the record: the DKP solutions of a joint point do not depend
    on it); for another mechanism those in the analysis' working mode.
    Solutions in boundary leaves are not counted; the second return value
    says how many solutions with the domain's sign of det A fell in such
    leaves (those might belong to the domain).
    """
    kin = an.kinematics or kinematics(an.map)
    regs = set(an.domains[domain_id]["basic_regions"])
    aspect = an.domains[domain_id]["aspect"]
    count, poses, sign, inmode = kin.dkp(q)
    inside = np.zeros(len(count), dtype=np.int64)
    unknown = np.zeros(len(count), dtype=np.int64)
    for i in range(len(count)):
        use = inmode[i, :count[i]]
        sols = poses[i, :count[i]][use]
        if sols.shape[0] == 0:
            continue
        # a DKP solution of q in this mode is a pose whose IK in the mode is q
        here = in_slice(an.map, kin, sols)
        leaf = np.where(here, locate(an.map, sols), -1)
        rid = np.where((leaf >= 0) & (an.map.label[leaf] >= 0), an.region_of_leaf[leaf], -1)
        inside[i] = sum(int(r) in regs for r in rid)
        # a solution in a boundary leaf is unknown only if it has the domain's aspect
        other = sign[i, :count[i]][use] != aspect
        unknown[i] = int(((rid < 0) & here & ~other).sum())
    return inside, unknown


def basic_components(an: Analysis, mode=(1, 1), depth: int = 9) -> list[dict]:
    """The basic components (II.E) of a workspace slice's basic regions, in one mode.

    The joint slice holding the images of the slice ``y = v`` in ``mode`` is
    ``alpha2 = asin(v / l2)`` (``pi -`` that for ``cos alpha2 < 0``). Each
    uniform leaf of a map of it with the mode's sign of ``sin alpha3`` is
    labelled by the set of basic regions that hold its DKP solutions (the
    solutions are located in the workspace map). The image of a basic region
    is the union of the leaves whose set holds it: its measure, its number of
    connected pieces, and the other basic regions whose images meet it (the
    overlap relation seen from the joint side).

    Returns one dict per basic region; an empty list for a 3D analysis and
    for a mechanism other than the RPR-2PRR (this joint slice is the RPR-2PRR's).
    """
    m = an.map
    if m.region.slice_name != "y" or not isinstance(an.kinematics or kinematics(m),
                                                     PaperKinematics):
        return []
    y = m.region.slice_value
    a2 = math.asin(y / m.geom.l2)
    if mode[0] < 0:
        a2 = math.pi - a2
    jm = build_map("joint", f"alpha2={a2!r}", geom=m.geom, depth=depth)
    f = fields(1, np.maximum(jm.label, 0))
    use = (jm.label >= 0) & (f["dkp"] > 0) & (f["s3"] == mode[1])
    idx = np.flatnonzero(use)
    q = jm.centres()
    Q = np.tile(jm.region.fixed, (idx.size, 1))
    Q[:, jm.region.axis_index] = q[idx]
    count, poses = dkp(Q, geom=m.geom)
    key = np.zeros(jm.n_leaves, dtype=np.int64)
    flat = poses.reshape(-1, 3)
    valid = np.isfinite(flat[:, 0])
    reg = np.full(flat.shape[0], -1, dtype=np.int64)
    if valid.any():
        leaf = locate(m, flat[valid])
        reg[valid] = np.where((leaf >= 0) & (m.label[leaf] >= 0), an.region_of_leaf[leaf], -1)
    reg = reg.reshape(poses.shape[:2])
    for j in range(4):
        r = reg[:, j]
        ok = r >= 0
        key[idx[ok]] |= np.int64(1) << r[ok]
    meas = jm.measures()
    out = []
    for br in an.regions:
        bit = np.int64(1) << br.id
        has = (key & bit) != 0
        _, comps = components(jm, np.where(has, 0, -1), lambda k: {})
        others = sorted({int(o) for o in range(len(an.regions)) if o != br.id
                         and np.any(has & ((key & (np.int64(1) << o)) != 0))
                         and an.regions[o].aspect == br.aspect})
        total = float(meas[has].sum())
        # pieces cut off by unlocated solutions (in boundary leaves) are fragments
        pieces = sum(1 for c in comps if c.measure >= IMAGE_FRAGMENT * total)
        out.append({"basic_region": br.id, "mode": list(mode), "joint_slice": f"alpha2={a2!r}",
                    "image_measure": total, "image_pieces": pieces,
                    "images_meet": others})
    return out

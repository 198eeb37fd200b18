"""Trajectories in a workspace slice and their joint images (paper IV.F, Fig. 10).

:func:`analyze_trajectory` follows a polyline of poses ``(x, phi)`` in a slice
``y = y0``: which aspects, basic regions and uniqueness domains it visits
(:mod:`octree.domains`), every S_P and S_C crossing with a certified
enclosure (:func:`certify.paths.certify_path`), its joint image in each
working mode, and the angle the image sweeps around each cusp point of the
corresponding joint slice (``alpha2 = asin(y0 / l2)``, or ``pi -`` that for
``cos alpha2 < 0``; the cusps' (rho1, alpha3) are the same in both, since
the cusp system depends on y only).

The swept angle is the total change of ``atan2(alpha3 - alpha3_c,
rho1 - rho1_c)`` along the image, in degrees, in the raw (rho1, alpha3)
coordinates of the paper's joint plots; for an open path it depends on those
coordinates' scales, for a closed one it is 360 times the winding number.
"""
from __future__ import annotations

import numpy as np

from certify.angles import wrap_angle
from certify.cusps import find_cusps
from certify.errors import InputError
from certify.expressions import parse_value, split_slice
from certify.geometry import Geometry
from certify.paths import certify_path

from .domains import analyze_map, region_at
from .maps import locate
from .model import MODES, ik
from .subdivision import build_map

#: the path of the paper's Fig. 10, (x, phi) in the slice y = 1/2
FIG10_PATH = "-1,1; 0,0.5; 1,-1; 0.5,-2"


def parse_path(text: str) -> np.ndarray:
    """Read ``"x,phi; x,phi; ..."`` (numbers or expressions such as ``pi/2``)."""
    pts = []
    for part in text.split(";"):
        if not part.strip():
            continue
        vals = [v for v in part.split(",")]
        if len(vals) != 2:
            raise InputError(f"path point {part.strip()!r} must be 'x,phi'")
        pts.append([parse_value(v) for v in vals])
    if len(pts) < 2:
        raise InputError("a path needs at least two points 'x,phi; x,phi'")
    return np.array(pts)


def check_path(points, slice_text: str = "y=0.5", geom: Geometry | None = None) -> np.ndarray:
    """The path's points, refused (InputError) unless finite and inside the slice's domain.

    The domain is the workspace box of :func:`octree.spaces.make_region`; phi
    is periodic, so any value is taken modulo 2 pi, but a point beyond the
    bounds of x lies outside every map and every proof of the path.
    """
    from .spaces import make_region
    P = parse_path(points) if isinstance(points, str) else np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[1] != 2 or P.shape[0] < 2:
        raise InputError("a path needs at least two points 'x,phi; x,phi'")
    if not np.isfinite(P).all():
        raise InputError("the path's coordinates must be finite numbers")
    region = make_region("workspace", slice_text, geom or Geometry())
    for d, name in enumerate(region.axes):
        if region.periodic[d]:
            continue
        lo, hi = region.lo[d], region.hi[d]
        bad = np.flatnonzero((P[:, d] < lo) | (P[:, d] > hi))
        if bad.size:
            i = int(bad[0])
            raise InputError(f"path point {i + 1} ({P[i, 0]:g},{P[i, 1]:g}) lies outside the "
                             f"workspace: {name} must lie in [{lo:g}, {hi:g}] "
                             f"({', '.join(a for a, p in zip(region.axes, region.periodic) if p)}"
                             " is periodic)")
    return P


def _slice_y(slice_text: str) -> tuple[str, float]:
    name, expr = split_slice(slice_text) if slice_text and "=" in slice_text else ("", "")
    if name != "y":
        raise InputError("a trajectory lives in a workspace slice y=VALUE, e.g. --slice y=0.5")
    return expr, parse_value(expr)


def sample_path(P: np.ndarray, per_segment: int = 400):
    """Dense samples (x, phi) of a polyline and their segment parameter."""
    out, seg = [], []
    for i in range(P.shape[0] - 1):
        s = np.linspace(0, 1, per_segment, endpoint=(i == P.shape[0] - 2))
        out.append((1 - s)[:, None] * P[i] + s[:, None] * P[i + 1])
        seg.append(i + s)
    return np.concatenate(out), np.concatenate(seg)


def swept_angle(rho1, alpha3, centre) -> float:
    """Total angle (degrees) swept by a curve around a point of the (rho1, alpha3) plane."""
    ang = np.arctan2(alpha3 - centre[1], rho1 - centre[0])
    d = np.diff(ang)
    d = wrap_angle(d)
    return float(np.degrees(d.sum()))


def runs(values):
    """Run-length list of the non-negative values of a sequence."""
    out = []
    for v in values:
        if v < 0:
            continue
        if not out or out[-1] != v:
            out.append(int(v))
    return out


def analyze_trajectory(points, slice_text: str = "y=0.5", geom: Geometry | None = None, *,
                       analysis=None, depth: int = 10, per_segment: int = 400) -> dict:
    """Everything the paper's Fig. 10 says of a path, computed (module notes).

    Parameters
    ----------
    points : (N, 2) array-like of (x, phi), or a ``"x,phi; ..."`` string
    slice_text : ``"y=VALUE"``
    analysis : octree.domains.Analysis, optional
        Of a map of the same slice; built at ``depth`` otherwise.

    Returns
    -------
    dict with ``sp_crossings``, ``sc_crossings``, ``domains`` (the basic
    regions visited in order, with their uniqueness domains), ``aspects``,
    ``swept_angles``, ``joins_uniqueness_domains``, ``reasons``, the proof's
    ``certified``, ``reachable``, ``undecided`` and ``reach_undecided`` pieces
    and ``budget_exhausted`` (:func:`certify.paths.certify_path`), and
    ``ends_located_in``: the ends' regions are read from the fast map, not
    proved.
    """
    geom = geom or Geometry()
    expr, y = _slice_y(slice_text)
    P = check_path(points, slice_text, geom)
    if analysis is None:
        analysis = analyze_map(build_map("workspace", slice_text, geom=geom, depth=depth))
    an = analysis
    m = an.map
    cert = certify_path(P, slice_text, geom)
    S, spar = sample_path(P, per_segment)
    X = np.column_stack([S[:, 0], np.full(len(S), y), S[:, 1]])
    leaf = locate(m, X)
    reg = np.where((leaf >= 0) & (m.label[leaf] >= 0), an.region_of_leaf[leaf], -1)
    # the ends: in a boundary leaf, the nearest leaf with the end's own label
    reg[0], reg[-1] = region_at(an, X[[0, -1]])
    seq = runs(reg)
    by = {r.id: r for r in an.regions}
    visited = [{"basic_region": r, "aspect": by[r].aspect, "dkp": by[r].dkp,
                "uniqueness_domains": an.domain_of(r)} for r in seq]
    aspects = []
    for v in visited:
        if not aspects or aspects[-1] != v["aspect"]:
            aspects.append(v["aspect"])
    # joint images and swept angles
    cusps = find_cusps(f"alpha2=asin(({expr})/({geom.l2!r}))", geom)
    centres = [(0.5 * sum(c["rho1"]), 0.5 * sum(c["alpha3"])) for c in cusps["cusps"]]
    images, swept = [], []
    for mode in MODES:
        q, ok = ik(X, mode=mode, geom=geom)
        a3 = np.unwrap(q[:, 2])
        images.append({"mode": list(mode), "rho1": q[:, 0].tolist(), "alpha3": a3.tolist(),
                       "alpha2": float(q[0, 1])})
        # where the path leaves this mode's reachable set its image is undefined
        # (ik gives NaN): the angle swept is then undefined too, reported as None
        whole = bool(np.isfinite(q).all())
        for k, c in enumerate(centres):
            if np.sign(c[1]) != mode[1]:
                continue   # a cusp with sin alpha3 of the other sign is in another mode
            swept.append({"cusp": {"rho1": c[0], "alpha3": c[1], "index": k},
                          "mode": list(mode),
                          "degrees": swept_angle(q[:, 0], a3, c) if whole else None,
                          **({} if whole else {"why": "the path leaves the reachable "
                                               "workspace, so its joint image is not a "
                                               "curve"})})
    reasons = []
    ok_path = cert["certified"] and cert["reachable"]
    if not cert["reachable"]:
        reasons.append("the path leaves the reachable workspace (a serial singularity)")
    if not cert["certified"]:
        why = ("the proof's budget ran out, e.g. a path lying on S_P or S_C"
               if cert["budget_exhausted"] else "a tangency or a vertex on S_P or S_C")
        reasons.append(f"{len(cert['undecided'])} pieces of the path are undecided ({why})")
    if cert["sp_crossings"]:
        reasons.append(f"the path crosses S_P {len(cert['sp_crossings'])} times "
                       "(parallel singularities)")
    elif cert["certified"]:
        reasons.append("S_P keeps one sign on the whole path (proved): no parallel singularity")
    else:
        reasons.append("no S_P crossing was found, but the undecided pieces may hold one")
    start = visited[0] if visited else None
    end = visited[-1] if visited else None
    joins = False
    if start and end:
        us, ue = set(start["uniqueness_domains"]), set(end["uniqueness_domains"])
        if start["aspect"] != end["aspect"]:
            reasons.append("start and end lie in different W-aspects")
        elif not us or not ue:
            reasons.append("an end lies in no uniqueness domain")
        elif us & ue:
            reasons.append(f"start and end share uniqueness domain(s) {sorted(us & ue)}")
        else:
            reasons.append(f"start in uniqueness domain(s) {sorted(us)}, end in {sorted(ue)}, "
                           "none holding both")
            joins = ok_path and not cert["sp_crossings"]
    # the crossings and signs along the path are proved; which basic region and
    # uniqueness domain each end lies in is read from the fast map's leaves
    reasons.append("the ends' basic regions and uniqueness domains are located in the fast "
                   "(uncertified) map")
    return {"slice": slice_text, "points": P.tolist(),
            "sp_crossings": cert["sp_crossings"], "sc_crossings": cert["sc_crossings"],
            "certified": cert["certified"], "reachable": cert["reachable"],
            "undecided": cert["undecided"], "reach_undecided": cert["reach_undecided"],
            "budget_exhausted": cert["budget_exhausted"], "ends_located_in": "fast map",
            "domains": visited, "aspects": aspects, "cusps": cusps["cusps"],
            "swept_angles": swept, "joins_uniqueness_domains": bool(joins),
            "reasons": reasons, "_images": images, "_samples": S.tolist()}

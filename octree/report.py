"""``udom analyze``: the paper's analysis end to end, and its claims beside ours.

Every number in the ``paper`` table is computed here from a map, the
certifier or the DKP; the paper's figure is quoted beside it with the reason
for any difference. :func:`analyze_mechanism` gives the same analysis (W-aspects,
basic regions, adjacency, overlaps, uniqueness domains per working mode) for
any mechanism of :mod:`certify.mechanism`, in its 2D workspace or a 2D slice
of a 3-DOF workspace (:mod:`octree.domains`, "Any mechanism").
"""
from __future__ import annotations

import time
from dataclasses import replace

from certify.cusps import find_cusps
from certify.errors import InputError
from certify.expressions import split_slice
from certify.geometry import PAPER_JOINT_SLICE, Geometry

from .domains import analyze_map, basic_components, shared_modes
from .model import MODES
from .regions import label_regions
from .subdivision import build_map
from .trajectory import FIG10_PATH, analyze_trajectory


def region_counts(m) -> dict:
    """Label regions, phi periodic and cut at phi = pi (joins proved, unresolved
    pieces apart: :func:`octree.regions.label_regions`)."""
    out = {}
    for name, periodic in (("periodic", m.region.periodic),
                           ("cut_at_pi", tuple(False for _ in m.region.periodic))):
        mm = replace(m, region=replace(m.region, periodic=periodic))
        lr = label_regions(mm)
        out[name] = {"reachable": sum(1 for r in lr.regions if r.label.get("reachable")),
                     "unreachable": sum(1 for r in lr.regions if not r.label.get("reachable")),
                     "unresolved": len(lr.unresolved)}
    return out


def paper_table(an, counts, cusps, fig10, three_d: bool) -> list[dict]:
    """The claims of docs/model.md's list, the paper's figure and ours."""
    rows = []

    def row(claim, paper, ours, agree, why):
        rows.append({"claim": claim, "paper": paper, "ours": ours, "agree": agree, "why": why})

    where = "3D workspace" if three_d else f"slice {an.map.region.slice_text}"
    row(f"W-aspects per working mode ({where})", 2, an.w_aspects, an.w_aspects == 2,
        "components of the reachable set with one sign of det A = 2 S_P")
    row("generalized aspects", "2x4", f"{an.w_aspects}x{len(MODES)}", an.w_aspects == 2,
        "S_P does not depend on the working mode (verify-paper), so every W-aspect "
        "exists in each of the 4 modes")
    nc = len(cusps["cusps"])
    row("cusp points in alpha2 = asin(1/6)", 4, nc,
        nc == 4 and cusps["excluded_elsewhere"],
        "certified by Krawczyk, boxes < 1e-9, no other cusp in the slice")
    if not three_d:
        p, c = counts["periodic"], counts["cut_at_pi"]
        row('"10 regions" (Fig. 8)', 10,
            f"{p['reachable']} reachable regions with phi periodic ({p['unreachable']} "
            f"unreachable); {c['reachable']} reachable ({c['unreachable']} unreachable) "
            "when cut at phi = pi", False,
            "the paper's tan-half substitution cuts the slice at phi = pi, which splits "
            f"regions crossing it: {p['reachable']} -> {c['reachable']}; the one region "
            "still missing is not explained by the cut, a tangency or our resolution "
            "(the count is the same at every depth from 8 to 18, the pieces cut off at the "
            "cusp projections joined by proved chains of finer boxes, octree.joins); the "
            "paper does not list its 10 regions")
    nd = len(an.domains)
    row("uniqueness domains per working mode (Fig. 9)", 4, nd, nd == 4,
        "maximal connected unions of basic regions of one aspect with disjoint images; "
        "the same workspace sets in every mode (model fact 4)")
    if fig10 is not None:
        row("Fig. 10 path joins two uniqueness domains without a singularity", True,
            fig10["joins_uniqueness_domains"], fig10["joins_uniqueness_domains"],
            "; ".join(fig10["reasons"]))
        best = max(fig10["swept_angles"], key=lambda s: abs(s["degrees"]), default=None)
        if best is not None:
            row("Fig. 10 joint image encircles a cusp point", True,
                f"{abs(best['degrees']):.1f} degrees around cusp {best['cusp']['index']} "
                f"in mode {best['mode']}", abs(best["degrees"]) > 270,
                "an open path cannot wind a full 360 degrees; the image turns almost once "
                "around one cusp and little around the others")
    row("CAD cells per aspect (41, 411)", "41 / 411", "not computed", None,
        "cell counts belong to the paper's cylindrical decomposition, not to a box map")
    return rows


def analyze(slice_text: str | None = "y=0.5", *, depth: int | None = None,
            geom: Geometry | None = None, quiet: bool = True) -> dict:
    """Basic regions, uniqueness domains, cusps and the paper table."""
    geom = geom or Geometry()
    three_d = slice_text is None
    if not three_d and not slice_text.strip().startswith("y"):
        raise InputError("analyze works in the workspace: --slice y=VALUE, or no slice for 3D")
    depth = depth if depth is not None else (6 if three_d else 10)
    t0 = time.perf_counter()
    m = build_map("workspace", slice_text, geom=geom, depth=depth, quiet=quiet)
    an = analyze_map(m)
    counts = region_counts(m) if not three_d else None
    if three_d:
        cusp_slice = PAPER_JOINT_SLICE
    else:
        expr = split_slice(slice_text)[1]
        cusp_slice = f"alpha2=asin(({expr})/({geom.l2!r}))"
    cusps = find_cusps(cusp_slice, geom)
    paper_geom = geom == Geometry()
    fig10 = None
    if not three_d and paper_geom and abs(m.region.slice_value - 0.5) < 1e-15:
        fig10 = analyze_trajectory(FIG10_PATH, slice_text, geom, analysis=an)
    ref_cusps = cusps if cusp_slice == PAPER_JOINT_SLICE else find_cusps(PAPER_JOINT_SLICE, geom)
    per_mode = []
    for k, mode in enumerate(MODES):
        per_mode.append({"mode": list(mode), "domains": [
            {key: d[key] for key in ("id", "aspect", "basic_regions", "measure",
                                     "separating_surfaces")} | {"joint_image": d["joint_images"][k]}
            for d in an.domains]})
    components_by_mode = [] if three_d else [
        basic_components(an, mode, depth=max(6, depth - 1)) for mode in MODES]
    out = {"slice": slice_text, "depth": depth, "geometry": geom.as_dict(),
           "leaves": m.n_leaves, "w_aspects": an.w_aspects,
           "basic_regions": [r.as_dict() for r in an.regions],
           "adjacency": [list(p) for p in an.adjacency],
           "overlaps": an.overlaps,
           "uniqueness_domains": per_mode, "cusps": cusps,
           "basic_components": components_by_mode,
           "region_counts": counts, "notes": an.notes,
           "paper": paper_table(an, counts, ref_cusps, fig10, three_d) if paper_geom else [],
           "seconds": time.perf_counter() - t0}
    if fig10 is not None:
        out["fig10"] = {k: v for k, v in fig10.items() if not k.startswith("_")}
    return out


def text(out: dict) -> str:
    """The analysis as a few readable tables."""
    lines = [f"workspace {'3D' if out['slice'] is None else 'slice ' + out['slice']}, depth "
             f"{out['depth']}: {out['leaves']} leaves, {out['w_aspects']} W-aspects "
             f"({out['seconds']:.1f} s)", "basic regions:",
             f"{'id':>4} {'aspect':>6} {'dkp':>4} {'in asp':>6} {'measure':>10}  partners"]
    partners = {}
    for e in out["overlaps"]:
        partners.setdefault(e["region"], []).append(e["partner"])
    for r in out["basic_regions"]:
        lines.append(f"{r['id']:>4} {r['aspect']:>+6d} {r['dkp']:>4} {r['dkp_in_aspect']:>6} "
                     f"{r['measure']:>10.4g}  {sorted(set(partners.get(r['id'], [])))}")
    if out.get("basic_components"):
        lines.append("basic components (images in the joint slice, mode (1, 1)):")
        for c in out["basic_components"][0]:
            lines.append(f"  B{c['basic_region']}: measure {c['image_measure']:.4g} in "
                         f"{c['joint_slice']}, {c['image_pieces']} piece(s), meets the images "
                         f"of {c['images_meet']}")
    doms = out["uniqueness_domains"][0]["domains"]
    lines.append(f"uniqueness domains (the same in all {len(out['uniqueness_domains'])} "
                 f"working modes): {len(doms)}")
    for d in doms:
        lines.append(f"  U{d['id']}: aspect {d['aspect']:+d}, basic regions "
                     f"{d['basic_regions']}, measure {d['measure']:.4g}, separated by S_C "
                     f"arcs {d['separating_surfaces']}")
    c = out["cusps"]
    lines.append(f"cusps in {c['slice']}: {len(c['cusps'])} (others excluded: "
                 f"{c['excluded_elsewhere']})")
    if out["paper"]:
        lines.append("the paper's claims:")
        for r in out["paper"]:
            mark = {True: "agree", False: "DIFFER", None: "n/a"}[r["agree"]]
            lines.append(f"  [{mark}] {r['claim']}: paper {r['paper']}, ours {r['ours']}")
            if r["agree"] is not True:
                lines.append(f"          why: {r['why']}")
    for n in out["notes"]:
        lines.append(f"note: {n}")
    return "\n".join(lines)


# --- any mechanism -------------------------------------------------------------------
def _mode_entry(an, k: int, names, seconds: float) -> dict:
    """One working mode's analysis, in the keys of the RPR-2PRR's report."""
    kin = an.kinematics
    j = kin.covered_modes.index(k)
    in_aspect = an.w_aspect_of
    domains = [{key: d[key] for key in ("id", "aspect", "basic_regions", "measure",
                                        "separating_surfaces")}
               | {"joint_image": d["joint_images"][j],
                  "w_aspects": sorted({in_aspect[i] for i in d["basic_regions"]
                                       if in_aspect[i] is not None}),
                  # a region whose partner solutions were never located may
                  # overlap others of the domain
                  "established": not set(d["basic_regions"]) & set(an.unread)}
               for d in an.domains]
    return {"mode": list(names[k]), "mode_index": k, "map_mode": kin.mode,
            "leaves": an.map.n_leaves, "seconds": seconds,
            "w_aspects": an.w_aspects, "w_aspects_unresolved": an.w_aspects_unresolved,
            "basic_regions": [r.as_dict() | {"w_aspect": in_aspect[r.id]}
                              for r in an.regions],
            "adjacency": [list(p) for p in an.adjacency], "overlaps": an.overlaps,
            "outside_slice": an.outside_slice, "unlocated": an.unlocated,
            "overlaps_unknown": list(an.unread),
            "domains": domains, "notes": an.notes}


def analyze_mechanism(mech, slice_text: str | None = None, *, depth: int | None = None,
                      samples: int = 48, modes=None, quiet: bool = True) -> dict:
    """Basic regions and uniqueness domains of any mechanism, per working mode.

    The workspace of a 2-DOF mechanism (default depth 9), or a slice
    ``NAME=VALUE`` (depth 8; or the 3D workspace, depth 6, slowly) of a 3-DOF
    one, is mapped by :mod:`octree.generic` and
    analysed by :func:`octree.domains.analyze_map`: once when one analysis holds
    for every working mode (:func:`octree.domains.shared_modes`), else once per
    mode. ``modes``: the working modes to report (indices, default all).

    Returns the RPR-2PRR report's keys where they apply: ``uniqueness_domains``
    (one entry per working mode, ``{"mode", "domains"}``), and per mode in
    ``modes`` its map's ``w_aspects``, ``basic_regions`` (with the W-aspect
    holding each), ``adjacency``, ``overlaps``, ``notes``; with one shared map
    these are also given at the top level. ``cusps``, ``basic_components``,
    ``region_counts`` and ``paper`` belong to the RPR-2PRR's analysis (None or
    empty here).
    """
    from .generic import pipeline
    t0 = time.perf_counter()
    pipe = pipeline(mech)
    d = pipe.derivation
    region = pipe.region("workspace", slice_text)      # bad slices fail first
    if depth is None:
        # a 3-DOF mechanism's slice costs more per leaf (its DKP has degree 6 for
        # the 3-RPR): depth 8 there, whose counts the 3-RPR slices keep at depth 9
        depth = 6 if region.ndim == 3 else (9 if mech.dof == 2 else 8)
    names = [list(n) for n in d.mode_names]
    wanted = list(range(len(d.modes))) if modes is None else [int(k) for k in modes]
    for k in wanted:
        pipe.branches(k)                                # bad indices fail first
    shared = shared_modes(d)
    analyses = {}
    for k in ([wanted[0]] if shared else wanted):
        t = time.perf_counter()
        m = pipe.build_map("workspace", slice_text, depth=depth, mode=k, quiet=quiet)
        analyses[k] = (analyze_map(m, samples=samples), time.perf_counter() - t)
    per_mode = []
    for k in wanted:
        an, sec = analyses[wanted[0]] if shared else analyses[k]
        per_mode.append(_mode_entry(an, k, names, sec))
    out = {"mechanism": mech.name, "slice": slice_text, "depth": depth,
           "geometry": mech.geometry_dict(), "working_modes": names,
           "same_in_every_mode": shared,
           "uniqueness_domains": [{"mode": e["mode"], "domains": e["domains"]}
                                  for e in per_mode],
           "modes": per_mode, "cusps": None, "basic_components": [],
           "region_counts": None, "paper": []}
    if shared:
        first = per_mode[0]
        out.update({key: first[key] for key in ("leaves", "w_aspects", "w_aspects_unresolved",
                                                "basic_regions", "adjacency", "overlaps",
                                                "notes")})
    out["seconds"] = time.perf_counter() - t0
    return out


def text_mechanism(out: dict) -> str:
    """:func:`analyze_mechanism`'s result as a few readable tables."""
    where = "workspace" + (f" slice {out['slice']}" if out["slice"] else "")
    shared = out["same_in_every_mode"]
    lines = [f"{out['mechanism']} {where}, depth {out['depth']}, "
             f"{len(out['modes'])} of {len(out['working_modes'])} working mode(s) analysed "
             f"({'one analysis holds for every mode' if shared else 'one map per mode'}; "
             f"{out['seconds']:.1f} s)"]
    for e in out["modes"]:
        lines.append(f"working mode {e['mode_index']} {e['mode']}: {e['leaves']} leaves, "
                     f"{e['w_aspects']} W-aspects ({e['w_aspects_unresolved']} unresolved), "
                     f"{len(e['basic_regions'])} basic regions, {len(e['domains'])} "
                     f"uniqueness domains ({e['seconds']:.1f} s)")
        if shared and e is not out["modes"][0]:
            lines.append("  (the same basic regions and domains as mode "
                         f"{out['modes'][0]['mode_index']}; joint images differ)")
            continue
        partners = {}
        for ev in e["overlaps"]:
            partners.setdefault(ev["region"], []).append(ev["partner"])
        lines.append(f"{'id':>6} {'aspect':>6} {'dkp':>4} {'in asp':>6} {'measure':>10} "
                     f"{'W-asp':>5}  partners")
        for r in e["basic_regions"]:
            wa = "-" if r["w_aspect"] is None else r["w_aspect"]
            lines.append(f"{r['id']:>6} {r['aspect']:>+6d} {r['dkp']:>4} "
                         f"{r['dkp_in_aspect']:>6} {r['measure']:>10.4g} {wa:>5}  "
                         f"{sorted(set(partners.get(r['id'], [])))}")
        for dm in e["domains"]:
            lines.append(f"  U{dm['id']}: aspect {dm['aspect']:+d}, basic regions "
                         f"{dm['basic_regions']} (W-aspects {dm['w_aspects']}), measure "
                         f"{dm['measure']:.4g}"
                         + ("" if dm["established"] else
                            " - NOT established: overlaps of some region unknown"))
        for n in e["notes"]:
            lines.append(f"  note: {n}")
    return "\n".join(lines)

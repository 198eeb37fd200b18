"""The ``udom`` command line.

``udom map workspace|joint [--slice y=0.5] [--depth N] [--geometry ...]
[-o FILE.npz] [--plot FILE.png] [--json] [--quiet]`` and
``udom regions FILE.npz [--json]``; ``udom certify FILE.npz [--refine]
[-o FILE.npz] [--json]`` (exit 1 if a leaf is contradicted); ``udom
verify-paper [--geometry ...] [--json]`` (exit 1 if a check fails); ``udom
cusps --slice alpha2=asin(1/6) [--json]``; ``udom analyze [--slice y=0.5]``,
``udom trajectory --slice y=0.5 --path "x,phi; ..."``, ``udom loop --slice
alpha2=asin(1/6)``. Bad input prints one line on stderr and exits with status 2.
"""
from __future__ import annotations

import argparse
import json
import sys
import time

from certify.errors import InputError
from certify.expressions import split_slice
from certify.geometry import PAPER_JOINT_SLICE


class _Parser(argparse.ArgumentParser):
    """One-line errors; an ``epilog`` may be a callable, evaluated only for ``--help``
    (``udom figures --help`` lists the figures without every command importing them)."""

    def error(self, message):
        # one line, no usage block: say what is wrong and where to look
        sys.stderr.write(f"udom: error: {message} (see 'udom --help')\n")
        sys.exit(2)

    def format_help(self):
        if callable(self.epilog):
            self.epilog = self.epilog()
        return super().format_help()


from .options import (add_geometry_option, add_json_option, add_mechanism_options,
                      add_plot_option, add_quiet_option, add_report_options)
from .outputs import FOLDER, MAP_FILE, PLOT_FILE, check_outputs


def _summary(m, seconds=None, quiet=True) -> dict:
    from ..regions import label_regions, numbered, q_aspects, w_aspects
    from ..subdivision import Steps
    from certify.boxes import WORKSPACE

    t0 = time.perf_counter()
    with Steps(2, quiet, "regions") as step:
        step("label regions, joins proved by local refinement")
        lr = label_regions(m)
        step("aspects")
        if m.region.space == WORKSPACE:
            wa = w_aspects(m)
            aspects, aspects_open, aspects_joins = wa.regions, wa.unresolved, wa.joins
        else:
            aspects = q_aspects(m, 1).regions + q_aspects(m, -1).regions
            aspects_open = None
    regs = lr.regions
    out = {"mechanism": "rpr2prr", "space": m.region.space_name,
           "axes": list(m.region.axes),
           "slice": m.region.slice_text, "geometry": m.geom.as_dict(),
           "depth": m.depth, "min_depth": m.min_depth, "leaves": m.n_leaves,
           "boundary_leaves": int(m.boundary.sum()),
           "boundary_measure": float(m.measures()[m.boundary].sum()),
           "seconds": m.seconds if seconds is None else seconds,
           "seconds_map": m.seconds,
           "seconds_regions": time.perf_counter() - t0,
           "regions": [r.as_dict() for r in regs],
           "unresolved": lr.unresolved, "joins": lr.joins}
    key = "w_aspects" if m.region.space == WORKSPACE else "q_aspects"
    out[key] = [r.as_dict() for r in aspects]
    if key == "q_aspects":
        out[key] = numbered(out[key])
    if aspects_open is not None:
        out["w_aspects_unresolved"] = aspects_open
        out["w_aspects_joins"] = aspects_joins
    return out, regs


def _announce(args, *kernels) -> None:
    """"compiling kernels (once)" on stderr when the Numba cache of these
    kernels (the entry kernels the command always calls: a module's
    ``MAP_KERNELS``, ``PROOF_KERNELS``, ...) is cold; see
    :func:`octree.subdivision.kernels_cold`."""
    from ..subdivision import announce_compile
    announce_compile(kernels, getattr(args, "quiet", False))


def _steps(args, total: int, desc: str):
    """Progress of a command's steps on a terminal (:class:`octree.subdivision.Steps`)."""
    from ..subdivision import Steps
    return Steps(total, getattr(args, "quiet", False), desc)


def _table(summary) -> str:
    where = (f"slice {summary['slice']}" if summary["slice"]
             else f"the whole {len(summary.get('axes', 'xyz'))}D space")
    lines = [f"{summary['space']} map, {where}, depth "
             f"{summary['depth']}: {summary['leaves']} leaves "
             f"({summary['boundary_leaves']} boundary, measure "
             f"{summary['boundary_measure']:.4g}) in {summary['seconds']:.2f} s",
             f"{'id':>4} {'measure':>10} {'leaves':>8}  label"]
    for r in summary["regions"]:
        lab = ", ".join(f"{k}={v}" for k, v in r["label"].items())
        lines.append(f"{r['id']:>4} {r['measure']:>10.4g} {r['leaves']:>8}  {lab}")
    j = summary.get("joins")
    if j:
        done = (f"{j['proved']} joins proved by local refinement" if "proved" in j else
                f"{j['joined_by_samples']} joins found by local refinement (the DKP "
                "count read from samples: not proved)")
        lines.append(f"joins: {j['pieces']} pieces, {done} ({j['boxes']} boxes, to level "
                     f"{j['level']})")
    for u in summary.get("unresolved", []):
        lab = ", ".join(f"{k}={v}" for k, v in u["label"].items())
        lines.append(f"   ? {u['measure']:>10.4g} {u['leaves']:>8}  {lab}  (unresolved: may "
                     f"belong to region {u['next_to']})")
    for key in ("w_aspects", "q_aspects"):
        if key in summary:
            lines.append(f"{key}: {len(summary[key])}")
            for r in summary[key]:
                lab = ", ".join(f"{k}={v}" for k, v in r["label"].items())
                lines.append(f"{r['id']:>4} {r['measure']:>10.4g} {r['leaves']:>8}  {lab}")
    return "\n".join(lines)


def _mechanism(args):
    """The mechanism of ``--mechanism``/``--param``, or None for the paper's RPR-2PRR.

    The RPR-2PRR keeps its dedicated kernels (``--param`` is then its
    ``--geometry``); any other mechanism goes through :mod:`octree.generic`.
    """
    from certify.mechanism import DEFAULT, load, parse_params

    name = getattr(args, "mechanism", None) or DEFAULT
    params = parse_params(getattr(args, "param", None))
    if name == DEFAULT:
        if params:
            if getattr(args, "geometry", None):
                raise InputError("give the geometry once: --param or --geometry")
            load(DEFAULT).with_params(params)        # checks the names and values
            args.geometry = ",".join(f"{k}={v}" for k, v in params.items())
        return None
    return load(name).with_params(params)




def _paper_only(args, what: str) -> None:
    if _mechanism(args) is not None:
        raise InputError(f"udom {what} is built for the RPR-2PRR only so far; for "
                         f"{args.mechanism} use udom map, regions, derive and mechanisms")


def _save_map(args, m) -> None:
    """``-o`` (the .npz map) and ``--vtk`` (its leaves for ParaView) of ``udom map``."""
    if args.output:
        m.save(args.output)
    if args.vtk:
        from ..export import write_vtu
        write_vtu(m, args.vtk)


def cmd_map(args) -> int:
    from certify.geometry import Geometry
    from ..subdivision import build_map

    mech = _mechanism(args)
    if args.plot and args.slice is None and (mech is None or mech.dof == 3):
        raise InputError("--plot draws 2D slices; add --slice, e.g. --slice y=0.5")
    if args.vtk:
        from ..export import require
        require("meshio", "--vtk")           # the optional extra, before any work
    if mech is not None:
        from ..generic import MAP_KERNELS, pipeline
        pipe = pipeline(mech)
        pipe.region(args.space, args.slice)       # bad slices fail before any work
        pipe.branches(args.mode)
        t0 = time.perf_counter()
        _announce(args, *MAP_KERNELS)
        m = pipe.build_map(args.space, args.slice, depth=args.depth,
                           min_depth=args.min_depth, mode=args.mode, quiet=args.quiet)
    else:
        geom = Geometry.parse(args.geometry)
        t0 = time.perf_counter()
        m = build_map(args.space, args.slice, geom=geom, depth=args.depth,
                      min_depth=args.min_depth, quiet=args.quiet)
    _save_map(args, m)
    return _report_map(args, m, t0)


def _report_map(args, m, t0=None) -> int:
    """The end of ``udom map`` and ``udom regions``: the map's regions and
    aspects, its picture (``--plot``) and the summary (``--json`` or a table)."""
    from ..design import Design
    describe = None                 # the RPR-2PRR's own legend (its aspects, modes)
    if isinstance(m.geom, Design):
        from ..regions import label_regions, mechanism_summary
        with _steps(args, 1, "regions") as step:
            step("regions and aspects")
            lr = label_regions(m)
            summary, regs = mechanism_summary(m, lr), lr.regions     # ids on the picture
            describe = lambda c: m.geom.decode(m.region.space, c)  # noqa: E731
    else:
        summary, regs = _summary(m, quiet=args.quiet)
    if t0 is not None:
        summary["total_seconds"] = time.perf_counter() - t0
    if args.plot:
        from ..plot import plot_map
        with _steps(args, 1, "plot") as step:
            step(f"drawing {args.plot}")
            plot_map(m, args.plot, regs, describe=describe)
    print(json.dumps(summary) if args.json else _table(summary))
    return 0


def cmd_mechanisms(args) -> int:
    from certify.mechanism import BUILTINS, load

    out = [load(n).as_dict() for n in BUILTINS]
    if args.json:
        print(json.dumps({"mechanisms": out}))
        return 0
    for d in out:
        print(f"{d['name']}: {d['description']}")
        for key in ("pose", "joints"):
            vs = ", ".join(f"{v['name']} ({v['kind']}"
                           + (", periodic)" if v["periodic"] else
                              f" in [{v['domain'][0]:g}, {v['domain'][1]:g}])")
                           for v in d[key])
            print(f"  {key}: {vs}")
        print("  geometry: " + ", ".join(f"{k}={v}" for k, v in d["params"].items()))
    return 0


def cmd_derive(args) -> int:
    from certify.derive import derive
    from certify.mechanism import load, parse_params

    from fractions import Fraction
    from certify.derive import discriminant_factors

    mech = load(args.mechanism).with_params(parse_params(args.param))
    s = derive(mech).summary()
    fixed = ()
    if args.slice:
        name, value = split_slice(args.slice)
        v = mech.variable(name)
        if v not in mech.joints or v.is_angle:
            raise InputError(f"--slice of udom derive fixes a length joint of {mech.name} "
                             f"at a rational value, e.g. rho1=17; got {args.slice!r}")
        try:
            fixed = ((name, Fraction(value)),)
        except (ValueError, ZeroDivisionError):
            raise InputError(f"--slice {args.slice!r}: the value must be a decimal or a "
                             "fraction")
    t0 = time.perf_counter()
    factors = discriminant_factors(mech, fixed)
    from certify.derive import characteristic_surfaces
    sc = characteristic_surfaces(mech) if not fixed else None
    s["characteristic_surfaces"] = None if sc is None else [
        {"total_degree": int(f.total_degree()), "terms": len(f),
         "polynomial": str(f) if len(f) <= 80 else None} for f in sc]
    s["discriminant"] = {
        "slice": args.slice, "seconds": time.perf_counter() - t0,
        "computed": bool(factors),
        "factors": [{"total_degree": int(f.total_degree()), "terms": len(f),
                     "degrees": dict(zip(f.context().names(), map(int, f.degrees()))),
                     "polynomial": str(f) if len(f) <= 40 else None} for f in factors]}
    if args.json:
        print(json.dumps(s))
        return 0
    print(f"{s['mechanism']} ({s['dof']} DOF), derived in {s['seconds']:.3f} s")
    for key in ("det_a", "det_b"):
        d = s[key]
        print(f"{key}: degree {d['total_degree']}, {d['terms']} terms; {d['factors']}")
    for leg in s["legs"]:
        print(f"leg {leg['name']}: joint {leg['joint']}, IK {leg['ik']}, "
              f"{leg['branches']} branch(es), dF/dq = {leg['dF/dq']}")
    print(f"working modes: {len(s['working_modes'])} {s['working_modes']}")
    k = s["dkp"]
    print(f"DKP: degree {k['degree']} in {'tan(phi/2)' if s['dof'] == 3 else k['variable']}, "
          f"coefficient terms {k['coefficient_terms']}, degeneracy factor "
          f"{k['degeneracy_factor']}, reductions {k['reductions']}")
    for f in s["facts"]:
        print(f"{'HOLDS' if f['holds'] else 'FAILS'}: {f['fact']}")
    dd = s["discriminant"]
    if dd["computed"]:
        print(f"DKP discriminant{' at ' + dd['slice'] if dd['slice'] else ''} "
              f"({dd['seconds']:.2f} s): factors of total degree "
              + ", ".join(f"{f['total_degree']} ({f['terms']} terms)" for f in dd["factors"]))
    else:
        print("DKP discriminant: not computed (a reduction is not definite, or it would be "
              "large: give --slice to fix a joint)")
    if s["characteristic_surfaces"] is not None:
        print("S_C (disc o IK without S_P, in x, y, t = tan(phi/2)): "
              + ", ".join(f"degree {f['total_degree']} ({f['terms']} terms)"
                          for f in s["characteristic_surfaces"]))
    else:
        print("S_C: not derived (needs the workspace the same in every mode and the "
              "discriminant in all joints)")
    return 0


def cmd_regions(args) -> int:
    from ..generic import load_map

    m = load_map(args.file)
    if args.plot and m.region.ndim != 2:
        raise InputError(f"--plot draws 2D slices and {args.file} is a 3D map; map a slice "
                         "(udom map ... --slice y=0.5 -o FILE.npz) or drop --plot")
    return _report_map(args, m)


def cmd_certify(args) -> int:
    for opt, value in (("--levels", args.levels), ("--budget", args.budget)):
        if value is not None and not args.refine:
            raise InputError(f"{opt} limits --refine; add --refine or drop {opt}")
    from certify.maps import certify_map
    from ..design import Design
    from ..generic import load_map
    from ..refine import refine, region_report
    m = load_map(args.file)        # the mechanism and its working mode come with the map
    if isinstance(m.geom, Design):
        from certify.generic_maps import PROOF_KERNELS
    else:
        from certify.maps import PROOF_KERNELS
    _announce(args, *PROOF_KERNELS)
    if args.refine:
        out, cert, origin = refine(m, levels=4 if args.levels is None else args.levels,
                                   budget_s=args.budget, quiet=args.quiet)
        if out.extra.get("refine_interrupted"):
            sys.stderr.write("udom: interrupted; the leaves refined so far are certified"
                             + (f" and saved to {args.output}\n" if args.output else "\n"))
    else:
        with _steps(args, 1, "certify") as step:
            step(f"leaf proofs and certificate of {m.n_leaves} leaves")
            cert = certify_map(m)
        out, origin = m, None
        out.status = cert.status
    summary = {"file": args.file, "space": m.region.space_name, "slice": m.region.slice_text,
               "depth": out.depth, "refined": bool(args.refine)}
    summary.update(cert.summary(out))
    with _steps(args, 1, "certify") as step:
        step("certified components per region")
        summary["regions"] = region_report(out, cert, m, origin)
    if args.output:
        out.save(args.output)
        summary["output"] = args.output
    if args.json:
        print(json.dumps(summary))
    else:
        where = (f"slice {summary['slice']}" if summary["slice"]
                 else f"the whole {m.region.ndim}D space")
        print(f"{summary['space']} map {args.file} ({where}), "
              f"depth {summary['depth']}{' after --refine' if args.refine else ''}: "
              f"{summary['leaves']} leaves in {summary['seconds']:.2f} s")
        for k in ("certified", "straddle", "undecided", "contradicted"):
            print(f"  {k:>12}: {summary[k]:>8}   measure fraction "
                  f"{summary.get(k + '_measure_fraction', 0.0):.6f}"
                  if k != "contradicted" else f"  {k:>12}: {summary[k]:>8}")
        for c in summary["contradictions"]:
            print(f"  leaf {c['leaf']}: {c['why']}")
        print(f"  DKP counts proved on {summary['count_components_proved']} of "
              f"{summary['count_components']} components where the discriminant is non-zero")
        *rows, tail = summary["regions"]
        print(f"{'region':>6} {'measure':>10} {'certified':>10} {'comps':>6}  label")
        for r in rows:
            lab = ", ".join(f"{k}={v}" for k, v in r["label"].items())
            print(f"{r['region']:>6} {r['measure']:>10.4g} {r['certified_fraction']:>10.6f} "
                  f"{r['certified_components']:>6}  {lab}")
        print(f"certified components: {tail['certified_components_total']}; fast regions "
              f"joined by one: {tail['regions_joined_by_a_certified_component']}")
    return 1 if summary["contradicted"] else 0


def cmd_verify(args) -> int:
    """``udom verify``: a claims file's statements checked on a mechanism
    (:func:`certify.claims.verify_claims`); exit 1 when one is false."""
    from certify.claims import verify_claims
    from certify.mechanism import DEFAULT, load, parse_params
    from ..claims import claim_mapper

    name = args.mechanism or DEFAULT
    mech = load(name).with_params(parse_params(args.param))
    # the claims on maps (W-aspects, uniqueness domains, measures) get their
    # maps from octree; certify proves them (certify.maps.certify_map)
    mapper = claim_mapper(mech, quiet=True, dedicated=name == DEFAULT)
    with _steps(args, 1, "verify") as step:
        step(f"checking the claims of {args.claims}")
        results = verify_claims(mech, args.claims, mapper=mapper)
    failed = any(r.verdict is False for r in results)
    if args.json:
        print(json.dumps({"mechanism": mech.name, "claims": [r.as_json() for r in results],
                          "passed": not failed,
                          "undecided": sum(r.verdict is None for r in results)}))
    else:
        for r in results:
            print(r.line())
        counts = {k: sum(r.status == k for r in results)
                  for k in ("true", "false", "undecided", "not applicable")}
        print(", ".join(f"{v} {k}" for k, v in counts.items() if v) + f" of {len(results)}")
    return 1 if failed else 0


def cmd_verify_paper(args) -> int:
    from certify.paper import checks_json, verify_paper
    from certify.geometry import Geometry
    _paper_only(args, "verify-paper")

    with _steps(args, 1, "verify-paper") as step:
        step("exact checks of the paper's polynomials")
        checks = verify_paper(Geometry.parse(args.geometry))
    failed = any(c.passed is False for c in checks)
    if args.json:
        print(json.dumps({"checks": checks_json(checks), "passed": not failed}))
    else:
        for c in checks:
            print(c.line())
    return 1 if failed else 0


def cmd_cusps(args) -> int:
    from certify.geometry import Geometry
    mech = _mechanism(args)
    if mech is None:
        from certify.cusps import find_cusps
        geom = Geometry.parse(args.geometry)
        from certify.cusps import CUSP_KERNELS
        _announce(args, *CUSP_KERNELS)
        with _steps(args, 1, "cusps") as step:
            step("branch and prune, Krawczyk proofs")
            out = find_cusps(args.slice or PAPER_JOINT_SLICE, geom)
        names = ("rho1", "alpha2", "alpha3", "x", "y", "phi")
    else:
        from certify.triple import find_cusps, parse_slice
        parse_slice(mech, args.slice)        # one-line errors before any computation
        with _steps(args, 1, "cusps") as step:
            step("branch and prune, Krawczyk proofs")
            out = find_cusps(mech, args.slice)
        names = tuple(v.name for v in mech.joints + mech.pose)
    if args.json:
        print(json.dumps(out))
        return 0
    where = out["slice"] or "the joint space"
    und = out["undecided"]
    if out["excluded_elsewhere"]:
        rest = "other cusps excluded elsewhere (proved)"
    else:
        rest = (f"other cusps NOT excluded elsewhere: {len(und)} part(s) of the slice "
                f"({sum(u.get('boxes', 0) for u in und)} boxes) are undecided, listed "
                "below with the reason")
    print(f"{len(out['cusps'])} cusp points in {where} "
          f"({out['boxes_examined']} boxes, {out['seconds']:.2f} s); {rest}")
    for c in out["cusps"]:
        parts = [f"{k} in [{c[k][0]:.15g}, {c[k][1]:.15g}]" for k in names if k in c]
        print("  " + ", ".join(parts) + ("  (triple root)" if c["triple_root"] else ""))
    for u in und:
        box = u.get("box", {k: u[k] for k in ("K", "phi") if k in u})
        parts = [f"{k} in [{v[0]:.6g}, {v[1]:.6g}]" for k, v in box.items()]
        if mech is None and "K" in box:
            # K = l3 cos alpha3 (certify.cusps): the joint the user knows
            from certify.geometry import Geometry as G
            l3 = G.parse(args.geometry).l3
            import math
            a = sorted(math.acos(max(-1.0, min(1.0, k / l3))) for k in box["K"])
            parts.append(f"i.e. alpha3 = +-[{a[0]:.6g}, {a[1]:.6g}]")
        print("  undecided: " + ", ".join(parts)
              + (f", {u['boxes']} boxes" if u.get("boxes") else "")
              + f": {_CUSP_REASONS.get(u['reason'], u['reason'])}")
    for dp in out.get("degenerate", []):
        print("  degenerate point (no cusp): " + ", ".join(
            f"{k} in [{v[0]:.12g}, {v[1]:.12g}]" for k, v in dp["joints"].items()))
    for note in out.get("notes", []):
        print(f"  note: {note}")
    return 0


#: the certifier's short reasons for an undecided part of a cusp search, spelled out
_CUSP_REASONS = {
    "no Krawczyk proof": "no Krawczyk proof (the test proves one simple zero of the cusp "
                         "system in a box; it fails at a singular zero, e.g. where cusps "
                         "meet, or where the slice is degenerate)",
    "box budget": "the search's box budget ran out before these boxes were examined (the "
                  "slice may hold a curve of degenerate points)",
    "a zero at alpha3 = 0 or pi": "a zero at alpha3 = 0 or pi, where the two cusps "
                                  "alpha3 = +-acos(K/l3) meet",
}


def cmd_analyze(args) -> int:
    from certify.geometry import Geometry
    from ..report import analyze, analyze_mechanism, text, text_mechanism

    mech = _mechanism(args)
    if mech is not None:
        if args.geometry:
            raise InputError("--geometry is the RPR-2PRR's; give a mechanism's "
                             "parameters with --param")
        with _steps(args, 1, "analyze") as step:
            step("maps, basic regions and uniqueness domains per working mode")
            out = analyze_mechanism(mech, args.slice, depth=args.depth, modes=args.mode,
                                    quiet=args.quiet)
        print(json.dumps(out, default=_jsonable) if args.json else text_mechanism(out))
        return 0
    if args.mode is not None:
        raise InputError("--mode is for --mechanism: the RPR-2PRR's analysis holds "
                         "for its four working modes at once")
    geom = Geometry.parse(args.geometry)
    from ..labels import MAP_KERNELS
    _announce(args, *MAP_KERNELS)
    with _steps(args, 1, "analyze") as step:
        step("map, basic regions, uniqueness domains, cusps, the paper's claims")
        out = analyze(args.slice, depth=args.depth, geom=geom, quiet=args.quiet)
    print(json.dumps(out) if args.json else text(out))
    return 0


def cmd_trajectory(args) -> int:
    from ..domains import analyze_map
    from certify.geometry import Geometry
    from ..subdivision import build_map
    from ..plot import plot_trajectory
    from ..trajectory import FIG10_PATH, analyze_trajectory, check_path
    mech = _mechanism(args)
    if mech is not None:
        return _trajectory_mechanism(args, mech)
    args.slice = args.slice or "y=0.5"
    args.path = args.path or FIG10_PATH
    geom = Geometry.parse(args.geometry)
    pts = check_path(args.path, args.slice, geom)    # before the map is built
    m = build_map("workspace", args.slice, geom=geom, depth=args.depth, quiet=args.quiet)
    with _steps(args, 3 if args.plot else 2, "trajectory") as step:
        step("basic regions and uniqueness domains")
        an = analyze_map(m)
        step("path certificate, joint images")
        out = analyze_trajectory(pts, args.slice, geom, analysis=an)
        if args.plot:
            step("figure")
            plot_trajectory(out, an, args.plot, geom)
    public = {k: v for k, v in out.items() if not k.startswith("_")}
    if args.json:
        print(json.dumps(public))
        return 0
    print(f"path {args.path} in {args.slice}: certified {out['certified']}, "
          f"reachable {out['reachable']}")
    print(f"  S_P crossings: {len(out['sp_crossings'])}; S_C crossings: "
          f"{len(out['sc_crossings'])}")
    for c in out["sc_crossings"]:
        print(f"    S_C on segment {c['segment']}: x {_enclosure(c['x'])}, "
              f"phi {_enclosure(c['phi'])} ({c['from']:+d} -> {c['to']:+d})")
    seq = " -> ".join(f"B{d['basic_region']}{d['uniqueness_domains']}" for d in out["domains"])
    print(f"  basic regions [uniqueness domains] visited: {seq}")
    for s in out["swept_angles"]:
        if tuple(s["mode"])[0] == 1:
            angle = (f"{s['degrees']:+.1f} degrees" if s["degrees"] is not None
                     else "no swept angle")
            print(f"  mode {s['mode']}: {angle} around cusp (rho1 {s['cusp']['rho1']:.6f}, "
                  f"alpha3 {s['cusp']['alpha3']:.6f})"
                  + (f": {s['why']}" if s.get("why") else ""))
    print(f"  joins two uniqueness domains without a singularity: "
          f"{out['joins_uniqueness_domains']}")
    for r in out["reasons"]:
        print(f"    {r}")
    return 0


def cmd_loop(args) -> int:
    from certify.geometry import Geometry
    mech = _mechanism(args)
    if mech is not None:
        return _loop_mechanism(args, mech)

    geom = Geometry.parse(args.geometry or None)
    args.slice = args.slice or PAPER_JOINT_SLICE
    centre = None
    if args.centre:
        centre = _parse_centre(args.centre, ("rho1", "alpha3"))
    from ..loop import lift_loop          # after the checks: the kernels' modules are slow
    from ..plot import plot_loop    # to import (Numba, flint)
    from certify.cusps import CUSP_KERNELS
    from certify.lift import LIFT_KERNELS
    _announce(args, *CUSP_KERNELS, *LIFT_KERNELS)
    with _steps(args, 2 if args.plot else 1, "loop") as step:
        step("cusps, lift and its certificate")
        out = lift_loop(args.slice, geom, centre=centre, radius=args.radius)
        if args.plot and out.get("certified"):
            step("figure")
            plot_loop(out, args.plot, geom)
    if args.plot and not out.get("certified"):
        sys.stderr.write(f"udom: no figure written to {args.plot}: the figure shows a "
                         "certified lift, and there is none\n")
    return _print_loop(args, out, "(rho1, alpha3) = "
                       f"({out['centre'][0]:.6f}, {out['centre'][1]:.6f})")


def _trajectory_mechanism(args, mech) -> int:
    """``udom trajectory --mechanism M``: the path certificate of det A in a mode."""
    from certify.paths import certify_path_mechanism
    from ..trajectory import parse_path
    if args.plot:
        raise InputError("--plot draws the RPR-2PRR's trajectory only so far; drop --plot")
    if not args.path:
        raise InputError("give the path: --path 'a,b; a,b; ...' in the two free pose "
                         "variables")
    pts = parse_path(args.path)
    out = certify_path_mechanism(mech, pts, args.slice, args.mode)
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"{mech.name} path {args.path} ({args.slice or 'workspace'}, mode {args.mode}): "
          f"certified {out['certified']}, reachable {out['reachable']}")
    print(f"  det A (S_P) sign changes proved: {len(out['sp_crossings'])} (each an odd "
          f"number of crossings); undecided pieces: {len(out['undecided'])}")
    print(f"  meets no parallel singularity (proved): {out['meets_no_singularity']}")
    return 0


def _enclosure(iv) -> str:
    """A certified enclosure as text; one that only rounds an exact 0 outward
    (e.g. [-4.9e-324, 4.9e-324] where the path has phi = 0) reads '= 0'."""
    lo, hi = iv
    if lo <= 0.0 <= hi and max(-lo, hi) < 1e-300:
        return "= 0"
    return f"in [{lo:.12g}, {hi:.12g}]"


def _parse_centre(text: str, names) -> tuple:
    """``--centre A,B``: the two free joints of the loop's centre."""
    from certify.expressions import parse_value
    parts = [v.strip() for v in text.split(",")]
    if len(parts) != 2 or not all(parts):
        raise InputError(f"--centre takes the circle's centre as two values "
                         f"'{names[0]},{names[1]}' (e.g. 1.3,1.28); got {text!r}")
    return tuple(parse_value(v) for v in parts)


def _why_no_lift(out) -> str:
    """The reason no lift was certified, from the continuations tried."""
    if out.get("reason"):
        return out["reason"]
    tried = out.get("tried", [])
    if not tried:
        return ("the circle's start point has no DKP solution (the loop lies outside "
                "the reachable joint space); give another --centre or --radius")
    met = sum(1 for t in tried if t.get("lift") == "meets a singularity")
    failed = sum(1 for t in tried if t.get("certified") is False)
    return (f"of {len(tried)} continuations (each DKP solution, both directions), "
            f"{met} meet a singularity and {failed} could not be certified; try a "
            "smaller --radius")


def _jsonable(v):
    """numpy scalars and arrays in JSON output."""
    import numpy as np
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    raise TypeError(f"not JSON serialisable: {type(v).__name__}")


def _print_loop(args, out, where: str) -> int:
    """What ``udom loop`` prints (or its JSON); status 1 when no lift is certified."""
    if not out["certified"]:
        out = dict(out, reason=_why_no_lift(out))
    if args.json:
        print(json.dumps(out))
        return 0 if out["certified"] else 1
    if not out["certified"]:
        print(f"no certified lift of the loop around {where} (radius {out['radius']:.4g}): "
              + _why_no_lift(out))
        return 1
    what = ("changes assembly mode" if out["assembly_mode_changed"]
            else "returns to its start pose" if out["returns_to_start"] else "is undecided")
    print(f"loop of radius {out['radius']:.4g} around {where} in {out['slice']}, encircling "
          f"cusps {out['encircled_cusps']}: the certified lift {what}")
    print(f"  joint point (start = end): {out['joint_start']}")
    print(f"  start pose {out['start_pose']}\n  end pose   {out['end_pose']}")
    print(f"  det A keeps sign {out['det_a_sign']:+d} on all {out['pieces']} pieces (proved)")
    for note in out.get("notes", []):
        print(f"  note: {note}")
    return 0


def _loop_mechanism(args, mech) -> int:
    """``udom loop --mechanism M --slice NAME=VALUE``: any 3-DOF mechanism."""
    from certify.triple import parse_slice
    from ..loop import lift_loop_mechanism
    if args.plot:
        raise InputError("--plot draws the RPR-2PRR's loop only so far; drop --plot")
    if mech.dof != 3:
        raise InputError(f"{mech.name} has 2 degrees of freedom: a loop about a cusp needs "
                         "a joint slice of a 3-DOF mechanism")
    parse_slice(mech, args.slice)
    centre = None
    if args.centre:
        free = [v.name for v in mech.joints if v.name != args.slice.split("=")[0].strip()]
        centre = _parse_centre(args.centre, free)
    with _steps(args, 1, "loop") as step:
        step("cusps, lift and its certificate")
        out = lift_loop_mechanism(mech, args.slice, centre=centre, radius=args.radius)
    return _print_loop(args, out, f"{mech.name} {out['centre']}")


def cmd_figures(args) -> int:
    from ..figures import FIGURES, write_all

    only = None
    if args.only:
        only = [v.strip() for v in args.only.split(",") if v.strip()]
        bad = [v for v in only if v not in FIGURES]
        if bad:
            raise InputError(f"unknown figure(s) {bad}; choose from {', '.join(FIGURES)}")
    from ..labels import MAP_KERNELS
    _announce(args, *MAP_KERNELS)
    done = write_all(args.output, depth=args.depth, quiet=args.quiet, only=only,
                     depth_3d=args.depth_3d)
    for name, path in done.items():
        print(f"{name}: {path}")
    return 0


def _depth(text, least=0):
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"depth {text!r} is not a whole number")
    if v < least:
        raise argparse.ArgumentTypeError(f"{v} must be >= {least}")
    return v


def _map_depth(text):
    """A map's depth: at least 1 (depth 0 is the whole domain as one leaf)."""
    return _depth(text, 1)


_map_depth.__name__ = "depth"


def _negative_values(argv):
    """``--centre -1,2`` as ``--centre=-1,2``: argparse reads a value that starts
    with a minus as an option unless it is a plain number (``-1``), so lists
    of numbers (``-1,2``, ``"-1,1; 0,0.5"``) are joined to their option."""
    import re
    out = []
    for tok in argv:
        if out and out[-1].startswith("--") and "=" not in out[-1] \
                and re.match(r"^-[\d.]", tok):
            out[-1] = f"{out[-1]}={tok}"
        else:
            out.append(tok)
    return out


def _positive(option: str, what: str):
    """An argparse type: a finite number > 0."""
    def read(text):
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number ({what})")
        if not (v > 0 and v < float("inf")):
            raise argparse.ArgumentTypeError(f"must be > 0 ({what}), got {text}")
        return v
    read.__name__ = option.lstrip("-")      # argparse names the type in its messages
    return read


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version("udom")
    except PackageNotFoundError:       # run from a source tree that is not installed
        return "unknown (not installed)"


def _figure_names() -> str:
    from ..figures import FIGURES
    return "figures (for --only): " + ", ".join(FIGURES)


def parser() -> argparse.ArgumentParser:
    p = _Parser(prog="udom", description="Aspects, regions and uniqueness domains of "
                "planar parallel mechanisms; the default is the RPR-2PRR robot of "
                "Chablat, Moroz and Wenger.")
    p.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    mp = sub.add_parser("map", help="subdivide a space or slice and list its regions")
    mp.add_argument("space", help="workspace or joint")
    mp.add_argument("--slice", help="fix one coordinate, e.g. y=0.5 or "
                    "alpha2=asin(1/6); without it the 3D space is mapped")
    mp.add_argument("--depth", type=_map_depth, default=10,
                    help="maximum level, >= 1 (default 10)")
    mp.add_argument("--min-depth", type=_depth, default=None,
                    help="no leaf above this level (default min(4, depth))")
    add_geometry_option(mp)
    mp.add_argument("-o", "--output", help="save the map to FILE.npz")
    add_plot_option(mp, "draw the slice")
    add_report_options(mp)
    add_mechanism_options(mp, modes=True)
    mp.add_argument("--vtk", metavar="FILE.vtu",
                    help="write the leaves as a VTK unstructured grid for ParaView "
                         '(needs pip install "udom[viz]")')
    mp.set_defaults(func=cmd_map, outputs={"output": MAP_FILE, "plot": PLOT_FILE,
                                           "vtk": ".vtu"})
    me = sub.add_parser("mechanisms", help="list the built-in mechanisms")
    add_json_option(me)
    me.set_defaults(func=cmd_mechanisms)
    de = sub.add_parser("derive", help="derive a mechanism's polynomials exactly and "
                        "print them with the facts checked")
    add_mechanism_options(de)
    de.add_argument("--slice", default=None, help="fix a length joint for the "
                    "discriminant, e.g. rho1=17")
    add_json_option(de)
    de.set_defaults(func=cmd_derive)
    rg = sub.add_parser("regions", help="list the regions of a saved map")
    rg.add_argument("file", help="a map saved by 'udom map ... -o FILE.npz'")
    add_json_option(rg)
    add_plot_option(rg, "draw the slice (a 2D map)")
    add_quiet_option(rg)
    rg.set_defaults(func=cmd_regions, outputs={"plot": PLOT_FILE})
    ce = sub.add_parser("certify", help="prove or refute every leaf of a saved map")
    ce.add_argument("file", help="a map saved by 'udom map ... -o FILE.npz'")
    ce.add_argument("--refine", action="store_true",
                    help="split undecided and boundary leaves until certified")
    ce.add_argument("--levels", type=_depth, default=None,
                    help="with --refine: at most this many levels below the map's depth "
                    "(default 4)")
    ce.add_argument("--budget", type=_positive("--budget", "seconds"), default=None,
                    help="with --refine: stop splitting after this many seconds (> 0)")
    ce.add_argument("-o", "--output", help="save the certified map (status per leaf) "
                    "to FILE.npz")
    add_report_options(ce)
    ce.set_defaults(func=cmd_certify, outputs={"output": MAP_FILE})
    cu = sub.add_parser("cusps", help="certified cusp points of a joint slice")
    cu.add_argument("--slice", default=None,
                    help="a joint slice NAME=VALUE of a 3-DOF mechanism (RPR-2PRR: "
                         "alpha2=VALUE, default alpha2=asin(1/6), the paper's; 3-RPR: "
                         "e.g. rho1=17); none for a 2-DOF mechanism")
    add_geometry_option(cu)
    add_report_options(cu)
    add_mechanism_options(cu)
    cu.set_defaults(func=cmd_cusps)
    an = sub.add_parser("analyze", help="basic regions, uniqueness domains, the paper's claims")
    an.add_argument("--slice", default=None,
                    help="RPR-2PRR: y=VALUE (default: the 3D workspace); another 3-DOF "
                         "mechanism: NAME=VALUE of its workspace, e.g. phi=0.5; none for a "
                         "2-DOF one")
    an.add_argument("--depth", type=_map_depth, default=None,
                    help="map depth (RPR-2PRR: 10 for a slice, 6 in 3D; another mechanism: "
                         "9 for a 2-DOF workspace, 8 for a slice, 6 in 3D)")
    an.add_argument("--mode", type=int, action="append", default=None,
                    help="with --mechanism: a working mode to analyse (index into "
                         "'udom derive''s list; repeat for several; default all)")
    add_geometry_option(an)
    add_report_options(an)
    add_mechanism_options(an)
    an.set_defaults(func=cmd_analyze)
    tr = sub.add_parser("trajectory", help="analyse a path of poses in a workspace slice")
    tr.add_argument("--slice", default=None,
                    help="the workspace slice (RPR-2PRR: y=VALUE, default y=0.5; 3-RPR: "
                         "e.g. phi=0.5); none for a 2-DOF mechanism")
    tr.add_argument("--path", default=None,
                    help="'x,phi; x,phi; ...' (default: the paper's Fig. 10 path); for "
                         "another mechanism the two free pose variables, e.g. 'x,y; x,y'")
    tr.add_argument("--depth", type=_map_depth, default=10,
                    help="depth of the fast map that locates the path's basic regions "
                    "(default 10; the crossings are proved whatever the depth)")
    add_geometry_option(tr)
    add_plot_option(tr, "workspace and joint panels")
    add_report_options(tr)
    add_mechanism_options(tr, modes=True)
    tr.set_defaults(func=cmd_trajectory, outputs={"plot": PLOT_FILE})
    lp = sub.add_parser("loop", help="certified lift of a loop around a cusp point")
    lp.add_argument("--slice", default=None,
                    help="the joint slice: alpha2=VALUE for the RPR-2PRR (default "
                         "alpha2=asin(1/6)), NAME=VALUE for another 3-DOF mechanism, "
                         "e.g. rho1=17")
    lp.add_argument("--centre", help="the two free joints of the circle's centre, e.g. "
                                     "rho1,alpha3 (default: the first cusp of the slice)")
    lp.add_argument("--radius", type=_positive("--radius", "a length"), default=None,
                    help="the circle's radius in the (rho1, alpha3) plane (default 0.1, "
                    "or less than half the distance to the next cusp)")
    add_geometry_option(lp)
    add_plot_option(lp, "joint loop and workspace lift")
    add_report_options(lp)
    add_mechanism_options(lp)
    lp.set_defaults(func=cmd_loop, outputs={"plot": PLOT_FILE})
    fg = sub.add_parser("figures", help="write every figure of the paper, recomputed, as PNG",
                        epilog=_figure_names)
    fg.add_argument("-o", "--output", required=True, help="folder for NAME.png and NAME.md "
                    "(created if missing)")
    fg.add_argument("--depth", type=_map_depth, default=10, help="map depth (default 10)")
    fg.add_argument("--only", help="comma-separated figure names (listed below)")
    fg.add_argument("--depth-3d", type=_depth, default=None,
                    help="octree depth of spaces_3d (default min(--depth - 3, 7))")
    add_quiet_option(fg)
    fg.set_defaults(func=cmd_figures, outputs={"output": FOLDER})
    vp = sub.add_parser("verify-paper", help="exact checks of the paper's polynomials")
    add_geometry_option(vp)
    add_report_options(vp)
    add_mechanism_options(vp)
    vp.set_defaults(func=cmd_verify_paper)
    vf = sub.add_parser("verify", help="check a paper's claims (a TOML claims file) on a "
                        "mechanism: true / false / undecided, with the evidence")
    vf.add_argument("--claims", required=True,
                    help="the claims file (.toml), or a shipped one by name: rpr2prr, "
                         "3rpr, fivebar (docs/cli.md, udom verify)")
    add_report_options(vf)
    add_mechanism_options(vf)
    vf.set_defaults(func=cmd_verify)
    from .atlas import add_parser as _add_atlas
    _add_atlas(sub)
    return p


def main(argv=None) -> int:
    args = parser().parse_args(_negative_values(sys.argv[1:] if argv is None else argv))
    try:
        check_outputs(args)
        return args.func(args)
    except InputError as exc:
        sys.stderr.write(f"udom: error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("udom: interrupted; no file was left half-written\n")
        return 130
    except BrokenPipeError:
        # the reader (e.g. `| head`) went away: stop quietly, as Unix tools do
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())

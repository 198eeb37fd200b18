"""``udom atlas`` and ``udom cells``: their arguments, their checks and the commands
(the atlas itself is :mod:`octree.atlas`; the certified cells of a design plane
are :mod:`certify.cells`, written and drawn by :mod:`octree.cells`)."""
from __future__ import annotations

import json
from pathlib import Path

from certify.errors import InputError
from certify.geometry import PAPER_JOINT_SLICE
from certify.mechanism import DEFAULT, load, parse_params

from ..atlas import (DEFAULT_DEPTH, AtlasSpec, is_paper_robot, parse_vary, plot_atlas,
                     run_atlas)
from ..export import require
from .options import add_design_options, add_plot_option, add_report_options
from .outputs import PLOT_FILE


def _positive(what):
    def conv(text):
        try:
            v = int(text)
        except ValueError:
            raise InputError(f"{what} {text!r} is not a whole number")
        if v < 1:
            raise InputError(f"{what} must be >= 1, not {v}")
        return v
    return conv


def add_parser(sub) -> None:
    """Register ``udom atlas`` on the CLI's subparsers."""
    at = sub.add_parser("atlas", help="a grid of geometries, each analysed (on Dask); "
                        "results to Parquet")
    add_design_options(at, "one or two parameters NAME=START:STOP:COUNT,..., e.g. "
                           "a=0.25:2:40,b=0.25:2:40")
    at.add_argument("--slice", default=None,
                    help="joint slice of the cusp search and the DKP map (RPR-2PRR: "
                         "alpha2=VALUE, default alpha2=asin(1/6); 3-RPR: e.g. rho1=17; "
                         "none for a 2-DOF mechanism)")
    at.add_argument("--workspace-slice", default=None,
                    help="also W-aspects, basic regions and uniqueness domains of this "
                         "workspace slice (e.g. y=0.5; 'all' for a 2-DOF workspace)")
    at.add_argument("--depth", default=str(DEFAULT_DEPTH),
                    help=f"depth of the maps (default {DEFAULT_DEPTH})")
    at.add_argument("--max-boxes", default=None,
                    help="box budget of each cusp search (default: the search's own)")
    at.add_argument("-o", "--output", required=True, help="the atlas, FILE.parquet")
    at.add_argument("--scheduler", default=None,
                    help="address of a running Dask scheduler (default: a local cluster)")
    at.add_argument("--workers", default=None,
                    help="local cluster: worker processes (default: the cores)")
    at.add_argument("--batch", default="1",
                    help="designs per Dask task (default 1; more for a cluster of "
                         "thousands of cores: the scheduler costs a few ms per task)")
    at.add_argument("--overwrite", action="store_true",
                    help="start again (default: resume, keeping finished designs)")
    add_plot_option(at, "draw the atlas")
    add_report_options(at)
    # both paths are checked before the command runs (outputs.check_outputs): -o a
    # .parquet in a writable folder, --plot a picture format matplotlib writes
    at.set_defaults(func=cmd_atlas, outputs={"output": ".parquet", "plot": PLOT_FILE})
    add_cells_parser(sub)        # udom cells: the certified partition of a design plane


def add_cells_parser(sub) -> None:
    """Register ``udom cells`` on the CLI's subparsers."""
    from certify.cells import DEFAULT_DEPTH as CELLS_DEPTH, MAX_DEPTH
    ce = sub.add_parser("cells", help="certified cells of a design plane: the curves where "
                        "the cusp count of a joint slice can change (exact), each cell's "
                        "count (certified); results to Parquet")
    # the exact derivation takes the RPR-2PRR's structure only (certify.cells.cusp_system)
    add_design_options(ce, "the two parameters of the plane NAME=LO:HI,NAME=LO:HI, e.g. "
                           "a=0.1:2.2,b=0:3.2", built_ins="rpr2prr, the default")
    ce.add_argument("--slice", default=None,
                    help="the joint slice, an exact value (RPR-2PRR default "
                         "alpha2=asin(1/6))")
    ce.add_argument("--depth", default=str(CELLS_DEPTH),
                    help=f"levels of the quadtree of the plane, 1 to {MAX_DEPTH} "
                         f"(default {CELLS_DEPTH})")
    ce.add_argument("--budget", default=None,
                    help="seconds at most (the boxes stop splitting at half of it, the "
                         "cells left then are undecided)")
    ce.add_argument("--max-boxes", default=None,
                    help="box budget of each cell's cusp search (default: the search's own)")
    ce.add_argument("-o", "--output", required=True, help="the cells, FILE.parquet")
    add_plot_option(ce, "draw the cells")
    add_report_options(ce)
    ce.set_defaults(func=cmd_cells, outputs={"output": ".parquet", "plot": PLOT_FILE})


def cells_from_args(args) -> dict:
    """Check every input of ``udom cells`` before any computation; the keyword
    arguments of :func:`octree.cells.run_cells`."""
    require("pyarrow", "udom cells", "atlas")
    from certify.cells import MAX_DEPTH, cusp_system, parse_ranges
    fixed = parse_params(args.param)
    mech = load(args.mechanism or DEFAULT).with_params(fixed)
    ranges = parse_ranges(args.vary, mech, fixed)
    depth = _positive("--depth")(args.depth)
    if depth > MAX_DEPTH:
        raise InputError(f"--depth must be at most {MAX_DEPTH}, not {depth}")
    budget = None
    if args.budget is not None:
        try:
            budget = float(args.budget)
        except ValueError:
            raise InputError(f"--budget {args.budget!r} is not a number of seconds")
        if not budget > 0:
            raise InputError(f"--budget must be > 0 seconds, not {args.budget}")
    max_boxes = None if args.max_boxes is None else _positive("--max-boxes")(args.max_boxes)
    slice_text = args.slice
    if slice_text is None:
        if not is_paper_robot(mech):
            raise InputError("udom cells needs --slice NAME=VALUE, a joint slice of a "
                             "3-DOF mechanism")
        slice_text = PAPER_JOINT_SLICE
    from certify.triple import parse_slice   # numba's kernels: only once the input is read
    middle = mech.with_params({r.name: str((r.lo + r.hi) / 2) for r in ranges})
    parse_slice(middle, slice_text)
    # the exact derivation (a fraction of a second) refuses a structure it does not handle
    cusp_system(mech, slice_text, tuple(r.name for r in ranges))
    defaults = dict(load(args.mechanism or DEFAULT).params)
    mark = tuple(defaults[r.name] for r in ranges)
    if not all(r.lo <= v <= r.hi for r, v in zip(ranges, mark)):
        mark = None
    return dict(mech=mech, slice_text=slice_text, ranges=ranges, depth=depth,
                budget=budget, max_boxes=max_boxes, output=Path(args.output),
                plot=args.plot, quiet=args.quiet, mark=mark)


def cmd_cells(args) -> int:
    from ..cells import run_cells
    kw = cells_from_args(args)
    summary = run_cells(kw.pop("mech"), kw.pop("slice_text"), kw.pop("ranges"), **kw)
    if args.json:
        print(json.dumps(summary))
        return 0
    cells = summary["cells"]
    certified = sum(c["status"] == "certified" for c in cells)
    print(f"{summary['file']}: {len(cells)} cells of {', '.join(summary['vary'])} (slice "
          f"{summary['slice']}, depth {summary['depth']}) in "
          f"{summary['seconds']['total']:.1f} s: {certified} certified, "
          f"{len(cells) - certified} undecided"
          + ("; stopped by --budget" if summary["stopped"] else ""))
    print("  curves where the count may change, enclosed by the critical boxes:")
    for c in summary["curves"]:
        if not c["cleared"]:
            text = c["polynomial"] if len(c["polynomial"]) <= 60 else \
                c["polynomial"][:57] + "..."
            print(f"    {text} = 0  (degree {c['degree']}; {', '.join(c['events'])}; "
                  f"{c['critical_boxes']} boxes)")
    cleared = sum(c["cleared"] for c in summary["curves"])
    print(f"  and {cleared} more factor(s) cleared from every box (a proved sign, or no "
          "real solution of the cusp system there)")
    for c in cells:
        point = ", ".join(f"{k}={v}" for k, v in c["point"].items())
        what = (f"{c['count']} cusps" if c["count"] is not None
                else f"undecided ({c['message']})")
        print(f"  cell {c['id']}: {what} at {point}; area {c['area']:.4g}, "
              f"{c['boxes']} boxes")
    return 0


def spec_from_args(args) -> AtlasSpec:
    """Check every input of ``udom atlas`` and build its :class:`AtlasSpec`
    (before any cluster starts: bad input costs nothing)."""
    for module in ("distributed", "pyarrow"):     # the [atlas] extra, first of all
        require(module, "udom atlas", "atlas")
    fixed = parse_params(args.param)
    base = load(args.mechanism or DEFAULT).with_params(fixed)
    axes = parse_vary(args.vary, base, fixed)
    first = base.with_params({a.name: str(a.start) for a in axes})
    depth = _positive("--depth")(args.depth) if args.depth is not None else DEFAULT_DEPTH
    max_boxes = None if args.max_boxes is None else _positive("--max-boxes")(args.max_boxes)
    from certify.triple import parse_slice   # numba's kernels: only once the input is read
    slice_text = args.slice
    if slice_text is None and is_paper_robot(base):
        slice_text = PAPER_JOINT_SLICE
    parse_slice(first, slice_text)
    if is_paper_robot(base) and slice_text.partition("=")[0].strip() != "alpha2":
        raise InputError("the RPR-2PRR's cusps are searched in a joint slice "
                         "alpha2=VALUE, e.g. --slice 'alpha2=asin(1/6)'")
    ws = args.workspace_slice
    if ws is not None:
        from ..generic import pipeline
        if ws == "all" and first.dof != 2:
            raise InputError("--workspace-slice all is for a 2-DOF mechanism; give "
                             "NAME=VALUE, e.g. y=0.5")
        pipeline(first).region("workspace", None if ws == "all" else ws)
    return AtlasSpec(base, axes, slice_text, ws, depth, max_boxes)


def cmd_atlas(args) -> int:
    spec = spec_from_args(args)
    out = Path(args.output)
    workers = None if args.workers is None else _positive("--workers")(args.workers)
    batch = _positive("--batch")(args.batch)
    if workers is not None and args.scheduler:
        raise InputError("--workers sizes the local cluster; a --scheduler's cluster "
                         "has its own workers")
    summary = run_atlas(spec, out, scheduler=args.scheduler, workers=workers,
                        overwrite=args.overwrite, quiet=args.quiet, batch=batch)
    if args.plot:
        defaults = dict(load(args.mechanism or DEFAULT).params)
        mark = {n: defaults[n] for n in spec.names}
        if all(min(a.start, a.stop) <= mark[a.name] <= max(a.start, a.stop)
               for a in spec.axes):
            summary["mark"] = {n: float(v) for n, v in mark.items()}
        else:
            mark = None
        plot_atlas(out, args.plot, mark=mark,
                   mark_label=("paper's geometry" if is_paper_robot(spec.mechanism)
                               else "built-in geometry"))
        summary["plot"] = args.plot
    if args.json:
        print(json.dumps(summary))
    else:
        s = summary["by_status"]
        print(f"{summary['file']}: {summary['designs']} designs ({summary['computed']} "
              f"computed now, {summary['resumed']} already done) in "
              f"{summary['seconds']:.1f} s on {summary['workers']} worker(s): "
              f"{s['ok']} ok, {s['undecided']} undecided, {s['error']} error")
    return 0

"""The ``udom`` command line.

``udom map workspace|joint [--slice y=0.5] [--depth N] [--geometry ...]
[-o FILE.npz] [--plot FILE.png] [--json] [--quiet]`` and
``udom regions FILE.npz [--json]``. Bad input prints one line on stderr and
exits with status 2.
"""
from __future__ import annotations

import argparse
import json
import sys
import time

from .errors import InputError


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        # one line, no usage block: say what is wrong and where to look
        sys.stderr.write(f"udom: error: {message} (see 'udom --help')\n")
        sys.exit(2)


def _summary(m, seconds=None) -> dict:
    from .regions import label_regions, leaf_graph, q_aspects, w_aspects
    from .labels import WORKSPACE

    graph = leaf_graph(m)
    _, regs = label_regions(m, graph)
    out = {"space": m.region.space_name, "axes": list(m.region.axes),
           "slice": m.region.slice_text, "geometry": m.geom.as_dict(),
           "depth": m.depth, "min_depth": m.min_depth, "leaves": m.n_leaves,
           "boundary_leaves": int(m.boundary.sum()),
           "boundary_measure": float(m.measures()[m.boundary].sum()),
           "seconds": m.seconds if seconds is None else seconds,
           "regions": [r.as_dict() for r in regs]}
    if m.region.space == WORKSPACE:
        out["w_aspects"] = [r.as_dict() for r in w_aspects(m, graph)[1]]
    else:
        out["q_aspects"] = [r.as_dict() for r in q_aspects(m, 1, graph)[1]
                            + q_aspects(m, -1, graph)[1]]
    return out, regs


def _table(summary) -> str:
    lines = [f"{summary['space']} map, slice {summary['slice'] or '(3D)'}, depth "
             f"{summary['depth']}: {summary['leaves']} leaves "
             f"({summary['boundary_leaves']} boundary, measure "
             f"{summary['boundary_measure']:.4g}) in {summary['seconds']:.2f} s",
             f"{'id':>4} {'measure':>10} {'leaves':>8}  label"]
    for r in summary["regions"]:
        lab = ", ".join(f"{k}={v}" for k, v in r["label"].items())
        lines.append(f"{r['id']:>4} {r['measure']:>10.4g} {r['leaves']:>8}  {lab}")
    for key in ("w_aspects", "q_aspects"):
        if key in summary:
            lines.append(f"{key}: {len(summary[key])}")
            for r in summary[key]:
                lab = ", ".join(f"{k}={v}" for k, v in r["label"].items())
                lines.append(f"{r['id']:>4} {r['measure']:>10.4g} {r['leaves']:>8}  {lab}")
    return "\n".join(lines)


def cmd_map(args) -> int:
    from .geometry import Geometry
    from .subdivision import build_map

    geom = Geometry.parse(args.geometry)
    if args.plot and args.slice is None:
        raise InputError("--plot draws 2D slices; add --slice, e.g. --slice y=0.5")
    t0 = time.perf_counter()
    m = build_map(args.space, args.slice, geom=geom, depth=args.depth,
                  min_depth=args.min_depth, quiet=args.quiet)
    if args.output:
        m.save(args.output)
    summary, regs = _summary(m)
    summary["total_seconds"] = time.perf_counter() - t0
    if args.plot:
        from .plot import plot_map
        plot_map(m, args.plot, regs)
    print(json.dumps(summary) if args.json else _table(summary))
    return 0


def cmd_regions(args) -> int:
    from .maps import Map

    m = Map.load(args.file)
    summary, regs = _summary(m)
    if args.plot:
        from .plot import plot_map
        plot_map(m, args.plot, regs)
    print(json.dumps(summary) if args.json else _table(summary))
    return 0


def _depth(text):
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"depth {text!r} is not a whole number")
    if v < 0:
        raise argparse.ArgumentTypeError(f"depth {v} must be >= 0")
    return v


def parser() -> argparse.ArgumentParser:
    p = _Parser(prog="udom", description="Aspects, regions and uniqueness domains of "
                "the RPR-2PRR parallel robot (Chablat, Moroz, Wenger).")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    mp = sub.add_parser("map", help="subdivide a space or slice and list its regions")
    mp.add_argument("space", help="workspace or joint")
    mp.add_argument("--slice", help="fix one coordinate, e.g. y=0.5 or "
                    "alpha2=asin(1/6); without it the 3D space is mapped")
    mp.add_argument("--depth", type=_depth, default=10, help="maximum level (default 10)")
    mp.add_argument("--min-depth", type=_depth, default=None,
                    help="no leaf above this level (default min(4, depth))")
    mp.add_argument("--geometry", help="l2=3,l3=3,a=1,b=1 (the paper's, default)")
    mp.add_argument("-o", "--output", help="save the map to FILE.npz")
    mp.add_argument("--plot", help="draw the slice to FILE.png")
    mp.add_argument("--json", action="store_true", help="one JSON object on stdout")
    mp.add_argument("--quiet", action="store_true", help="no progress bar")
    mp.set_defaults(func=cmd_map)
    rg = sub.add_parser("regions", help="list the regions of a saved map")
    rg.add_argument("file")
    rg.add_argument("--json", action="store_true")
    rg.add_argument("--plot", help="draw the slice to FILE.png")
    rg.set_defaults(func=cmd_regions)
    return p


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except InputError as exc:
        sys.stderr.write(f"udom: error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("udom: interrupted; no file was left half-written\n")
        return 130


if __name__ == "__main__":
    sys.exit(main())

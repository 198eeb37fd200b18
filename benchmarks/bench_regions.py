"""Region building at scale: time and peak memory per leaf.

For each map (the 3D workspace and joint space at depths 8 and 9 by default),
one fresh process builds the map, saves it, and times ``udom map``'s regions
step (:func:`octree.regions.label_regions` with its proved joins and
:func:`octree.regions.w_aspects`, or the Q-aspects of a joint map) beside the
map's own time, in the same process, medians of ``--repeat`` runs. Peak
memory is the resident set's high-water mark of the regions step above the
resident set before it (Linux: ``/proc/self/clear_refs`` resets the mark),
divided by the leaves. The map's own arrays (about 45 bytes per leaf in 3D)
are held before the step and are not counted.

Run: ``python benchmarks/bench_regions.py [--depths 8 9] [--repeat 3]``;
writes ``benchmarks/results/regions.md`` and ``regions.json``.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))

CHILD = r"""
import json, sys, time
import numpy as np
from octree import build_map
from octree.regions import label_regions, w_aspects, q_aspects

def status(key):
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(key):
                return int(line.split()[1]) * 1024
space, depth, repeat = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
build_map(space, None, depth=5)                       # kernels loaded or compiled
label_regions(build_map(space, None, depth=5))
t_map, t_reg, peaks = [], [], []
for _ in range(repeat):
    t0 = time.perf_counter()
    m = build_map(space, None, depth=depth)
    t_map.append(time.perf_counter() - t0)
    before = status("VmRSS")
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
        reset = True
    except OSError:
        reset = False
    t0 = time.perf_counter()
    lr = label_regions(m)
    asp = w_aspects(m) if space == "workspace" else None
    if asp is None:
        q_aspects(m, 1); q_aspects(m, -1)
    t_reg.append(time.perf_counter() - t0)
    peaks.append(status("VmHWM") - before if reset else float("nan"))
    out = {"leaves": m.n_leaves,
           "reachable_regions": sum(1 for g in lr.regions if g.label.get("reachable", True)),
           "regions": len(lr.regions), "unresolved": len(lr.unresolved), "joins": lr.joins,
           "w_aspects": None if asp is None else len(asp.regions)}
    del m, lr, asp
out.update(seconds_map=t_map, seconds_regions=t_reg, peak_bytes=peaks, reset=reset)
print(json.dumps(out))
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--depths", type=int, nargs="+", default=[8, 9])
    ap.add_argument("--spaces", nargs="+", default=["workspace", "joint"])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", default=os.path.join(HERE, "results"))
    a = ap.parse_args(argv)
    rows = []
    for space in a.spaces:
        for depth in a.depths:
            with tempfile.TemporaryDirectory() as tmp:
                res = subprocess.run([sys.executable, "-c", CHILD, space, str(depth),
                                      str(a.repeat)], capture_output=True, text=True,
                                     cwd=tmp, check=True)
            r = json.loads(res.stdout.strip().splitlines()[-1])
            r.update(space=space, depth=depth)
            r["median_map"] = statistics.median(r["seconds_map"])
            r["median_regions"] = statistics.median(r["seconds_regions"])
            r["bytes_per_leaf"] = statistics.median(r["peak_bytes"]) / r["leaves"]
            rows.append(r)
            print(f"{space} depth {depth}: {r['leaves']} leaves, map {r['median_map']:.2f} s, "
                  f"regions {r['median_regions']:.2f} s "
                  f"({r['median_regions'] / r['median_map']:.2f} of the map), "
                  f"{r['bytes_per_leaf']:.0f} B/leaf at peak, {r['reachable_regions']} "
                  f"reachable regions, {r['unresolved']} unresolved", flush=True)
    machine = (f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
               f"Python {platform.python_version()}, load {os.getloadavg()[0]:.1f}")
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, "regions.json"), "w") as fh:
        json.dump({"machine": machine, "rows": rows}, fh, indent=1)
    lines = [f"Machine: {machine}. Medians of {a.repeat} runs in one fresh process per map.",
             "", "| space | depth | leaves | map s | regions s | regions / map | peak B/leaf "
             "| regions (reachable) | unresolved | joins proved | refined boxes |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['space']} | {r['depth']} | {r['leaves']} | {r['median_map']:.2f} | "
                     f"{r['median_regions']:.2f} | {r['median_regions'] / r['median_map']:.2f} | "
                     f"{r['bytes_per_leaf']:.0f} | {r['regions']} ({r['reachable_regions']}) | "
                     f"{r['unresolved']} | {r['joins']['proved']} | {r['joins']['boxes']} |")
    with open(os.path.join(a.out, "regions.md"), "w") as fh:
        fh.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

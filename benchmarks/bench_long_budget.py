"""The long fibre test's budget above a map's last level (octree.generic.long_budget).

The 3-RPR's joint slice rho1 = 17 (rho_max = 55), mapped with the long test's
whole budget on every box (``LONG_ABOVE_LAST = FULL_SYSTEM_BUDGET``: the
behaviour before the budget by level) and with the budget by level
(``LONG_ABOVE_LAST = 300``, the default), in one process, medians of
``--runs`` runs after a warm-up; the whole budget is the baseline of the same
run. Beside the times: the leaves, and the unproved leaves of the last level
with their measure (the same in both rows when the last level's proofs are).

Writes ``benchmarks/results/long_budget.md``.
"""
import argparse
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np

import octree.generic as og
from certify import fibre as fb
from certify.mechanism import load

OUT = Path(__file__).resolve().parent / "results" / "long_budget.md"


def one(p, depth, above):
    og.LONG_ABOVE_LAST = above
    t = time.perf_counter()
    m = p.build_map("joint", "rho1=17", depth=depth)
    dt = time.perf_counter() - t
    last = m.level == depth
    unproved = last & (m.proven != og.J_FULL)
    area = float(np.prod(m.region.hi - m.region.lo))
    measure = float(unproved.sum()) * area / 4.0 ** depth
    return dt, len(m.level), int(unproved.sum()), measure


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--depths", default="9,10")
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    p = og.pipeline(load("3rpr"))
    p.build_map("joint", "rho1=17", depth=5)            # compile
    default = og.LONG_ABOVE_LAST
    rows = []
    for depth in (int(d) for d in args.depths.split(",")):
        res = {}
        for _ in range(args.runs):                       # interleaved: same load on both
            for name, above in (("whole budget on every box", fb.FULL_SYSTEM_BUDGET),
                                (f"{default} cells above the last level", default)):
                res.setdefault(name, []).append(one(p, depth, above))
        base = statistics.median(r[0] for r in next(iter(res.values())))
        for name, rs in res.items():
            t = statistics.median(r[0] for r in rs)
            _, leaves, unp, meas = rs[-1]
            rows.append((depth, name, t, t / base, leaves, unp, meas))
            print(rows[-1], flush=True)
    og.LONG_ABOVE_LAST = default
    lines = [
        "# The long fibre test's budget above the last level (3-RPR joint slice rho1 = 17)",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}; medians of {args.runs} interleaved runs in one "
        "process after a warm-up (`python benchmarks/bench_long_budget.py`).",
        "",
        "| depth | long test above the last level | seconds | ratio | leaves | unproved "
        "at the last level | their measure |",
        "|---|---|---|---|---|---|---|"]
    lines += [f"| {d} | {n} | {t:.2f} | {r:.2f} | {lv} | {u} | {m:.2f} |"
              for d, n, t, r, lv, u, m in rows]
    OUT.write_text("\n".join(lines) + "\n")
    print(OUT.read_text())


if __name__ == "__main__":
    main()

"""Time the paper's slice maps against a dense grid of point labels.

Run: ``python benchmarks/bench_maps.py [--depths 8 10 12] [--repeat 5]``.
Prints a markdown table of medians (after one warm-up run) with the machine.
The full benchmark suite (Codac, plain NumPy subdivision, 3D, scaling) is
issue 6; this script measures the map engine's headline numbers only.
"""
import argparse
import os
import platform
import statistics
import time

import numpy as np

from octree import build_map
from octree.labels import point_labels
from octree.spaces import make_region
from octree.geometry import Geometry


def dense_grid(space, sl, depth):
    r = make_region(space, sl, Geometry())
    n = 2 ** depth
    u = r.lo[0] + (np.arange(n) + 0.5) * (r.hi[0] - r.lo[0]) / n
    v = r.lo[1] + (np.arange(n) + 0.5) * (r.hi[1] - r.lo[1]) / n
    U, V = np.meshgrid(u, v, indexing="ij")
    P = np.tile(r.fixed, (n * n, 1))
    P[:, r.axis_index[0]] = U.ravel()
    P[:, r.axis_index[1]] = V.ravel()
    return point_labels(space, P)


def median_time(fn, repeat):
    fn()  # warm-up (JIT, caches)
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--depths", type=int, nargs="+", default=[8, 10, 12])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--dense-max", type=int, default=10,
                    help="deepest dense grid (4**depth labelled points)")
    a = ap.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"{platform.python_implementation()} {platform.python_version()}")
    print("| slice | depth | leaves | boundary | map median s | dense grid (same Numba point labels) median s | ratio |")
    print("|---|---|---|---|---|---|---|")
    for space, sl in (("workspace", "y=0.5"), ("joint", "alpha2=asin(1/6)")):
        for d in a.depths:
            m = build_map(space, sl, depth=d)
            tm = median_time(lambda: build_map(space, sl, depth=d), a.repeat)
            if d <= a.dense_max:
                td = median_time(lambda: dense_grid(space, sl, d), a.repeat)
                dense, ratio = f"{td:.3f}", f"{td / tm:.1f}"
            else:
                dense = ratio = "-"
            print(f"| {space} {sl} | {d} | {m.n_leaves} | {int(m.boundary.sum())} | {tm:.3f} "
                  f"| {dense} | {ratio} |")


if __name__ == "__main__":
    main()

"""Maps of mechanisms given by their equations, against the RPR-2PRR's dedicated kernels.

Medians of 5 runs after a warm-up (JIT compiled), in one process:

* the paper's slice y = 1/2 (depth 10) and joint slice alpha2 = asin(1/6)
  (depth 10) with the dedicated kernels (``octree.subdivision.build_map``,
  what ``udom map`` runs for ``rpr2prr``) and with the generic pipeline on the
  same robot read from ``certify/mechanisms/rpr2prr.toml``
  (``octree.generic``): the ratio is the price of generality;
* the 3-RPR joint slice rho1 = 17 (rho_max = 55) at depths 10 and 12, against
  a NumPy grid of its real-root counts of the same resolution as depth 10
  (:mod:`octree.dense`: 1024^2 companion eigenvalue problems), the
  baseline of the same run; its boundary and unresolved measures beside;
* the five-bar's spaces.

Writes ``benchmarks/results/mechanisms.md``. ``--quick``: depth 7 (the 3-RPR at
5), 2 runs, no 3-PRR and no cold start.
"""
import argparse
import os
import platform
import statistics
import time
from pathlib import Path

from certify.mechanism import load
from octree.dense import joint_grid
from octree.generic import pipeline
from octree.subdivision import build_map


def median_time(fn, runs, warm=None):
    """Median seconds of ``runs`` calls of ``fn`` after one warm-up call (of
    ``warm`` when given: a smaller map that compiles the same kernels)."""
    (warm or fn)()
    ts = []
    for _ in range(runs):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts), out


def cold_start(depth):
    """The first ``udom map`` of the 3-RPR's slice after an install (an empty
    kernel cache: every kernel compiles) against the same command with the cache
    filled, each in a fresh process."""
    import subprocess
    import sys
    import tempfile
    cmd = [sys.executable, "-m", "octree", "map", "joint", "--mechanism", "3rpr",
           "--slice", "rho1=17", "--depth", str(depth), "--quiet"]
    out = []
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, UDOM_CACHE_DIR=cache)
        for what in ("cold cache (compiles)", "warm cache"):
            t = time.perf_counter()
            subprocess.run(cmd, env=env, check=True, capture_output=True)
            out.append((f"first udom map, 3rpr slice depth {depth}, {what}", 0,
                        time.perf_counter() - t, None))
    return out


def main(argv=None):
    """Run the benchmark; returns the markdown (``benchmarks/run.py`` calls it)."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"),
                    help="folder for mechanisms.md (default benchmarks/results)")
    a = ap.parse_args(argv)
    depth, runs = (7, 2) if a.quick else (10, 5)
    rows = []
    rpr = pipeline(load("rpr2prr"))
    for space, sl in (("workspace", "y=0.5"), ("joint", "alpha2=asin(1/6)")):
        td, md = median_time(lambda: build_map(space, sl, depth=depth), runs)
        tg, mg = median_time(lambda: rpr.build_map(space, sl, depth=depth), runs)
        rows.append((f"rpr2prr {space} {sl}, depth {depth}: dedicated", md.n_leaves, td, 1.0))
        rows.append((f"rpr2prr {space} {sl}, depth {depth}: generic", mg.n_leaves, tg, tg / td))
    r3 = pipeline(load("3rpr").with_params({"rho_max": "55"}))
    n = 2 ** depth
    tg, _ = median_time(lambda: joint_grid(r3, "rho1=17", n), max(1, runs // 2))
    rows.append((f"3rpr joint rho1=17: NumPy grid {n}^2 of real-root counts (baseline)",
                 n * n, tg, 1.0))
    for d3 in ((5,) if a.quick else (depth, depth + 2)):
        t, m = median_time(lambda: r3.build_map("joint", "rho1=17", depth=d3),
                           1 if d3 > depth else max(1, runs // 2),
                           warm=lambda: r3.build_map("joint", "rho1=17", depth=5))
        bnd = float(m.measures()[m.boundary].sum())
        rows.append((f"3rpr joint rho1=17, depth {d3} (boundary {bnd:.1f} of 3025)",
                     m.n_leaves, t, t / tg))
    if not a.quick:
        # (not in a smoke run: a new mechanism compiles its own row kernels)
        data = Path(__file__).parent.parent / "tests" / "data" / "3prr_long.toml"
        pl = pipeline(load(str(data)))
        d4 = depth - 2
        t, m = median_time(lambda: pl.build_map("joint", "rho1=17", depth=d4), 1,
                           warm=lambda: pl.build_map("joint", "rho1=17", depth=4))
        bnd = float(m.measures()[m.boundary].sum())
        rows.append((f"3prr-long joint rho1=17, depth {d4} (boundary {bnd:.1f} of 2025)",
                     m.n_leaves, t, None))
        rows += cold_start(d4 - 2)
    fb = pipeline(load("fivebar"))
    for space in ("joint", "workspace"):
        t, m = median_time(lambda: fb.build_map(space, depth=depth - 2), runs)
        rows.append((f"fivebar {space}, depth {depth - 2}", m.n_leaves, t, None))
    lines = [f"# Mechanism maps ({platform.processor() or platform.machine()}, "
             f"{os.cpu_count()} cores, medians of {runs} runs after a warm-up)", "",
             "| map | leaves | median s | ratio to baseline |", "|---|---|---|---|"]
    for name, n, t, r in rows:
        lines.append(f"| {name} | {n:,} | {t:.3f} | {'' if r is None else f'x{r:.1f}'} |")
    out = Path(a.out) / "mechanisms.md"
    out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()

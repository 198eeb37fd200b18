"""The benchmark suite: maps, certificates, analyses and their baselines.

Run: ``python benchmarks/run.py [--quick] [--out benchmarks/results]``.
Writes ``results.md`` (tables) and ``results.json`` (every number) to ``--out``,
and prints the markdown. Every time is a median over ``--repeat`` runs (5 by
default) after one warm-up run, measured in this process unless said; the
machine is described at the top. Baselines run in the same session on the
same sets:

* a dense vectorised NumPy grid at the map's finest resolution (what a user
  writes without this package): reachability and the signs of S_P and S_C at
  every cell centre, with the memory of its arrays;
* the same level-by-level subdivision in plain NumPy (no Numba), with plain
  float intervals (natural extension, no outward rounding);
* Codac's ``sivia`` (optional: ``pip install codac``), each paving in a fresh
  process, at equal minimum width, with its box counts.

Nothing here runs in the tests except a smoke run with ``--quick --only slices``.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

import numba
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)      # the companion benchmarks (kernels, mechanisms)

from certify.algebra import (PolyBank, TRIG_VARS, kernel_polynomials,  # noqa: E402
                             workspace_form, workspace_polynomials)
from certify.maps import certify_map, leaf_signs  # noqa: E402
from octree import Geometry, build_map  # noqa: E402
from octree.domains import analyze_map  # noqa: E402
from octree.refine import refine  # noqa: E402


def machine() -> dict:
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "numba_threads": numba.get_num_threads(),
            "python": platform.python_version(), "numpy": np.__version__,
            "numba": numba.__version__, "platform": platform.platform()}


def timed(fn, repeat, warmup=True):
    """(median seconds, list of seconds, last result) after one warm-up call."""
    if warmup:
        fn()
    ts, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts), ts, out


def growth(depths, values):
    """Fitted factor per level: exp of the slope of log(values) against depth."""
    d = np.asarray(depths, float)
    v = np.log(np.asarray(values, float))
    if len(d) < 2:
        return float("nan")
    return float(np.exp(np.polyfit(d, v, 1)[0]))


# --- baselines in plain NumPy -------------------------------------------------------
def _np_poly(bank, k, V):
    return bank.evaluate(4 * k, V)


def dense_grid(depth, geom=None):
    """Reachability and the signs of S_P, S_C at the 4^depth cell centres (NumPy)."""
    geom = geom or Geometry()
    bank = kernel_polynomials(geom)[0]
    n = 2 ** depth
    x = -(geom.l3 + geom.b) + (np.arange(n) + 0.5) * 2 * (geom.l3 + geom.b) / n
    p = -math.pi + (np.arange(n) + 0.5) * 2 * math.pi / n
    X, P = np.meshgrid(x, p, indexing="ij")
    C, S = np.cos(P), np.sin(P)
    V = [X, np.full_like(X, 0.5), C, S]
    reach = np.abs(X + geom.b * C) < geom.l3
    code = reach * (1 + 2 * (_np_poly(bank, 0, V) > 0) + 4 * (_np_poly(bank, 1, V) > 0))
    nbytes = sum(a.nbytes for a in (X, P, C, S, V[1], reach, code))
    return code, nbytes


def _ipow(lo, hi, e):
    a, b = lo ** e, hi ** e
    if e % 2:
        return a, b
    l = np.where((lo <= 0) & (hi >= 0), 0.0, np.minimum(a, b))
    return l, np.maximum(a, b)


def _imul(al, ah, bl, bh):
    p = np.stack([al * bl, al * bh, ah * bl, ah * bh])
    return p.min(0), p.max(0)


def _np_sign(bank, k, lo, hi):
    a, b = bank.offsets[4 * k], bank.offsets[4 * k + 1]
    sl = np.zeros(lo[0].shape)
    sh = np.zeros(lo[0].shape)
    for e, c in zip(bank.exps[a:b], bank.coef[a:b]):
        tl = np.full_like(sl, c)
        th = tl.copy()
        for j, p in enumerate(e):
            if p:
                pl, ph = _ipow(lo[j], hi[j], int(p))
                tl, th = _imul(tl, th, pl, ph)
        sl, sh = sl + tl, sh + th
    return np.where(sl > 0, 1, np.where(sh < 0, -1, 0))


def numpy_tree(depth, geom=None):
    """The slice subdivision in plain NumPy: boxes accepted when reach, S_P, S_C are decided."""
    geom = geom or Geometry()
    bank = kernel_polynomials(geom)[0]
    X0, X1, P0, P1 = -(geom.l3 + geom.b), geom.l3 + geom.b, -math.pi, math.pi
    boxes = np.zeros((1, 2), dtype=np.int64)
    offs = np.array([[0, 0], [1, 0], [0, 1], [1, 1]])
    leaves = 0
    for level in range(depth + 1):
        w = np.array([(X1 - X0), (P1 - P0)]) / 2 ** level
        xl = X0 + boxes[:, 0] * w[0]
        xh = xl + w[0]
        pl = P0 + boxes[:, 1] * w[1]
        ph = pl + w[1]
        # cos, sin over [pl, ph] by their end values and interior extrema
        cands = [np.cos(pl), np.cos(ph)]
        sands = [np.sin(pl), np.sin(ph)]
        cl, ch = np.minimum(*cands), np.maximum(*cands)
        sl, sh = np.minimum(*sands), np.maximum(*sands)
        for k in range(-2, 3):
            c0 = k * math.pi
            inside = (pl <= c0) & (c0 <= ph)
            cl = np.where(inside & (k % 2 != 0), -1.0, cl)
            ch = np.where(inside & (k % 2 == 0), 1.0, ch)
            s0 = c0 + math.pi / 2
            inside = (pl <= s0) & (s0 <= ph)
            sl = np.where(inside & (k % 2 != 0), -1.0, sl)
            sh = np.where(inside & (k % 2 == 0), 1.0, sh)
        wl, wh = xl + geom.b * cl, xh + geom.b * ch
        out = (wh <= -geom.l3) | (wl >= geom.l3)
        inn = (wl > -geom.l3) & (wh < geom.l3)
        lo = [xl, np.full_like(xl, 0.5), cl, sl]
        hi = [xh, np.full_like(xl, 0.5), ch, sh]
        ok = out | (inn & (_np_sign(bank, 0, lo, hi) != 0) & (_np_sign(bank, 1, lo, hi) != 0))
        leaf = ok if level >= 4 else np.zeros(len(boxes), bool)
        if level == depth:
            leaf[:] = True
        leaves += int(leaf.sum())
        boxes = ((2 * boxes[~leaf])[:, None, :] + offs[None]).reshape(-1, 2)
        if not len(boxes):
            break
    return leaves


# --- Codac ------------------------------------------------------------------------
CODAC_SCRIPT = r"""
import json, sys, time
from codac import *
which, eps = sys.argv[1], float(sys.argv[2])
x = VectorVar(2)
X, P = x[0], x[1]
c, s, y = cos(P), sin(P), 0.5
sp = y*c - X*s - s*X + s*c
sc = (4*y**4 + 36*s*y**3 + (32*X*X + 35*c*c + 108 + 184*X*c)*y*y
      - 6*s*(c*c - 18 + 14*X*c + 40*X*X)*y + (c + 4*X + 3)*(c + 4*X - 3)*(c - 2*X)*(c - 2*X))
g = sp if which == "sp" else sc
f = AnalyticFunction([x], vec(g, X + c))
Y = IntervalVector([[0, oo], [-3, 3]])
X0 = IntervalVector([[-4, 4], [-3.141592653589793, 3.141592653589793]])
t = time.perf_counter()
p = sivia(X0, f, Y, eps)
dt = time.perf_counter() - t
print(json.dumps({"seconds": dt, "inner": len(p.boxes(PavingInOut.inner)),
                  "boundary": len(p.boxes(PavingInOut.bound)),
                  "outer_complement": len(p.boxes(PavingInOut.outer_complem))}))
"""


def codac_sivia(which, eps):
    """One Codac paving in a fresh process (Codac never frees a paving)."""
    # installed, not imported: importing Codac sets this process's rounding mode
    # upwards, which changed every later map of the suite (the mechanisms' leaf
    # counts of earlier runs) and which our maps now refuse
    import importlib.util
    if importlib.util.find_spec("codac") is None:
        return None
    r = subprocess.run([sys.executable, "-c", CODAC_SCRIPT, which, str(eps)],
                       capture_output=True, text=True, timeout=900)
    if r.returncode != 0:
        return {"error": r.stderr.strip().splitlines()[-1] if r.stderr else "failed"}
    return json.loads(r.stdout)


def ours_sivia(which, level):
    """Our rigorous classification of {reachable and S_P > 0} or {... S_C > 0} to a level.

    Boxes are split until reachability and the sign of the polynomial are
    proved (outward rounding, natural and mean-value forms) or the level is
    reached; returns (inner, boundary, outer) box counts.
    """
    base = build_map("workspace", "y=0.5", depth=0)
    boxes = np.zeros((1, 2), dtype=np.int64)
    offs = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], dtype=np.int64)
    inner = outer = 0
    col = 1 if which == "sp" else 2
    for lev in range(level + 1):
        s = leaf_signs(base, np.full(len(boxes), lev), boxes)
        if which == "sc":
            # S_C's sign is evaluated only where S_P's is proved: prove it alone
            s = _sc_signs(base, lev, boxes, s)
        yes = (s[:, 0] == 1) & (s[:, col] == 1)
        no = (s[:, 0] == -1) | ((s[:, 0] == 1) & (s[:, col] == -1))
        inner += int(yes.sum())
        outer += int(no.sum())
        rest = ~(yes | no)
        if lev == level:
            return inner, int(rest.sum()), outer
        boxes = ((2 * boxes[rest])[:, None, :] + offs[None]).reshape(-1, 2)


_BANKS = {}


def _sc_signs(base, lev, boxes, s):
    """Signs with S_C proved on its own (the box test tries S_C only where S_P is
    decided): a bank holding S_C's form in both places."""
    if "sc" not in _BANKS:
        sc = workspace_polynomials(base.geom).sc
        _BANKS["sc"] = PolyBank.from_flint(workspace_form(sc) + workspace_form(sc), TRIG_VARS)
    both = _BANKS["sc"]
    t = leaf_signs(base, np.full(len(boxes), lev), boxes, bank=both)
    out = s.copy()
    out[:, 2] = t[:, 1]
    return out


# --- the suite ------------------------------------------------------------------
def run(args):
    res = {"machine": machine(), "repeat": args.repeat}
    only = set(args.only.split(",")) if args.only else None

    def want(k):
        return only is None or k in only

    rep = args.repeat
    if want("slices"):
        rows = []
        depths = range(8, 11 if args.quick else 15)
        for space, sl in (("workspace", "y=0.5"), ("joint", "alpha2=asin(1/6)")):
            for d in depths:
                med, ts, m = timed(lambda: build_map(space, sl, depth=d), rep)
                rows.append({"space": space, "slice": sl, "depth": d, "median_s": med,
                             "leaves": m.n_leaves, "boundary": int(m.boundary.sum())})
        res["slices"] = rows
    if want("3d"):
        rows = []
        for space in ("workspace", "joint"):
            for d in range(5, 7 if args.quick else 10):
                # depth 8 and 9 take 3-45 s a run: fewer runs, and the kernels are
                # compiled by then (no warm-up run)
                r = rep if d <= 7 else (2 if d == 8 else 1)
                med, ts, m = timed(lambda: build_map(space, None, depth=d), r, warmup=d <= 7)
                rows.append({"space": space, "depth": d, "median_s": med, "runs": r,
                             "leaves": m.n_leaves, "boundary": int(m.boundary.sum())})
                del m
        res["3d"] = rows
    if want("baselines"):
        rows = []
        for d in range(8, 11 if args.quick else 13):
            med_map, _, m = timed(lambda: build_map("workspace", "y=0.5", depth=d), rep)
            med_grid, _, (code, nbytes) = timed(lambda: dense_grid(d), max(1, rep if d < 12 else 2))
            med_np, _, np_leaves = timed(lambda: numpy_tree(d), max(1, rep if d < 12 else 2))
            rows.append({"depth": d, "map_s": med_map, "map_leaves": m.n_leaves,
                         "dense_numpy_s": med_grid, "dense_cells": int(code.size),
                         "dense_bytes": int(nbytes), "numpy_tree_s": med_np,
                         "numpy_tree_leaves": np_leaves,
                         "speedup_vs_dense": med_grid / med_map,
                         "speedup_vs_numpy_tree": med_np / med_map})
        res["baselines"] = rows
    if want("certify"):
        rows = []
        for space, sl in (("workspace", "y=0.5"), ("joint", "alpha2=asin(1/6)")):
            m = build_map(space, sl, depth=10 if args.quick else 12)
            for threads in (1, numba.config.NUMBA_NUM_THREADS):
                numba.set_num_threads(threads)
                med, _, c = timed(lambda: certify_map(m), rep)
                numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
                rows.append({"space": space, "depth": m.depth, "threads": threads,
                             "leaves": m.n_leaves, "median_s": med,
                             "leaves_per_s_per_core": m.n_leaves / med / threads,
                             "contradicted": int((c.status == -1).sum())})
            m10 = build_map(space, sl, depth=10)
            med, _, (rm, rc, _) = timed(lambda: refine(m10, levels=2 if args.quick else 4),
                                        max(1, min(rep, 3)))
            rows.append({"space": space, "depth": 10, "refine_levels": 2 if args.quick else 4,
                         "refine_s": med, "leaves_after": rm.n_leaves,
                         "certified_measure": rc.summary(rm)["certified_measure_fraction"]})
        res["certify"] = rows
    if want("analysis"):
        rows = []
        for sl, d in (("y=0.5", 10), (None, 5 if args.quick else 6)):
            m = build_map("workspace", sl, depth=d)
            med, _, an = timed(lambda: analyze_map(m), max(1, min(rep, 3)))
            rows.append({"slice": sl or "3D", "depth": d, "map_s": m.seconds,
                         "analysis_s": med, "uniqueness_domains": len(an.domains)})
        res["analysis"] = rows
    if want("threads"):
        rows = []
        for sl, d in (("y=0.5", 10 if args.quick else 12), (None, 5 if args.quick else 7)):
            for threads in (1, numba.config.NUMBA_NUM_THREADS):
                numba.set_num_threads(threads)
                med, _, m = timed(lambda: build_map("workspace", sl, depth=d), rep)
                rows.append({"slice": sl or "3D", "depth": d, "threads": threads,
                             "median_s": med})
            numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
        res["threads"] = rows
    if want("startup"):
        res["startup"] = startup()
    if want("codac"):
        rows = []
        for eps, level in ((0.01, 10), (0.0025, 12), (0.000625, 14))[: 1 if args.quick else 3]:
            for which in ("sp", "sc"):
                cd = codac_sivia(which, eps)
                med, _, (inn, bnd, out) = timed(lambda: ours_sivia(which, level), rep)
                width = 8 / 2 ** level
                rows.append({"set": f"reachable and S_{which[1].upper()} > 0", "eps": eps,
                             "ours_level": level, "ours_max_width": width, "ours_s": med,
                             "ours_boxes": inn + bnd + out, "ours_boundary": bnd,
                             "codac": cd})
        res["codac"] = rows
    # the two companion benchmarks, so that one command runs the whole suite: the
    # polynomial kernels (interpreted, compiled, naive, the box tests' runtime
    # kernel) and the maps of the mechanisms given by their equations (3-RPR
    # slice, five-bar); each writes its own kernels.md / mechanisms.md
    if want("kernels"):
        import bench_kernels
        res["kernels_md"] = bench_kernels.main(
            ["--out", args.out] + (["--boxes", "20000", "--repeat", "5", "--no-compile-times"]
                                   if args.quick else []))
    if want("mechanisms"):
        import bench_mechanisms
        res["mechanisms_md"] = bench_mechanisms.main(
            ["--out", args.out] + (["--quick"] if args.quick else []))
    return res


def startup():
    """JIT compile time, cold and cached, and the CLI's cold start, in fresh processes."""
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, UDOM_CACHE_DIR=cache)
        env.pop("NUMBA_CACHE_DIR", None)
        cmd = [sys.executable, "-m", "octree", "map", "workspace", "--slice", "y=0.5",
               "--depth", "10", "--quiet", "--json"]
        for name in ("cold_cache_s", "warm_cache_s"):
            t = time.perf_counter()
            subprocess.run(cmd, env=env, capture_output=True, check=True)
            out[name] = time.perf_counter() - t
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "octree", "--help"], env=env,
                       capture_output=True, check=True)
        out["cli_help_s"] = time.perf_counter() - t
    # peak memory with the kernels already compiled (compiling takes more)
    code = ("import resource; from octree import build_map; "
            "build_map('workspace', None, depth=7); "
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)")
    for _ in range(2):   # the first run may compile; the second is measured
        peak = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              check=True)
    out["peak_rss_3d_depth7_mib"] = int(peak.stdout.strip()) / 1024
    return out


def markdown(res) -> str:
    m = res["machine"]
    L = [f"Machine: {m['cpu']}, {m['cores']} cores, {m['numba_threads']} Numba threads, "
         f"Python {m['python']}, NumPy {m['numpy']}, Numba {m['numba']}. "
         f"Medians of {res['repeat']} runs after a warm-up.", ""]
    if "slices" in res:
        L += ["### 2D slices", "", "| space | depth | median s | leaves | boundary |",
              "|---|---:|---:|---:|---:|"]
        for r in res["slices"]:
            L.append(f"| {r['space']} | {r['depth']} | {r['median_s']:.4f} | {r['leaves']} | "
                     f"{r['boundary']} |")
        for sp in ("workspace", "joint"):
            rows = [r for r in res["slices"] if r["space"] == sp]
            L.append(f"\n{sp}: growth per level, leaves x{growth([r['depth'] for r in rows], [r['leaves'] for r in rows]):.2f}, "
                     f"time x{growth([r['depth'] for r in rows], [r['median_s'] for r in rows]):.2f}")
        L.append("")
    if "3d" in res:
        L += ["### 3D", "", "| space | depth | median s | runs | leaves | boundary |",
              "|---|---:|---:|---:|---:|---:|"]
        for r in res["3d"]:
            L.append(f"| {r['space']} | {r['depth']} | {r['median_s']:.3f} | {r['runs']} | "
                     f"{r['leaves']} | {r['boundary']} |")
        for sp in ("workspace", "joint"):
            rows = [r for r in res["3d"] if r["space"] == sp]
            L.append(f"\n{sp} 3D: growth per level, leaves x{growth([r['depth'] for r in rows], [r['leaves'] for r in rows]):.2f}")
        L.append("")
    if "baselines" in res:
        L += ["### Baselines (workspace slice y = 1/2, same finest resolution)", "",
              "| depth | map s | dense NumPy grid s | grid MiB | NumPy subdivision s | map vs grid | map vs NumPy tree |",
              "|---:|---:|---:|---:|---:|---:|---:|"]
        for r in res["baselines"]:
            L.append(f"| {r['depth']} | {r['map_s']:.4f} | {r['dense_numpy_s']:.3f} | "
                     f"{r['dense_bytes'] / 2**20:.0f} | {r['numpy_tree_s']:.3f} | "
                     f"x{r['speedup_vs_dense']:.0f} | x{r['speedup_vs_numpy_tree']:.0f} |")
        L.append("")
    if "certify" in res:
        L += ["### Certification", "", "| space | depth | threads | leaves | median s | leaves/s/core | refine |",
              "|---|---:|---:|---:|---:|---:|---|"]
        for r in res["certify"]:
            if "refine_s" in r:
                L.append(f"| {r['space']} | {r['depth']} | | | | | +{r['refine_levels']} levels in "
                         f"{r['refine_s']:.2f} s, {r['leaves_after']} leaves, "
                         f"{100 * r['certified_measure']:.3f} % certified |")
            else:
                L.append(f"| {r['space']} | {r['depth']} | {r['threads']} | {r['leaves']} | "
                         f"{r['median_s']:.3f} | {r['leaves_per_s_per_core']:.3g} | |")
        L.append("")
    if "analysis" in res:
        L += ["### Uniqueness analysis", "", "| slice | depth | map s | analysis s | domains |",
              "|---|---:|---:|---:|---:|"]
        for r in res["analysis"]:
            L.append(f"| {r['slice']} | {r['depth']} | {r['map_s']:.3f} | {r['analysis_s']:.3f} | "
                     f"{r['uniqueness_domains']} |")
        L.append("")
    if "threads" in res:
        L += ["### Threads", "", "| map | depth | threads | median s |", "|---|---:|---:|---:|"]
        for r in res["threads"]:
            L.append(f"| {r['slice']} | {r['depth']} | {r['threads']} | {r['median_s']:.4f} |")
        L.append("")
    if "startup" in res:
        s = res["startup"]
        L += ["### Start-up (fresh processes)", "",
              f"- first `udom map` after install (empty JIT cache): {s['cold_cache_s']:.1f} s",
              f"- the same with the on-disk cache: {s['warm_cache_s']:.2f} s",
              f"- `udom --help`: {s['cli_help_s']:.2f} s",
              f"- peak memory, 3D workspace depth 7: {s['peak_rss_3d_depth7_mib']:.0f} MiB", ""]
    if "codac" in res:
        L += ["### Codac `sivia` (fresh process each) against our rigorous classification", "",
              "| set | eps | Codac s | Codac boxes (in/bnd/out) | ours s (level, width) | our boxes (bnd) | speed-up |",
              "|---|---:|---:|---|---|---|---:|"]
        for r in res["codac"]:
            c = r["codac"]
            if not c or "error" in c:
                ctext, sp = ("not installed" if c is None else c["error"]), "-"
                cs = "-"
            else:
                ctext = f"{c['inner']}/{c['boundary']}/{c['outer_complement']}"
                cs = f"{c['seconds']:.3f}"
                sp = f"x{c['seconds'] / r['ours_s']:.0f}"
            L.append(f"| {r['set']} | {r['eps']} | {cs} | {ctext} | {r['ours_s']:.4f} "
                     f"({r['ours_level']}, {r['ours_max_width']:.2e}) | {r['ours_boxes']} "
                     f"({r['ours_boundary']}) | {sp} |")
        L.append("")
    if "kernels_md" in res:
        L += ["", "## Polynomial kernels (benchmarks/bench_kernels.py, same run)", "",
              res["kernels_md"]]
    if "mechanisms_md" in res:
        L += ["", "## Mechanisms given by their equations (benchmarks/bench_mechanisms.py, "
              "same run)", "", res["mechanisms_md"]]
    return "\n".join(L)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="small depths (a smoke run)")
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--only", help="comma-separated sections: slices,3d,baselines,certify,"
                   "analysis,threads,startup,codac,kernels,mechanisms")
    p.add_argument("--out", default=os.path.join(HERE, "results"))
    args = p.parse_args(argv)
    res = run(args)
    os.makedirs(args.out, exist_ok=True)
    old = os.path.join(args.out, "results.json")
    if args.only and os.path.exists(old):
        # a partial run updates its sections of the saved results
        with open(old) as fh:
            saved = json.load(fh)
        saved.update(res)
        res = saved
    md = markdown(res)
    with open(os.path.join(args.out, "results.md"), "w") as fh:
        fh.write(md + "\n")
    with open(os.path.join(args.out, "results.json"), "w") as fh:
        json.dump(res, fh, indent=1)
    print(md)


if __name__ == "__main__":
    main()

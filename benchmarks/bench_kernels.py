"""Box rates of the bank kernels: interpreted, compiled, naive.

Run: ``python benchmarks/bench_kernels.py [--boxes N] [--repeat R] [--out DIR]``.
Writes ``kernels.md`` and ``kernels.json`` to ``--out`` (``benchmarks/results``)
and prints the markdown.

For each bank (the paper's workspace slice y = 0.5, its joint slice alpha2 =
asin(1/6), and the two 3D banks) the same boxes go through three serial
kernels, one thread each:

* **interpreted**: :func:`certify.codegen.interpret_block`, the rigorous
  interpreter the box tests run today (a power table per box, then a loop over
  the monomial list with a sign branch per product);
* **compiled**: :func:`certify.codegen.compile_bank`, the generated
  straight-line rigorous kernel (outward rounded, enclosed constants);
* **naive**: the same generated code with no rounding at all (plain float
  intervals, ``rigorous=False``): NOT rigorous, the roofline reference;
* **runtime, one box**: :func:`certify.codegen.compile_runtime`
  (coefficients at run time, one box per call through its first-class
  function pointer), in a loop that copies each box in and each enclosure
  out: what the box tests called before their blocks;
* **runtime, block**: the kernel the box tests call
  (:func:`certify.codegen.compile_block`: coefficients at run time, the
  same code in loops over the boxes, structure of arrays).

Boxes: ``--boxes`` random boxes of the bank's domain
(:func:`certify.codegen.default_domain`), widths from a half to 2^-12 of it
(:func:`certify.codegen.sample_boxes`, a seed apart from the generator's), as
structure-of-arrays float64. Each kernel is run once to warm up, then the
three are run in turn ``--repeat`` times (so a change of load on the shared
machine hits all three alike); rates are medians, ratios are medians of the
per-round ratios. Cold compile time: a fresh process with an empty kernel
folder (Numba's cache of the interpreter's kernels as a user has it), then a
second process loading the cached module. The load average (``uptime``) is
recorded beside every bank.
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
import time

import numba
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

from certify import codegen  # noqa: E402
from certify.algebra import kernel_polynomials, slice_bank  # noqa: E402
from certify.geometry import Geometry  # noqa: E402

BANKS = [
    ("workspace slice y=0.5", 0, "y=0.5"),
    ("joint slice alpha2=asin(1/6)", 1, "alpha2=asin(1/6)"),
    ("workspace 3D", 0, None),
    ("joint 3D", 1, None),
]

COMPILE_SCRIPT = r"""
import json, sys, time
t0 = time.perf_counter()
sys.path.insert(0, sys.argv[1])
from certify import codegen
from certify.algebra import slice_bank
from certify.geometry import Geometry
space, sl = int(sys.argv[2]), (sys.argv[3] or None)
bank = slice_bank(space, sl, Geometry())
t1 = time.perf_counter()
a = codegen.compile_bank(bank)
b = codegen.compile_bank(bank, rigorous=False)
print(json.dumps({"import_s": t1 - t0, "rigorous_s": a.compile_seconds, "rigorous_generated": a.generated,
                  "naive_s": b.compile_seconds, "naive_generated": b.generated}))
"""


def lscpu_model() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10).stdout
        for line in out.splitlines():
            if line.startswith("Model name"):
                return line.split(":", 1)[1].strip()
    except (OSError, subprocess.SubprocessError):
        pass
    return platform.processor() or "unknown"


def load() -> str:
    try:
        with open("/proc/loadavg") as fh:
            return " ".join(fh.read().split()[:3])
    except OSError:
        return "n/a"


def bank_of(space, sl):
    return slice_bank(space, sl, Geometry()) if sl else kernel_polynomials(Geometry())[space]


def compile_times(space, sl):
    """Cold compile (empty kernel folder) and warm load, each in a fresh process."""
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, UDOM_KERNEL_DIR=d)
        out = {}
        for phase in ("cold", "warm"):
            r = subprocess.run([sys.executable, "-c", COMPILE_SCRIPT, ROOT, str(space), sl or ""],
                               capture_output=True, text=True, env=env, timeout=600)
            if r.returncode != 0:
                raise RuntimeError(r.stderr)
            out[phase] = json.loads(r.stdout)
        return out


@numba.njit(cache=False)
def _one_box_loop(kern, cf, L, H, OL, OH):
    """The runtime kernel box by box, as a box test calls it (boxes copied in,
    enclosures copied out); returns the boxes it refused (outside its fast path)."""
    nv, n = L.shape
    npoly = OL.shape[0]
    vl, vh = np.empty(nv), np.empty(nv)
    ol, oh = np.empty(npoly), np.empty(npoly)
    refused = 0
    for i in range(n):
        for j in range(nv):
            vl[j] = L[j, i]
            vh[j] = H[j, i]
        refused += kern(vl, vh, cf, ol, oh)
        for k in range(npoly):
            OL[k, i] = ol[k]
            OH[k, i] = oh[k]
    return refused


def bench_bank(name, space, sl, n, repeat):
    bank = bank_of(space, sl)
    npoly = len(bank.offsets) - 1
    t = time.perf_counter()
    _, forms = codegen.generate_source(bank)
    gen_s = time.perf_counter() - t
    rig = codegen.compile_bank(bank)
    naive = codegen.compile_bank(bank, rigorous=False)
    rt = codegen.compile_runtime(bank)
    rb = codegen.compile_block(bank)
    L, H = codegen.sample_boxes(codegen.default_domain(bank.names), n, seed=777)
    OL = np.empty((npoly, n))
    OH = np.empty((npoly, n))
    dmax = max(int(bank.dmax), 1)
    runs = {
        "interpreted": lambda: codegen.interpret_block(bank.exps, bank.clo, bank.chi,
                                                       bank.offsets, dmax, L, H, OL, OH),
        "compiled": lambda: rig.kernel(L, H, OL, OH),
        "naive": lambda: naive.kernel(L, H, OL, OH),
        "runtime": lambda: _one_box_loop(rt.kernel, rt.cf, L, H, OL, OH),
        "block": lambda: rb.box(L, H, n, rb.cf, OL, OH),
    }
    # widths: compiled against interpreted on these boxes
    runs["interpreted"]()
    IL, IH = OL.copy(), OH.copy()
    runs["compiled"]()
    with np.errstate(all="ignore"):
        ratio = (OH - OL) / np.maximum(IH - IL, 1e-300)
    for f in runs.values():
        f()                                   # warm-up
    ts = {k: [] for k in runs}
    load_before = load()
    for _ in range(repeat):
        for k, f in runs.items():
            t = time.perf_counter()
            f()
            ts[k].append(time.perf_counter() - t)
    load_after = load()
    rate = {k: n / statistics.median(v) for k, v in ts.items()}
    def per_round(a, b):
        return statistics.median(x / y for x, y in zip(ts[a], ts[b]))

    def spread(a, b):
        r = [x / y for x, y in zip(ts[a], ts[b])]
        return [min(r), max(r)]
    return {
        "bank": name, "variables": list(bank.names), "polynomials": npoly,
        "terms": [int(bank.offsets[k + 1] - bank.offsets[k]) for k in range(npoly)],
        "forms": [f["form"] for f in forms], "boxes": n, "repeat": repeat,
        "rate": rate, "seconds": ts,
        "compiled_vs_interpreted": per_round("interpreted", "compiled"),
        "naive_vs_compiled": per_round("compiled", "naive"),
        "naive_vs_interpreted": per_round("interpreted", "naive"),
        "runtime_vs_interpreted": per_round("interpreted", "runtime"),
        "naive_vs_runtime": per_round("runtime", "naive"),
        "block_vs_runtime": per_round("runtime", "block"),
        "naive_vs_block": per_round("block", "naive"),
        "naive_vs_block_range": spread("block", "naive"),
        "compiled_vs_interpreted_range": spread("interpreted", "compiled"),
        "naive_vs_compiled_range": spread("compiled", "naive"),
        "width_ratio_median": [float(np.nanmedian(ratio[k])) for k in range(npoly)],
        "width_ratio_max": [float(np.nanmax(ratio[k])) for k in range(npoly)],
        "generate_s": gen_s, "load_before": load_before, "load_after": load_after,
    }


def markdown(res) -> str:
    m = res["machine"]
    out = [f"Machine: {m['cpu']} (lscpu), {m['cores']} cores, shared with other agents; "
           f"Python {m['python']}, NumPy {m['numpy']}, Numba {m['numba']}. "
           f"Serial kernels, one thread each. {res['boxes']} random boxes per bank "
           f"(widths 2^-1 .. 2^-12 of the domain), medians of {res['repeat']} rounds after a "
           f"warm-up, the three kernels in turn in each round. Run {res['date']}.",
           "",
           "### Box rate (boxes/s per thread) and ratios in the same run", "",
           "Ratios: median over the rounds of the per-round ratio (its range over the "
           "rounds in brackets).", "",
           "| bank | polys (terms) | interpreted | compiled | naive (not rigorous) "
           "| compiled / interpreted | naive / compiled | runtime, one box | runtime / "
           "interpreted | naive / runtime | runtime, block | block / one box "
           "| naive / block | load (1, 5, 15 min) |",
           "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for r in res["banks"]:
        out.append(f"| {r['bank']} | {r['polynomials']} ({sum(r['terms'])}) "
                   f"| {r['rate']['interpreted']:.3g} | {r['rate']['compiled']:.3g} "
                   f"| {r['rate']['naive']:.3g} | x{r['compiled_vs_interpreted']:.1f} "
                   f"({r['compiled_vs_interpreted_range'][0]:.1f}-"
                   f"{r['compiled_vs_interpreted_range'][1]:.1f}) "
                   f"| x{r['naive_vs_compiled']:.2f} ({r['naive_vs_compiled_range'][0]:.2f}-"
                   f"{r['naive_vs_compiled_range'][1]:.2f}) "
                   f"| {r['rate']['runtime']:.3g} | x{r['runtime_vs_interpreted']:.1f} "
                   f"| x{r['naive_vs_runtime']:.1f} "
                   f"| {r['rate']['block']:.3g} | x{r['block_vs_runtime']:.1f} "
                   f"| x{r['naive_vs_block']:.2f} ({r['naive_vs_block_range'][0]:.2f}-"
                   f"{r['naive_vs_block_range'][1]:.2f}) "
                   f"| {r['load_before']} / {r['load_after']} |")
    out += ["", "### Compile time (fresh processes)", "",
            "| bank | generation s | cold compile, rigorous s | cold compile, naive s "
            "| warm load (cached) s |", "|---|---:|---:|---:|---:|"]
    for r in res["banks"]:
        c = r["compile"]
        out.append(f"| {r['bank']} | {r['generate_s']:.2f} | {c['cold']['rigorous_s']:.1f} "
                   f"| {c['cold']['naive_s']:.1f} | {c['warm']['rigorous_s']:.2f} |")
    out += ["", "### Enclosure width, compiled / interpreted, per polynomial (same boxes)", "",
            "| bank | evaluation order chosen | median | max |", "|---|---|---|---|"]
    for r in res["banks"]:
        out.append(f"| {r['bank']} | {', '.join(r['forms'])} "
                   f"| {', '.join(f'{v:.2f}' for v in r['width_ratio_median'])} "
                   f"| {', '.join(f'{v:.2f}' for v in r['width_ratio_max'])} |")
    out += ["", "Forms: `power` is the interpreter's order (monomials of tight powers); "
            "`horner(i,j,..)` a sparse Horner scheme in the variables of those indices, "
            "the power form below. Widths below 1 are tighter than the interpreter."]
    # the project's speed aims that this benchmark measures, read off the numbers above
    within = [r["bank"] for r in res["banks"] if r["naive_vs_compiled"] <= 3.0]
    within_b = [r["bank"] for r in res["banks"] if r["naive_vs_block"] <= 3.0]
    cold = [r for r in res["banks"] if r["compile"]["cold"]["rigorous_s"] < 10.0]
    out += ["", "### Speed aims measured here", "",
            f"- rigorous within 3 times the naive kernel's box rate: met for "
            f"{len(within)} of {len(res['banks'])} banks ({', '.join(within) or 'none'}) by the "
            f"baked kernel; by the block kernel the box tests call, {len(within_b)} of "
            f"{len(res['banks'])} ({', '.join(within_b) or 'none'}).",
            (f"- cold compile under 10 s per bank: {len(cold)} of {len(res['banks'])} banks, "
             f"at the load averages shown (2 cores shared; Numba's type inference and "
             f"lowering take most of it, LLVM under 1 s)."
             if all(r["compile"]["cold"]["rigorous_s"] == r["compile"]["cold"]["rigorous_s"]
                    for r in res["banks"])
             else "- cold compile: not measured in this run (--no-compile-times)."),
            "- the naive kernel rounds nothing; its enclosures can miss the exact value "
            "(tests/test_codegen.py shows the rigorous one does not), so its rate is a "
            "ceiling, not an alternative."]
    return "\n".join(out) + "\n"


def main(argv=None):
    """Run the benchmark; returns the markdown (``benchmarks/run.py`` calls it)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--boxes", type=int, default=200_000)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--out", default=os.path.join(HERE, "results"))
    ap.add_argument("--only", default=None, help="comma-separated bank indices (0-3)")
    ap.add_argument("--no-compile-times", action="store_true")
    args = ap.parse_args(argv)
    if args.repeat < 5:
        ap.error("--repeat must be at least 5")
    res = {"machine": {"cpu": lscpu_model(), "cores": os.cpu_count(),
                       "python": platform.python_version(), "numpy": np.__version__,
                       "numba": numba.__version__},
           "boxes": args.boxes, "repeat": args.repeat,
           "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "banks": []}
    which = [int(i) for i in args.only.split(",")] if args.only else range(len(BANKS))
    for i in which:
        name, space, sl = BANKS[i]
        r = bench_bank(name, space, sl, args.boxes, args.repeat)
        r["compile"] = ({"cold": {"rigorous_s": float("nan"), "naive_s": float("nan")},
                         "warm": {"rigorous_s": float("nan")}} if args.no_compile_times
                        else compile_times(space, sl))
        res["banks"].append(r)
        print(f"{name}: done (load {r['load_after']})", file=sys.stderr)
    md = markdown(res)
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "kernels.md"), "w") as fh:
        fh.write(md)
    with open(os.path.join(args.out, "kernels.json"), "w") as fh:
        json.dump(res, fh, indent=1)
    print(md)
    return md


if __name__ == "__main__":
    main()

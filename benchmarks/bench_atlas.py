"""The atlas on Dask: speed-up with 1 and 2 workers, cost per design, scheduler overhead.

In one run, on this machine:

* a cold start: a ``LocalCluster`` of N workers (one thread each) and its
  first, warm-cache design (the worker imports udom and loads the Numba
  kernels from the on-disk cache);
* the scheduler's overhead per task: ``run_atlas`` over a grid of trivial
  designs (a function returning a row at once), so everything but the design:
  submit, schedule, run, return, the Parquet part files; and bare
  ``client.submit`` of a no-op for comparison;
* the RPR-2PRR atlas ``a x b`` (slice alpha2 = asin(1/6), workspace slice
  y = 1/2, depth 6 by default) on 1 and on 2 workers: wall time, designs per
  second, the mean time of a design inside its task, the speed-up.

From these, the time of a 1000 x 1000 atlas on M machines of C cores:
``max(1e6 * design / (M * C * efficiency), 1e6 * burst)``, with the efficiency
measured here (the 2-worker speed-up over what a control of two pure-Python
loops got from the machine at the time) and ``burst`` the cost per task
of trivial tasks submitted all at once: the client and the scheduler handle
tasks one after another, a floor that does not shrink with more machines.

Writes ``benchmarks/results/atlas.md`` and ``atlas.json``. ``--quick``: a 3 x 2
grid at depth 4, 40 trivial tasks. The machine is shared: the load average
is recorded beside the timings.
"""
import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

from certify.mechanism import load
from octree.atlas import AtlasSpec, parse_vary, read_atlas, run_atlas


def trivial(spec, values, *, numba_threads=None):
    """A design that costs nothing: what is left of a task is the overhead."""
    row = {n: float(values[n]) for n in spec.names}
    row.update(status="ok", seconds=0.0, finished=time.time())
    return row


def noop(x):
    return x


LOOP = "s = 0\nfor i in range(20_000_000):\n    s += i\n"


def parallelism(n: int = 2) -> float:
    """How many cores this machine gives us now: a pure-Python loop alone, then
    ``n`` copies at once (separate interpreters), ``n * t_alone / t_together``.
    On a shared machine this is often well below ``n``."""
    import subprocess
    import sys
    t = time.perf_counter()
    subprocess.run([sys.executable, "-c", LOOP], check=True)
    alone = time.perf_counter() - t
    t = time.perf_counter()
    procs = [subprocess.Popen([sys.executable, "-c", LOOP]) for _ in range(n)]
    for p in procs:
        p.wait()
    together = time.perf_counter() - t
    return n * alone / together


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--grid", default=None, help="the a x b grid, e.g. 6x4")
    ap.add_argument("--depth", type=int, default=None)
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"))
    args = ap.parse_args()
    import distributed
    na, nb = (int(v) for v in (args.grid or ("3x2" if args.quick else "6x4")).split("x"))
    depth = args.depth or (4 if args.quick else 6)
    n_trivial = 40 if args.quick else 400
    mech = load("rpr2prr")
    spec = AtlasSpec(mech, parse_vary(f"a=1/2:3/2:{na},b=1/2:3/2:{nb}", mech),
                     "alpha2=asin(1/6)", "y=0.5", depth)
    tspec = AtlasSpec(mech, parse_vary(f"a=1/2:3/2:{n_trivial}", mech), "alpha2=asin(1/6)")
    res = {"machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                       "platform": platform.platform(),
                       "load_average_start": os.getloadavg()},
           "grid": [na, nb], "depth": depth, "runs": []}
    tmp = Path(tempfile.mkdtemp(prefix="udom-bench-atlas-"))
    res["parallelism_before"] = parallelism()
    for workers in (1, 2):
        t = time.perf_counter()
        with distributed.LocalCluster(n_workers=workers, threads_per_worker=1,
                                      processes=True, dashboard_address=":0") as cluster, \
                distributed.Client(cluster) as c:
            start = time.perf_counter() - t
            # warm: imports and kernels in every worker (one small design each)
            warm = AtlasSpec(mech, parse_vary(f"a=1:2:{workers}", mech),
                             "alpha2=asin(1/6)", "y=0.5", depth)
            t = time.perf_counter()
            run_atlas(warm, tmp / f"warm{workers}.parquet", client=c, quiet=True)
            first = time.perf_counter() - t
            # overhead: trivial designs through the whole machinery, and bare tasks
            t = time.perf_counter()
            run_atlas(tspec, tmp / f"trivial{workers}.parquet", client=c, quiet=True,
                      design=trivial)
            per_task = (time.perf_counter() - t) / n_trivial
            t = time.perf_counter()
            distributed.wait(c.map(noop, range(n_trivial), pure=False))
            bare = (time.perf_counter() - t) / n_trivial
            # throughput without a window: submitted one by one, all in flight (the
            # client's and the scheduler's cost per task, which bounds a big cluster)
            t = time.perf_counter()
            fs = [c.submit(noop, i, pure=False) for i in range(4 * n_trivial)]
            submit = (time.perf_counter() - t) / len(fs)
            distributed.wait(fs)
            burst = (time.perf_counter() - t) / len(fs)
            # the atlas
            t = time.perf_counter()
            run_atlas(spec, tmp / f"atlas{workers}.parquet", client=c, quiet=True)
            wall = time.perf_counter() - t
        rows = read_atlas(tmp / f"atlas{workers}.parquet").to_pylist()
        inside = sum(r["seconds"] for r in rows) / len(rows)
        res["runs"].append({"workers": workers, "cluster_start_s": start,
                            "first_designs_s": first, "overhead_per_task_s": per_task,
                            "bare_task_s": bare, "submit_s": submit, "burst_task_s": burst,
                            "designs": len(rows), "wall_s": wall,
                            "designs_per_s": len(rows) / wall, "design_s": inside,
                            "statuses": sorted({r["status"] for r in rows}),
                            "load_average": os.getloadavg()})
    res["parallelism_after"] = parallelism()
    r1, r2 = res["runs"]
    speedup = r1["wall_s"] / r2["wall_s"]
    # the code's scaling against what the machine gave two processes at the time
    # (on an idle 2-core machine the control is 2 and this is speedup / 2)
    cores = 0.5 * (res["parallelism_before"] + res["parallelism_after"])
    eff = min(1.0, speedup / cores)
    design = r1["design_s"]
    # the client and scheduler handle tasks one after another: however many
    # workers, a million tasks take at least a million burst costs
    floor = 1e6 * max(r["burst_task_s"] for r in res["runs"])
    est = {}
    for machines, cores in ((1, 2), (1, 32), (10, 32), (100, 32)):
        workers = machines * cores
        secs = 1e6 * design / (workers * eff)
        est[f"{machines}x{cores}"] = max(secs, floor)
    res.update(speedup=speedup, efficiency=eff, estimate_1000x1000_s=est,
               scheduler_floor_s=floor)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "atlas.json").write_text(json.dumps(res, indent=1))
    lines = ["# The atlas on Dask (benchmarks/bench_atlas.py)", "",
             f"RPR-2PRR, grid {na} x {nb} of (a, b) in [1/2, 3/2]^2, slice alpha2 = asin(1/6), "
             f"workspace slice y = 1/2, depth {depth}; {os.cpu_count()} cores, shared with "
             f"other jobs (load average {res['machine']['load_average_start'][0]:.1f} at the "
             "start): timings are under load.", "",
             "| workers | cluster start (s) | first design per worker (s) | overhead per task "
             "(ms) | bare task (ms) | submit (ms) | burst task (ms) | designs | wall (s) | "
             "designs/s | design inside its task (s) | load avg |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in res["runs"]:
        lines.append(f"| {r['workers']} | {r['cluster_start_s']:.1f} | "
                     f"{r['first_designs_s']:.1f} | {1e3 * r['overhead_per_task_s']:.1f} | "
                     f"{1e3 * r['bare_task_s']:.1f} | {1e3 * r['submit_s']:.2f} | "
                     f"{1e3 * r['burst_task_s']:.2f} | {r['designs']} | {r['wall_s']:.1f} | "
                     f"{r['designs_per_s']:.2f} | {r['design_s']:.2f} | "
                     f"{r['load_average'][0]:.1f} |")
    lines += ["", f"Speed-up 1 -> 2 workers: {speedup:.2f}. Control: two pure-Python loops "
              f"at once ran {res['parallelism_before']:.2f} (before) and "
              f"{res['parallelism_after']:.2f} (after) times as fast as one, the cores this "
              f"machine gave two processes; efficiency {eff:.2f} = speed-up / control.", "",
              "A 1000 x 1000 atlas: max(1e6 x design / (workers x efficiency), 1e6 x burst "
              f"task), with design = {design:.2f} s (one worker), the efficiency measured "
              f"above, and a scheduler floor of {floor / 3600:.2f} h:", "",
              "| machines x cores | hours |", "|---|---|"]
    for k, s in est.items():
        lines.append(f"| {k} | {s / 3600:.1f} |")
    (out / "atlas.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()

"""Design-space atlas: a grid of geometries, each analysed, computed on Dask.

``udom atlas --mechanism M --vary a=0.25:2:40,b=0.25:2:40 --slice
"alpha2=asin(1/6)" -o atlas.parquet`` varies one or two geometry parameters
over a grid (the others fixed) and records, for every design, the certified
cusp count of a joint slice, the measure of each region of constant number of
direct kinematic (DKP) solutions in that slice and the largest such number,
and, with ``--workspace-slice``, the W-aspects, basic regions and uniqueness
domains of each working mode (Chablat, Moroz and Wenger, sections III-IV,
asked over a parameter space as Baili, Wenger and Chablat, ICRA 2004, did for
orthogonal 3R manipulators and Manubens et al., JMR 2012, for degenerate
3-RPR designs).

Pieces
------
* :class:`Axis`, :func:`parse_vary`: the grid, exact (``start:stop:count``).
* :class:`AtlasSpec`: the mechanism with its fixed parameters, the grid, the
  slices, the map depth and the cusp search's box budget.
* :func:`run_design`: one design, never raises (a failure is the row's
  ``status = "error"`` with a one-line ``message``).
* :func:`run_atlas`: every design of the grid on a ``dask.distributed``
  cluster (a ``LocalCluster`` by default), written to Parquet as it finishes;
  an interrupted atlas resumes from its files.
* :func:`read_atlas`, :func:`plot_atlas`, :func:`refine_boundary`.
* :func:`add_parser`, :func:`cmd_atlas`: the ``udom atlas`` command.

The Parquet layout
------------------
Rows are buffered and written as small part files to ``NAME.parquet.parts/``
(each written to a temporary name and renamed, so a part is whole or absent)
every ``flush_rows`` designs or ``flush_seconds`` seconds; a run that
finishes compacts the parts and any earlier ``NAME.parquet`` into one file
``NAME.parquet`` (again written aside and renamed) and removes the parts.
A run stopped at any moment (Ctrl-C, a killed client, a lost machine) keeps
every design of every written part; :func:`read_atlas` reads the file and the
parts together, and the next run computes only the designs missing from both.
The rejected alternative, one ``pyarrow.parquet.ParquetWriter`` appending row
groups to one file, writes the footer only at ``close()``: a killed run
leaves an unreadable file and loses everything. A dataset directory without
compaction would leave a million-design atlas as thousands of files.

Every design appears once: rows are deduplicated on the varied parameters'
values (the earliest finished row wins) whenever the atlas is read or
compacted. Grid values are exact fractions converted once to float64, so the
same design always has the same key, also when a grid is refined on resume
(``a=0.25:2:8`` then ``a=0.25:2:15`` recomputes only the new points).
"""
from __future__ import annotations

import json
import logging
import math
import os
import shutil
import sys
import time
import uuid
from dataclasses import dataclass, field, replace
from fractions import Fraction
from functools import lru_cache
from itertools import islice, product
from pathlib import Path

from certify.errors import InputError
from certify.mechanism import DEFAULT, Mechanism, exact_number, load, parse_vary_terms

#: file format version, in each file's schema metadata
FORMAT = 1
#: schema metadata key holding the atlas settings (JSON)
META_KEY = b"udom_atlas"
#: a part is written after this many finished designs ...
FLUSH_ROWS = 256
#: ... or after this many seconds, whichever comes first
FLUSH_SECONDS = 10.0
#: default map depth of the joint slice and the workspace slice
DEFAULT_DEPTH = 6
#: Okabe and Ito's colour-blind safe palette (Wong, Nature Methods 8, 441, 2011)
OKABE_ITO = ("#E69F00", "#56B4E9", "#009E73", "#F0E442", "#0072B2", "#D55E00",
             "#CC79A7", "#999999", "#000000")


# --- the grid ----------------------------------------------------------------
@dataclass(frozen=True)
class Axis:
    """One varied parameter: ``count`` values from ``start`` to ``stop``, exact.

    Examples
    --------
    >>> [str(v) for v in Axis("a", Fraction(1, 4), Fraction(2), 3).values()]
    ['1/4', '9/8', '2']
    """

    name: str
    start: Fraction
    stop: Fraction
    count: int

    def values(self) -> list:
        if self.count == 1:
            return [self.start]
        step = (self.stop - self.start) / (self.count - 1)
        return [self.start + i * step for i in range(self.count)]

    def text(self) -> str:
        return f"{self.name}={self.start}:{self.stop}:{self.count}"


def parse_vary(text: str, mech: Mechanism, fixed=()) -> tuple:
    """``"a=0.25:2:40,b=0.25:2:40"`` -> two :class:`Axis`, checked against ``mech``.

    Start and stop are exact decimals or fractions; count is a whole number
    >= 1. At most two parameters, each a parameter of ``mech`` and not also
    fixed by ``--param``.

    Examples
    --------
    >>> from certify.mechanism import load
    >>> [a.text() for a in parse_vary("a=1/4:2:8", load("rpr2prr"))]
    ['a=1/4:2:8']
    """
    if not text or not text.strip():
        raise InputError("--vary needs NAME=START:STOP:COUNT, e.g. --vary a=0.25:2:40")
    axes = []
    for part, name, bits in parse_vary_terms(text, mech, fixed, 3,
                                             "NAME=START:STOP:COUNT, e.g. a=0.25:2:40"):
        start, stop = exact_number(bits[0]), exact_number(bits[1])
        try:
            count = int(bits[2])
        except ValueError:
            raise InputError(f"--vary {part!r}: count {bits[2]!r} is not a whole number")
        if count < 1:
            raise InputError(f"--vary {part!r}: count must be >= 1")
        if count > 1 and start == stop:
            raise InputError(f"--vary {part!r}: {count} values need start != stop")
        axes.append(Axis(name, start, stop, count))
    if len(axes) > 2:
        raise InputError("--vary takes one or two parameters (an atlas is a line or a "
                         "plane of designs)")
    return tuple(axes)


@lru_cache(maxsize=1)
def _paper_equations() -> tuple:
    return load(DEFAULT).equations


def is_paper_robot(mech: Mechanism) -> bool:
    """The RPR-2PRR (whatever its parameters): its cusps have a dedicated search."""
    return mech.name == DEFAULT and mech.equations == _paper_equations()


@dataclass(frozen=True)
class AtlasSpec:
    """What an atlas computes: everything but the grid is the same for each design.

    Parameters
    ----------
    mechanism : Mechanism
        With its fixed parameters set (``load(M).with_params(fixed)``).
    axes : tuple of Axis
        One or two varied parameters.
    slice : str or None
        The joint slice of the cusp search and of the DKP-count map
        (``alpha2=asin(1/6)`` for the RPR-2PRR, ``rho1=17`` for the 3-RPR);
        None for a 2-DOF mechanism.
    workspace_slice : str or None
        With it, each design's W-aspects, basic regions and uniqueness
        domains (:func:`octree.report.analyze_mechanism`).
    depth : int
        Depth of both maps.
    max_boxes : int or None
        Box budget of the cusp search (None: the search's default); a design
        whose search runs out of it has ``status = "undecided"``.
    """

    mechanism: Mechanism
    axes: tuple
    slice: str | None = None
    workspace_slice: str | None = None
    depth: int = DEFAULT_DEPTH
    max_boxes: int | None = None

    @property
    def names(self) -> tuple:
        return tuple(a.name for a in self.axes)

    @property
    def size(self) -> int:
        return math.prod(a.count for a in self.axes)

    def designs(self):
        """Every design of the grid, ``{name: Fraction}``, the last axis fastest
        (an iterator: a million designs are never held at once)."""
        return (dict(zip(self.names, vals))
                for vals in product(*(a.values() for a in self.axes)))

    def settings(self) -> dict:
        """What must agree for two runs to share a file (the grid need not)."""
        fixed = {k: str(v) for k, v in self.mechanism.params if k not in self.names}
        return {"format": FORMAT, "mechanism": self.mechanism.name,
                "equations": dict(self.mechanism.equations), "fixed": fixed,
                "vary": list(self.names), "slice": self.slice,
                "workspace_slice": self.workspace_slice, "depth": self.depth,
                "max_boxes": self.max_boxes}


def key_of(values: dict, names) -> tuple:
    """The deduplication key of a design: its varied parameters as float64."""
    return tuple(float(values[n]) for n in names)


# --- one design --------------------------------------------------------------
def _one_line(exc: BaseException) -> str:
    text = f"{type(exc).__name__}: {exc}".strip().splitlines()[0]
    return text[:300]


def _worker_name() -> str | None:
    try:
        from distributed import get_worker
        return get_worker().address
    except (ImportError, ValueError):
        return None


def run_design(spec: AtlasSpec, values: dict, *, numba_threads: int | None = None) -> dict:
    """Analyse one design; never raises.

    Parameters
    ----------
    spec : AtlasSpec
    values : dict
        The varied parameters, ``{name: Fraction or str}``.
    numba_threads : int, optional
        Threads of Numba's parallel kernels during the design (restored
        after). :func:`run_atlas` passes 1: the cluster already runs one
        design per core, and ``prange`` threads on top would oversubscribe it.

    Returns
    -------
    dict, one row of the atlas (see :func:`schema`). ``status`` is ``ok``
    (the cusp search excluded every other point of the slice), ``undecided``
    (it did not: its budget ran out or a box stayed undecided; ``cusps`` is
    then the number certified so far, a lower bound), or ``error`` with a
    one-line ``message``.

    Examples
    --------
    >>> from certify.mechanism import load
    >>> spec = AtlasSpec(load("fivebar"), parse_vary("d=4/5:4/5:1", load("fivebar")),
    ...                  depth=4)
    >>> row = run_design(spec, {"d": "4/5"})
    >>> row["status"], row["cusps"], row["cusps_certified"]
    ('ok', 0, True)
    """
    t0 = time.perf_counter()
    row = {n: float(Fraction(values[n])) for n in spec.names}
    row.update(cusps=None, cusps_certified=None, undecided_boxes=None, max_dkp=None,
               dkp_measure=None, boundary_measure=None, w_aspects=None,
               basic_regions=None, uniqueness_domains=None, status="error", message=None)
    prev = None
    mech = None
    try:
        if numba_threads is not None:
            import numba
            prev = numba.get_num_threads()
            numba.set_num_threads(min(numba_threads, numba.config.NUMBA_NUM_THREADS))
        mech = spec.mechanism.with_params({n: str(values[n]) for n in spec.names})
        row.update(_cusps(spec, mech))
        row.update(_dkp_map(spec, mech))
        if spec.workspace_slice is not None:
            row.update(_workspace(spec, mech))
        row["status"] = "ok" if row["cusps_certified"] else "undecided"
        if row["status"] == "undecided":
            row["message"] = (f"{row['undecided_boxes']} part(s) of the slice undecided "
                              "by the cusp search; cusps is a lower bound")
    except Exception as exc:       # a failing design never stops the atlas
        row["status"], row["message"] = "error", _one_line(exc)
    finally:
        if prev is not None:
            import numba
            numba.set_num_threads(prev)
    row["seconds"] = time.perf_counter() - t0
    row["worker"] = _worker_name()
    row["finished"] = time.time()
    return row


def _cusps(spec: AtlasSpec, mech: Mechanism) -> dict:
    """The certified cusp search of the joint slice (the RPR-2PRR's own search
    for the RPR-2PRR, as ``udom cusps`` runs it; :mod:`certify.triple` otherwise)."""
    budget = {} if spec.max_boxes is None else {"max_boxes": spec.max_boxes}
    if is_paper_robot(mech):
        from certify.cusps import find_cusps
        from certify.geometry import Geometry
        p = mech.param_values
        geom = Geometry(*(float(p[k]) for k in ("l2", "l3", "a", "b")))
        out = find_cusps(spec.slice, geom, **budget)
    else:
        from certify.triple import find_cusps
        out = find_cusps(mech, spec.slice, **budget)
    return {"cusps": len(out["cusps"]), "cusps_certified": bool(out["excluded_elsewhere"]),
            "undecided_boxes": len(out["undecided"])}


def _dkp_map(spec: AtlasSpec, mech: Mechanism) -> dict:
    """Measure of the regions of each DKP count in the joint slice (fast map)."""
    from .generic import pipeline
    from .regions import mechanism_summary
    pipe = pipeline(mech)
    m = pipe.build_map("joint", spec.slice, depth=spec.depth, quiet=True)
    s = mechanism_summary(m)
    by = {}
    for r in s["regions"]:
        n = int(r["label"]["dkp"])
        by[n] = by.get(n, 0.0) + float(r["measure"])
    return {"max_dkp": max((n for n, v in by.items() if v > 0), default=0),
            "dkp_measure": [{"dkp": n, "measure": by[n]} for n in sorted(by)],
            "boundary_measure": float(s["boundary_measure"])}


def _workspace(spec: AtlasSpec, mech: Mechanism) -> dict:
    """W-aspects, basic regions and uniqueness domains per working mode."""
    from .report import analyze_mechanism
    ws = None if spec.workspace_slice == "all" else spec.workspace_slice
    out = analyze_mechanism(mech, ws, depth=spec.depth, quiet=True)
    modes = out["modes"]
    return {"w_aspects": [int(e["w_aspects"]) for e in modes],
            "basic_regions": [len(e["basic_regions"]) for e in modes],
            "uniqueness_domains": [len(e["domains"]) for e in modes]}


# --- Parquet -----------------------------------------------------------------
def schema(spec: AtlasSpec):
    """The atlas's Arrow schema, with the settings in its metadata.

    ``max_dkp`` and ``dkp_measure`` come from the fast map of the joint slice
    at the atlas's depth: a region narrower than its leaves is missed, so
    ``max_dkp`` is a lower bound that can grow with the depth (at a = b = 1
    the 4-solution region of the paper's Fig. 7 appears at depth 6, not 5).
    Per working mode lists (``w_aspects``, ``basic_regions``,
    ``uniqueness_domains``) follow the derivation's order of working modes
    (``udom derive``); they are null without a workspace slice.
    """
    import pyarrow as pa
    per_mode = pa.list_(pa.int32())
    fields = [pa.field(n, pa.float64(), nullable=False) for n in spec.names]
    fields += [pa.field("cusps", pa.int32()), pa.field("cusps_certified", pa.bool_()),
               pa.field("undecided_boxes", pa.int32()), pa.field("max_dkp", pa.int32()),
               pa.field("dkp_measure", pa.list_(pa.struct([("dkp", pa.int32()),
                                                           ("measure", pa.float64())]))),
               pa.field("boundary_measure", pa.float64()),
               pa.field("w_aspects", per_mode), pa.field("basic_regions", per_mode),
               pa.field("uniqueness_domains", per_mode),
               pa.field("seconds", pa.float64()),
               pa.field("status", pa.string(), nullable=False),
               pa.field("message", pa.string()), pa.field("worker", pa.string()),
               pa.field("finished", pa.timestamp("us", tz="UTC"))]
    return pa.schema(fields, metadata={META_KEY: json.dumps(spec.settings()).encode()})


def parts_dir(path) -> Path:
    """Where the part files of ``path`` are kept while an atlas runs."""
    path = Path(path)
    return path.with_name(path.name + ".parts")


def _write_atomic(table, target: Path) -> None:
    import pyarrow.parquet as pq
    tmp = target.with_name(f".{target.name}.{uuid.uuid4().hex}.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, target)


def _table(rows, sch):
    import pyarrow as pa
    from datetime import datetime, timezone
    rows = [dict(r, finished=datetime.fromtimestamp(r["finished"], timezone.utc))
            if isinstance(r.get("finished"), float) else r for r in rows]
    return pa.Table.from_pylist(rows, schema=sch)


def _files(path: Path) -> list:
    files = [path] if path.is_file() else []
    d = parts_dir(path)
    if d.is_dir():
        files += sorted(p for p in d.glob("part-*.parquet"))
    return files


def read_settings(path) -> dict | None:
    """The settings recorded in an atlas (file or parts), or None if there is none."""
    import pyarrow.parquet as pq
    files = _files(Path(path))
    if not files:
        return None
    meta = pq.read_schema(files[0]).metadata or {}
    if META_KEY not in meta:
        raise InputError(f"{files[0]} is not an atlas written by udom atlas")
    return json.loads(meta[META_KEY])


def read_atlas(path):
    """The atlas at ``path`` (its file and any parts of an unfinished run), one row
    per design (the earliest finished row of a design wins), in grid order.

    Returns
    -------
    pyarrow.Table (``.to_pylist()`` gives one dict per design; ``.column(name)
    .to_numpy()`` a column).
    """
    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.parquet as pq
    path = Path(path)
    files = _files(path)
    if not files:
        raise InputError(f"no atlas at {path}")
    settings = read_settings(path)
    tables = [pq.read_table(f) for f in files]
    sch = tables[0].schema
    t = pa.concat_tables([x.cast(sch) for x in tables])
    names = settings["vary"]
    if t.num_rows == 0:
        return t
    order = pc.sort_indices(t, [("finished", "ascending")])
    t = t.take(order)
    keys = list(zip(*(t.column(n).to_pylist() for n in names)))
    seen, keep = set(), []
    for i, k in enumerate(keys):
        if k not in seen:
            seen.add(k)
            keep.append(i)
    t = t.take(pa.array(keep, pa.int64()))
    return t.take(pc.sort_indices(t, [(n, "ascending") for n in names]))


def _compact(path: Path) -> None:
    """Merge the file and the parts of ``path`` into one file; remove the parts."""
    t = read_atlas(path)
    _write_atomic(t, path)
    shutil.rmtree(parts_dir(path), ignore_errors=True)


def remove_atlas(path) -> None:
    """Delete an atlas file and its parts (``--overwrite``)."""
    path = Path(path)
    if path.is_file():
        path.unlink()
    shutil.rmtree(parts_dir(path), ignore_errors=True)


# --- the run -----------------------------------------------------------------
def _connect(client, scheduler, workers, stack):
    """A ``distributed.Client``: the one given, one to ``scheduler``, or one to a new
    ``LocalCluster`` of ``workers`` single-threaded processes (default: the cores)."""
    if client is not None:
        return client
    from distributed import Client, LocalCluster
    if scheduler is not None:
        try:
            return stack.enter_context(Client(scheduler, timeout="20s"))
        except (OSError, TimeoutError) as exc:
            raise InputError(f"--scheduler {scheduler}: cannot connect ({_one_line(exc)})")
    n = workers or os.cpu_count() or 1
    # one thread per worker: the kernels hold the GIL in places (flint, the
    # Python of the search), so processes, not threads, scale; the dashboard on
    # any free port (8787 may be taken on a shared machine); the cluster's logs
    # at ERROR only: its WARNING at shutdown ("Worker process still alive after
    # 4 s, killing": a worker busy in a kernel when the run ends) reached the
    # user's terminal or pipe, though every result is already written
    cluster = stack.enter_context(LocalCluster(n_workers=n, threads_per_worker=1,
                                               processes=True, dashboard_address=":0",
                                               silence_logs=logging.ERROR))
    return stack.enter_context(Client(cluster))


@dataclass
class _Buffer:
    path: Path
    schema: object
    flush_rows: int
    flush_seconds: float
    rows: list = field(default_factory=list)
    last: float = field(default_factory=time.monotonic)
    parts: int = 0

    def add(self, row) -> None:
        self.rows.append(row)
        if (len(self.rows) >= self.flush_rows
                or time.monotonic() - self.last >= self.flush_seconds):
            self.flush()

    def flush(self) -> None:
        if self.rows:
            d = parts_dir(self.path)
            d.mkdir(exist_ok=True)
            name = f"part-{time.time_ns():020d}-{uuid.uuid4().hex[:8]}.parquet"
            _write_atomic(_table(self.rows, self.schema), d / name)
            self.parts += 1
            self.rows = []
        self.last = time.monotonic()


def run_atlas(spec: AtlasSpec, path, *, client=None, scheduler: str | None = None,
              workers: int | None = None, overwrite: bool = False, quiet: bool = False,
              design=run_design, batch: int = 1, flush_rows: int = FLUSH_ROWS,
              flush_seconds: float = FLUSH_SECONDS) -> dict:
    """Compute every design of ``spec`` missing from the atlas at ``path``, on Dask.

    Parameters
    ----------
    spec : AtlasSpec
    path : str or Path
        ``NAME.parquet``; parts go to ``NAME.parquet.parts/`` while it runs.
    client : distributed.Client, optional
        Use this client (its cluster is left running).
    scheduler : str, optional
        Address of a running scheduler (a real cluster); else a
        ``LocalCluster`` of ``workers`` processes is started and closed.
    workers : int, optional
        Worker processes of the local cluster, one thread each (default:
        the cores).
    overwrite : bool
        Delete an existing atlas first; otherwise its designs are kept and
        not recomputed (its settings must agree with ``spec``'s).
    quiet : bool
        No progress bar (tqdm, on stderr: designs done and the rate).
    design : callable
        ``design(spec, values, numba_threads=1) -> row``; :func:`run_design`
        (tests and benchmarks pass others).
    batch : int
        Designs per task (default 1). The client and the scheduler handle
        tasks one at a time, a few milliseconds each: a cluster of thousands
        of cores finishing designs of a second needs several per task.

    Returns
    -------
    dict: ``file``, ``designs`` (rows in the file), ``grid``, ``computed``,
    ``resumed`` (grid designs found already done), ``by_status``, ``seconds``,
    ``workers``.

    Notes
    -----
    ``batch`` designs are one task (``client.submit``), at most a few tasks per
    worker thread in flight, collected with ``as_completed``. A worker that dies
    (killed, out of memory, a lost machine) takes its running tasks with it;
    the scheduler reruns them elsewhere (``distributed.scheduler.allowed-failures``
    times, 3 by default; past that the design is recorded as an ``error``
    naming the ``KilledWorker``). Rows reach the file only from the client, so
    a design computed twice (a rerun racing a late result) is written once.
    """
    from contextlib import ExitStack
    from distributed import as_completed
    path = Path(path)
    t0 = time.perf_counter()
    if overwrite:
        remove_atlas(path)
    old = read_settings(path)
    if old is not None and old != spec.settings():
        raise InputError(f"{path} holds an atlas with other settings; give --overwrite "
                         "or another -o")
    done = set()
    if old is not None:
        done = set(zip(*(read_atlas(path).column(n).to_pylist() for n in spec.names)))
    resumed = sum(key_of(v, spec.names) in done for v in spec.designs()) if done else 0
    todo = (v for v in spec.designs() if key_of(v, spec.names) not in done)
    computed = 0
    sch = schema(spec)
    # what travels to the workers: the mechanism's fields only (its cached
    # derived views hold python-flint contexts, which do not pickle)
    wire = replace(spec, mechanism=replace(spec.mechanism))
    buf = _Buffer(path, sch, flush_rows, flush_seconds)
    n_workers = 0
    if resumed < spec.size:
        from tqdm.auto import tqdm
        with ExitStack() as stack:
            c = _connect(client, scheduler, workers, stack)
            threads = sum(c.nthreads().values()) or 1
            n_workers = len(c.nthreads())
            # a bounded window of tasks: a million futures at once would cost
            # the scheduler memory and time before the first result comes back
            window = max(4, 3 * threads)
            it = todo
            pending = {}

            def chunk():
                return list(islice(it, batch))

            def submit(vs):
                f = c.submit(_run_batch, design, wire, vs, pure=False)
                pending[f.key] = vs
                return f

            ac = as_completed()
            for _ in range(window):
                vs = chunk()
                if not vs:
                    break
                ac.add(submit(vs))
            # no bar into a pipe or a file (`udom atlas ... 2>&1 | tail`): a
            # terminal only, as the maps' bars (octree.subdivision.progress)
            bar = tqdm(total=spec.size, initial=resumed, unit="design", file=sys.stderr,
                       disable=quiet or not sys.stderr.isatty(), smoothing=0.1)
            try:
                for fut in ac:
                    vs = pending.pop(fut.key)
                    try:
                        rows = fut.result()
                    except Exception as exc:   # e.g. KilledWorker: the task killed workers
                        rows = []
                        for v in vs:
                            row = {n: float(Fraction(v[n])) for n in spec.names}
                            row.update(status="error", message=_one_line(exc),
                                       finished=time.time())
                            rows.append(row)
                    for row in rows:
                        buf.add(row)
                    computed += len(rows)
                    bar.update(len(rows))
                    nxt = chunk()
                    if nxt:
                        ac.add(submit(nxt))
            finally:
                buf.flush()      # what finished is kept, also on Ctrl-C
                bar.close()
    if parts_dir(path).is_dir():
        _compact(path)
    t = read_atlas(path)
    statuses = t.column("status").to_pylist()
    return {"file": str(path), "designs": t.num_rows, "grid": spec.size,
            "computed": computed, "resumed": resumed,
            "by_status": {s: statuses.count(s) for s in ("ok", "undecided", "error")},
            "seconds": time.perf_counter() - t0, "workers": n_workers}


def _run_batch(design, spec, values_list, numba_threads=1) -> list:
    """One task: the rows of a few designs (each design never raises)."""
    return [design(spec, v, numba_threads=numba_threads) for v in values_list]


# --- refinement ----------------------------------------------------------------
def refine_boundary(spec: AtlasSpec, lo: dict, hi: dict, *, steps: int = 6,
                    column: str = "cusps") -> dict:
    """Bisect the segment from design ``lo`` to design ``hi`` (whose ``column``
    differ) to bracket where the value changes, running the designs here.

    Returns ``{"lo": row, "hi": row, "rows": every row computed}``: two
    designs ``|hi - lo| / 2**steps`` apart with different values. Only a
    bracket: between two designs the value may change more than once, and a
    change is located to the spacing of the designs, not proved.
    """
    lo = {n: Fraction(lo[n]) for n in spec.names}
    hi = {n: Fraction(hi[n]) for n in spec.names}
    rlo, rhi = run_design(spec, lo), run_design(spec, hi)
    if rlo[column] == rhi[column]:
        raise InputError(f"{column} is {rlo[column]} at both ends; nothing to bisect")
    rows = [rlo, rhi]
    for _ in range(steps):
        mid = {n: (lo[n] + hi[n]) / 2 for n in spec.names}
        r = run_design(spec, mid)
        rows.append(r)
        if r["status"] != "ok":
            break
        if r[column] == rlo[column]:
            lo, rlo = mid, r
        else:
            hi, rhi = mid, r
    return {"lo": rlo, "hi": rhi, "rows": rows}


# --- the picture ---------------------------------------------------------------
def _edges(v):
    """Cell edges around sorted grid values (midpoints; half a step at the ends)."""
    import numpy as np
    v = np.asarray(v, dtype=float)
    if v.size == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])


def plot_atlas(atlas, out, *, column: str = "cusps", mark: dict | None = None,
               title: str | None = None, box=None, points=None,
               points_label: str = "refined boundary",
               mark_label: str = "paper's geometry") -> None:
    """Draw an atlas: the design line or plane coloured by ``column``.

    One colour per value (Okabe-Ito, colour-blind safe), black lines on the
    boundaries between cells of different value, hatched cells for
    ``undecided`` designs (the count shown is a lower bound), crossed white
    cells for ``error``, and a star at ``mark`` (e.g. the paper's geometry).

    Parameters
    ----------
    atlas : path or pyarrow.Table
    out : str or Path
        PNG file.
    column : str
        A whole-number column; a per-working-mode list is drawn by its
        largest entry.
    mark : dict, optional
        A design to mark, ``{name: value}``.
    box : ((x0, x1), (y0, y1)), optional
        A dashed rectangle (a sub-range of the plane, e.g. another atlas's).
    points : sequence of (x, y), optional
        Designs to dot, e.g. the brackets of :func:`refine_boundary`.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    t = read_atlas(atlas) if not hasattr(atlas, "column") else atlas
    settings = json.loads(t.schema.metadata[META_KEY])
    names = settings["vary"]
    cols = {n: np.asarray(t.column(n).to_numpy(), dtype=float) for n in names}
    # a per-working-mode list (w_aspects, uniqueness_domains) is drawn by its largest
    # entry
    val = np.array([np.nan if v is None else (max(v) if isinstance(v, list) else v)
                    for v in t.column(column).to_pylist()], dtype=float)
    status = np.array(t.column("status").to_pylist())
    xs = np.unique(cols[names[0]])
    ys = np.unique(cols[names[1]]) if len(names) == 2 else np.array([0.0])
    Z = np.full((ys.size, xs.size), np.nan)
    S = np.full((ys.size, xs.size), "missing", dtype=object)
    ix = np.searchsorted(xs, cols[names[0]])
    iy = np.searchsorted(ys, cols[names[1]]) if len(names) == 2 else np.zeros_like(ix)
    Z[iy, ix], S[iy, ix] = val, status
    levels = sorted(int(v) for v in np.unique(val[np.isfinite(val)]))
    if not levels:
        levels = [0]
    cmap = ListedColormap([OKABE_ITO[i % len(OKABE_ITO)] for i in range(len(levels))])
    cmap = cmap.with_extremes(bad="white")
    norm = BoundaryNorm(np.arange(len(levels) + 1) - 0.5, cmap.N)
    idx = np.full(Z.shape, np.nan)
    for k, lev in enumerate(levels):
        idx[Z == lev] = k
    two_d = len(names) == 2
    ex = _edges(xs)
    # a line of designs: the value on the vertical axis over cells of its colour
    ey = _edges(ys) if two_d else np.array([levels[0] - 0.5, levels[-1] + 0.5])
    fig, ax = plt.subplots(figsize=(6.4, 5.6) if two_d else (7.5, 3.2))
    # thin white edges show the designs; the thick black ones the changes of value
    ax.pcolormesh(ex, ey, np.ma.masked_invalid(idx), cmap=cmap, norm=norm,
                  edgecolors="white", linewidth=0.3 if xs.size * ys.size < 2500 else 0,
                  alpha=1.0 if two_d else 0.55)
    if box is not None:
        (x0, x1), (y0, y1) = box
        ax.add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ls="--",
                                   lw=1.2, edgecolor="k"))
    for (j, i) in zip(*np.nonzero(S == "undecided")):
        ax.add_patch(plt.Rectangle((ex[i], ey[j]), ex[i + 1] - ex[i], ey[j + 1] - ey[j],
                                   fill=False, hatch="///", edgecolor="k", lw=0))
    for (j, i) in zip(*np.nonzero(S == "error")):
        ax.plot([0.5 * (ex[i] + ex[i + 1])], [0.5 * (ey[j] + ey[j + 1])], "kx", ms=5)
    # boundaries between cells of different value (undecided cells count with
    # their lower bound; a hatched cell next to a line says the line may move)
    for j in range(ys.size):
        for i in range(xs.size - 1):
            a, b = Z[j, i], Z[j, i + 1]
            if np.isfinite(a) and np.isfinite(b) and a != b:
                ax.plot([ex[i + 1]] * 2, [ey[j], ey[j + 1]], "k-", lw=1.6)
    for j in range(ys.size - 1):
        for i in range(xs.size):
            a, b = Z[j, i], Z[j + 1, i]
            if np.isfinite(a) and np.isfinite(b) and a != b:
                ax.plot([ex[i], ex[i + 1]], [ey[j + 1]] * 2, "k-", lw=1.6)
    if not two_d:
        ax.plot(xs, Z[0], "k-", drawstyle="steps-mid", lw=0.8)
        ax.plot(xs, Z[0], "ko", ms=3.5)
        ax.set_yticks(levels)
        ax.set_ylabel(column)
    else:
        ax.set_ylabel(names[1])
    ax.set_xlabel(names[0])
    handles = [Patch(facecolor=cmap(k), alpha=1.0 if two_d else 0.55,
                     label=f"{column} = {lev}")
               for k, lev in enumerate(levels)]
    if (S == "undecided").any():
        handles.append(Patch(facecolor="white", hatch="///", edgecolor="k",
                             label="undecided (lower bound)"))
    if (S == "error").any():
        handles.append(plt.Line2D([], [], color="k", marker="x", ls="", label="error"))
    if mark:
        mx = float(mark[names[0]])
        my = (float(mark[names[1]]) if two_d
              else float(Z[0, int(np.argmin(np.abs(xs - mx)))]))
        h, = ax.plot([mx], [my], marker="*", ms=16, mfc="white", mec="k", ls="",
                     label=mark_label + " " + ", ".join(f"{n}={float(mark[n]):g}"
                                                         for n in names))
        handles.append(h)
    if points:
        px, py = zip(*points)
        h, = ax.plot(px, py, "o", ms=4, mfc="k", mec="white", mew=0.6, ls="",
                     label=points_label)
        handles.append(h)
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0),
              fontsize=8, frameon=False)
    fixed = ", ".join(f"{k}={float(Fraction(v)):g}" for k, v in settings["fixed"].items())
    ax.set_title(title or f"{settings['mechanism']}: {column}, slice {settings['slice']}"
                 + (f"\n{fixed}" if fixed else ""), fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    plt.close(fig)

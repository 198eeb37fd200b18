"""``udom atlas`` and :mod:`octree.atlas`: the grid, the rows against the
cusp searches called directly, resume, a worker killed mid-run, a failing design.

Tiny grids at small depths; the clusters are local (2 single-threaded workers).
"""
import functools
import io
import json
import os
import signal
import sys
from fractions import Fraction

import cloudpickle
import pytest

pa = pytest.importorskip("pyarrow")
distributed = pytest.importorskip("distributed")

from certify.cusps import find_cusps as rpr2prr_cusps  # noqa: E402
from certify.geometry import Geometry  # noqa: E402
from certify.mechanism import load  # noqa: E402
from certify.triple import find_cusps  # noqa: E402
from octree import atlas  # noqa: E402
from octree.atlas import AtlasSpec, parse_vary, read_atlas, run_atlas, run_design  # noqa: E402
from octree.cli import main  # noqa: E402
from octree.generic import pipeline  # noqa: E402

# the workers unpickle this module's design functions by value: the test folder
# need not be importable there
cloudpickle.register_pickle_by_value(sys.modules[__name__])

SLICE = "alpha2=asin(1/6)"


@pytest.fixture(scope="module")
def client():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as c:
        yield c


def _spec(mech, vary, depth=3, **kw):
    m = load(mech)
    return AtlasSpec(m, parse_vary(vary, m), kw.pop("slice", SLICE if mech == "rpr2prr"
                                                    else None), depth=depth, **kw)


# --- bad input: one line, status 2, no cluster ----------------------------------
BAD = [
    ["--vary", "a=1:2"],                               # grammar
    ["--vary", "a=1:2:3:4"],
    ["--vary", "z=1:2:3"],                             # unknown parameter
    ["--vary", "a=1:2:0"],                             # count >= 1
    ["--vary", "a=1:2:x"],
    ["--vary", "a=one:2:3"],
    ["--vary", "a=1:2:3,b=1:2:3,l2=1:2:3"],            # at most two
    ["--vary", "a=1:2:3,a=1:2:4"],
    ["--vary", "a=1:2:3", "--param", "a=1"],
    ["--vary", "a=1:2:3", "--param", "q=1"],
    ["--vary", "a=1:2:3", "--slice", "rho1=2"],        # the RPR-2PRR's slices: alpha2
    ["--vary", "a=1:2:3", "--slice", "alpha2="],
    ["--vary", "a=1:2:3", "--workspace-slice", "q=1"],
    ["--vary", "a=1:2:3", "--mechanism", "nosuch"],
    ["--vary", "a=1:2:3", "--workers", "0"],
    ["--vary", "a=1:2:3", "--batch", "0"],
    ["--vary", "a=1:2:3", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"],
    ["--vary", "a=1:2:3", "--depth", "-1"],
    ["--vary", "a=1:2:3", "--max-boxes", "0"],
    ["--vary", "a=1:2:3", "--plot", "x.xyz"],
]


@pytest.mark.parametrize("argv", BAD, ids=lambda a: " ".join(a))
def test_bad_input_is_one_line_and_status_2(argv, tmp_path, monkeypatch, capsys):
    def no_cluster(*a, **k):
        raise AssertionError("a cluster was started for bad input")
    monkeypatch.setattr(atlas, "_connect", no_cluster)
    monkeypatch.chdir(tmp_path)
    assert main(["atlas", *argv, "-o", "a.parquet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("udom: error:") and err.count("\n") == 1, err


@pytest.mark.parametrize("out", ["a.txt", "missing/a.parquet", "."])
def test_bad_output_path(out, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(atlas, "_connect", lambda *a, **k: pytest.fail("cluster"))
    monkeypatch.chdir(tmp_path)
    assert main(["atlas", "--vary", "a=1:2:2", "-o", out]) == 2
    err = capsys.readouterr().err
    assert err.startswith("udom: error:") and err.count("\n") == 1


def test_grid_is_exact():
    ax = parse_vary("a=1/4:2:8", load("rpr2prr"))[0]
    v = ax.values()
    assert v[0] == Fraction(1, 4) and v[-1] == 2 and len(v) == 8
    assert all(isinstance(x, Fraction) for x in v)


# --- the rows -------------------------------------------------------------------
def test_small_atlas_rows_match_the_searches(client, tmp_path):
    spec = _spec("rpr2prr", "a=1/2:1:2,b=1:3/2:2", depth=3, workspace_slice="y=0.5")
    out = run_atlas(spec, tmp_path / "a.parquet", client=client, quiet=True)
    assert out["grid"] == out["designs"] == out["computed"] == 4
    t = read_atlas(tmp_path / "a.parquet")
    names = t.schema.names
    for col in ("a", "b", "cusps", "cusps_certified", "max_dkp", "w_aspects",
                "uniqueness_domains", "seconds", "status", "message"):
        assert col in names
    assert t.schema.field("a").type == pa.float64()
    assert t.schema.field("cusps").type == pa.int32()
    assert t.schema.field("cusps_certified").type == pa.bool_()
    assert t.schema.field("w_aspects").type == pa.list_(pa.int32())
    assert not (tmp_path / "a.parquet.parts").exists()      # compacted
    n_modes = len(pipeline(load("rpr2prr")).derivation.modes)
    for r in t.to_pylist():
        assert r["status"] in ("ok", "undecided"), r["message"]
        direct = rpr2prr_cusps(SLICE, Geometry(3, 3, r["a"], r["b"]))
        assert r["cusps"] == len(direct["cusps"])
        assert r["cusps_certified"] == direct["excluded_elsewhere"]
        assert r["status"] == ("ok" if direct["excluded_elsewhere"] else "undecided")
        assert len(r["w_aspects"]) == len(r["uniqueness_domains"]) == n_modes
        assert r["max_dkp"] == max(d["dkp"] for d in r["dkp_measure"] if d["measure"] > 0)
    atlas.plot_atlas(tmp_path / "a.parquet", tmp_path / "a.png", mark={"a": 1, "b": 1})
    assert (tmp_path / "a.png").stat().st_size > 10_000


def test_any_mechanism_goes_through_the_generic_search(client, tmp_path):
    spec = _spec("fivebar", "l2=6/5:7/5:2", depth=3)
    run_atlas(spec, tmp_path / "f.parquet", client=client, quiet=True)
    rows = read_atlas(tmp_path / "f.parquet").to_pylist()
    assert len(rows) == 2 and rows[0]["uniqueness_domains"] is None
    for r in rows:
        mech = load("fivebar").with_params({"l2": str(Fraction(r["l2"]))})
        direct = find_cusps(mech, None)
        assert (r["cusps"], r["cusps_certified"]) == (len(direct["cusps"]),
                                                      direct["excluded_elsewhere"])


def test_a_failing_design_is_an_error_row_and_the_rest_finish(client, tmp_path):
    # l2 = 0 empties the domain of y: the derivation refuses that design only
    spec = _spec("rpr2prr", "l2=0:3:2", depth=3)
    out = run_atlas(spec, tmp_path / "e.parquet", client=client, quiet=True)
    assert out["by_status"]["error"] == 1 and out["by_status"]["ok"] == 1
    bad, good = read_atlas(tmp_path / "e.parquet").to_pylist()
    assert bad["l2"] == 0 and bad["cusps"] is None
    assert bad["message"] and "\n" not in bad["message"]
    assert good["status"] == "ok" and good["message"] is None


def test_a_search_out_of_budget_is_undecided(tmp_path):
    # a box budget far too small for the slice: the cusps found are a lower bound
    spec = _spec("rpr2prr", "a=1:1:1", depth=3, max_boxes=50)
    row = run_design(spec, {"a": Fraction(1)})
    direct = rpr2prr_cusps(SLICE, Geometry(), max_boxes=50)
    assert not direct["excluded_elsewhere"]
    assert row["status"] == "undecided" and row["cusps_certified"] is False
    assert row["cusps"] == len(direct["cusps"]) and row["message"]


# --- resume ---------------------------------------------------------------------
def test_resume_recomputes_nothing_and_overwrite_everything(client, tmp_path, capsys):
    path = str(tmp_path / "r.parquet")
    argv = ["atlas", "--vary", "a=1/2:1:3", "--depth", "3", "-o", path, "--json",
            "--scheduler", client.scheduler.address]
    assert main(argv) == 0
    first = json.loads(capsys.readouterr().out)
    rows = read_atlas(path).to_pylist()
    assert main(argv) == 0
    again = json.loads(capsys.readouterr().out)
    assert (first["computed"], again["computed"], again["resumed"]) == (3, 0, 3)
    assert read_atlas(path).to_pylist() == rows            # same rows, same timestamps
    assert main(argv + ["--overwrite"]) == 0
    over = json.loads(capsys.readouterr().out)
    assert over["computed"] == 3
    redone = read_atlas(path).to_pylist()
    assert all(a["finished"] < b["finished"] for a, b in zip(rows, redone))
    # other settings in the same file are refused, not mixed in
    assert main(argv[:-3] + ["--depth", "4", "--json", "--scheduler",
                             client.scheduler.address]) == 2


def test_a_stopped_run_keeps_its_designs(client, tmp_path, monkeypatch):
    spec = _spec("rpr2prr", "a=1/2:1:4", depth=3)
    path = tmp_path / "s.parquet"
    calls = []
    add = atlas._Buffer.add

    def add_then_stop(self, row):
        add(self, row)
        calls.append(row)
        if len(calls) == 2:
            raise KeyboardInterrupt         # Ctrl-C after two designs came back
    monkeypatch.setattr(atlas._Buffer, "add", add_then_stop)
    with pytest.raises(KeyboardInterrupt):
        run_atlas(spec, path, client=client, quiet=True, flush_rows=100)
    monkeypatch.setattr(atlas._Buffer, "add", add)
    assert not path.exists() and read_atlas(path).num_rows == 2     # parts only
    out = run_atlas(spec, path, client=client, quiet=True)
    assert (out["computed"], out["resumed"], out["designs"]) == (2, 2, 4)
    kept = {r["a"]: r["finished"] for r in calls}
    for r in read_atlas(path).to_pylist():
        if r["a"] in kept:
            assert abs(r["finished"].timestamp() - kept[r["a"]]) < 1e-5   # microseconds


def test_several_designs_per_task_give_the_same_rows(client, tmp_path):
    spec = _spec("rpr2prr", "a=1/2:1:4", depth=3)
    run_atlas(spec, tmp_path / "one.parquet", client=client, quiet=True)
    out = run_atlas(spec, tmp_path / "three.parquet", client=client, quiet=True, batch=3)
    assert out["computed"] == 4
    keep = ("a", "cusps", "cusps_certified", "max_dkp", "dkp_measure", "status")
    one, three = (read_atlas(tmp_path / f).select(list(keep)).to_pylist()
                  for f in ("one.parquet", "three.parquet"))
    assert one == three


def test_rows_are_deduplicated_on_the_design(client, tmp_path):
    spec = _spec("rpr2prr", "a=1/2:1:2", depth=3)
    path = tmp_path / "d.parquet"
    run_atlas(spec, path, client=client, quiet=True)
    # a part repeating a finished design (a rerun racing a late result)
    parts = atlas.parts_dir(path)
    parts.mkdir()
    t = read_atlas(path)
    atlas._write_atomic(t, parts / "part-0-dup.parquet")
    assert read_atlas(path).num_rows == 2
    assert read_atlas(path).to_pylist() == t.to_pylist()   # the earliest row wins


def test_workers_share_the_kernel_cache(client):
    import numba
    __import__("certify.jit")       # sets the cache folder here, as in the workers
    there = set(client.run(lambda: __import__("certify.jit") and
                           __import__("numba").config.CACHE_DIR).values())
    assert there == {numba.config.CACHE_DIR}


# --- faults ---------------------------------------------------------------------
def _killer(spec, values, *, numba_threads=None, flag, victim):
    """The design function, except that the first time it meets ``victim`` it kills
    its own worker process (SIGKILL: no clean-up, as a lost machine)."""
    if float(Fraction(values["a"])) == victim:
        try:
            fd = os.open(flag, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            pass
        else:
            os.close(fd)
            os.kill(os.getpid(), signal.SIGKILL)
    return run_design(spec, values, numba_threads=numba_threads)


def test_a_killed_worker_loses_no_design(tmp_path):
    spec = _spec("rpr2prr", "a=1/2:1:4", depth=3)
    flag = tmp_path / "killed"
    design = functools.partial(_killer, flag=str(flag), victim=float(Fraction(2, 3)))
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as c:
        out = run_atlas(spec, tmp_path / "k.parquet", client=c, quiet=True,
                        design=design)
    assert flag.exists()                           # a worker did die mid-run
    rows = read_atlas(tmp_path / "k.parquet").to_pylist()
    assert out["designs"] == len(rows) == 4
    assert sorted(r["a"] for r in rows) == [float(v) for v in spec.axes[0].values()]
    assert all(r["status"] == "ok" for r in rows), [r["message"] for r in rows]


def test_no_progress_bar_into_a_pipe(client, tmp_path, monkeypatch, capsys):
    """With stderr not a terminal (``udom atlas ... 2>&1 | tail``) the run draws no
    bar, even when not quiet; on a terminal it does."""
    spec = _spec("rpr2prr", "a=1/2:1:2", depth=3)
    run_atlas(spec, tmp_path / "p.parquet", client=client, quiet=False)
    assert "design" not in capsys.readouterr().err

    class Tty(io.StringIO):
        def isatty(self):
            return True
    err = Tty()
    monkeypatch.setattr(sys, "stderr", err)
    run_atlas(spec, tmp_path / "q.parquet", client=client, quiet=False)
    assert "design" in err.getvalue()


def test_the_local_cluster_logs_errors_only(monkeypatch):
    """The local cluster's shutdown warnings ("Worker process still alive ...
    killing") stay out of the user's terminal or pipe: the cluster is made
    with its logs at ERROR."""
    import contextlib
    import logging
    made = {}

    class Fake:
        def __init__(self, **kw):
            made.update(kw)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

    monkeypatch.setattr(distributed, "LocalCluster", Fake)
    monkeypatch.setattr(distributed, "Client", lambda cluster: Fake())
    with contextlib.ExitStack() as stack:
        atlas._connect(None, None, 1, stack)
    assert made["silence_logs"] >= logging.ERROR and made["n_workers"] == 1

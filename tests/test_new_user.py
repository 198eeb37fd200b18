"""What a new user trips on: refused inputs, output paths checked before
any computation, help, version, progress, named results."""
import argparse
import io
import json
import os
import subprocess
import sys
from importlib.metadata import version

import numpy as np
import pytest
from cli_runner import udom

from certify.geometry import Geometry
from octree import cli
from octree.spaces import make_region
from octree.subdivision import build_map


def udom_process(*args):
    """``python -m octree ...`` in a new interpreter: the entry point itself."""
    return subprocess.run([sys.executable, "-m", "octree", *args], capture_output=True,
                          text=True, timeout=600)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("nu")
    build_map("workspace", "y=0.5", depth=4).save(d / "m2.npz")
    build_map("workspace", None, depth=3).save(d / "m3.npz")
    # an .npz that is not a map and holds a pickled object array
    np.savez(d / "pickled.npz", meta=np.array([{"a": 1}], dtype=object))
    return d


def _x_bounds():
    r = make_region("workspace", "y=0.5", Geometry())
    return f"[{r.lo[0]:g}, {r.hi[0]:g}]"


# (arguments, words the one-line message must hold); {d} is a folder of test files
REFUSED = [
    (["map", "workspace", "--slice", "y=0.5", "-o", "/nonexistent/m.npz"],
     ["/nonexistent", "does not exist"]),
    (["map", "workspace", "--slice", "y=0.5", "-o", "{d}/m.txt"], ["m.txt", ".npz"]),
    (["map", "workspace", "--slice", "y=0.5", "-o", "{d}"], ["is a folder"]),
    (["map", "workspace", "--slice", "y=0.5", "--plot", "{d}/a.xyz"], [".xyz", ".png"]),
    (["map", "workspace", "--slice", "y=0.5", "--plot", "{d}/a"], ["without extension"]),
    (["map", "workspace", "--slice", "y=0.5", "--plot", "/nonexistent/a.png"],
     ["/nonexistent", "does not exist"]),
    (["map", "workspace", "--slice", "y=0.5", "--plot", "/proc/a.png"],
     ["cannot create a file", "/proc"]),
    (["regions", "{d}/m3.npz", "--plot", "{d}/a.png"], ["3D map", "--slice"]),
    (["regions", "{d}/m2.npz", "--plot", "{d}/out.npz"], ["out.npz", ".png"]),
    (["certify", "{d}/m2.npz", "-o", "/nonexistent/c.npz"], ["/nonexistent"]),
    (["certify", "{d}/m2.npz", "--refine", "-o", "{d}/c.png"], [".npz"]),
    (["figures", "-o", "{d}/m2.npz"], ["is a file", "folder"]),
    (["figures", "-o", "/nonexistent/figs"], ["/nonexistent", "does not exist"]),
    (["trajectory", "--plot", "{d}/t.npz"], ["t.npz", ".png"]),
    (["loop", "--plot", "/nonexistent/l.png"], ["/nonexistent"]),
    (["trajectory", "--path", "10,0; 0,0"], ["outside", _x_bounds()]),
    (["trajectory", "--path", "-1,0; 0,0; -4.5,1"], ["point 3", _x_bounds()]),
    (["certify", "{d}/m2.npz", "--levels", "2"], ["--levels", "--refine"]),
    (["certify", "{d}/m2.npz", "--budget", "5"], ["--budget", "--refine"]),
    (["certify", "{d}/m2.npz", "--refine", "--budget", "-3"], ["--budget", "> 0"]),
    (["certify", "{d}/m2.npz", "--refine", "--budget", "0"], ["--budget", "> 0"]),
    (["loop", "--centre", "1,2,3"], ["--centre", "rho1,alpha3", "1,2,3"]),
    (["loop", "--radius", "-1"], ["--radius", "> 0"]),
    (["regions", "{d}/pickled.npz"], ["pickled.npz", "not a udom map"]),
]


@pytest.mark.parametrize("args, words", REFUSED, ids=[" ".join(a) for a, _ in REFUSED])
def test_refused_one_line_status_2(files, args, words):
    if any(a.startswith("/proc") for a in args) and not os.path.isdir("/proc"):
        pytest.skip("no /proc")
    r = udom(*[a.replace("{d}", str(files)) for a in args])
    assert r.returncode == 2, r.stdout + r.stderr
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("udom: error:"), r.stderr
    for w in words:
        assert w.replace("{d}", str(files)) in lines[0], (w, lines[0])
    # the messages say what is wrong in udom's words, not the library's
    for w in ("allow_pickle", "x,phi", "Errno"):
        assert w not in lines[0], lines[0]


@pytest.mark.parametrize("argv, target", [
    (["map", "workspace", "--depth", "9", "-o", "/nonexistent/m.npz"],
     "octree.subdivision.build_map"),
    (["map", "workspace", "--slice", "y=0.5", "--plot", "{d}/p.svgx"],
     "octree.subdivision.build_map"),
    (["certify", "{d}/m2.npz", "-o", "{d}/c.txt"], "certify.maps.certify_map"),
    (["certify", "{d}/m2.npz", "--refine", "-o", "/nonexistent/c.npz"],
     "octree.refine.refine"),
    (["figures", "-o", "/nonexistent/figs"], "octree.figures.write_all"),
    (["trajectory", "--plot", "/nonexistent/t.png"], "octree.subdivision.build_map"),
    (["trajectory", "--path", "5,0; 0,0"], "octree.subdivision.build_map"),
    (["loop", "--plot", "{d}/l.npz"], "octree.loop.lift_loop"),
])
def test_outputs_checked_before_any_computation(files, monkeypatch, capsys, argv, target):
    """The computation is never started: it is replaced by a function that fails."""
    import importlib
    mod, _, name = target.rpartition(".")

    def never(*a, **k):
        raise AssertionError(f"{target} ran before the output path was checked")
    monkeypatch.setattr(importlib.import_module(mod), name, never)
    rc = cli.main([a.replace("{d}", str(files)) for a in argv])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("udom: error:") and err.count("\n") == 1, err


def test_version():
    r = udom_process("--version")
    assert r.returncode == 0
    assert r.stdout.split() == ["udom", version("udom")]


def test_figures_help_lists_the_registry():
    from octree.figures import FIGURES
    r = udom("figures", "--help")
    assert r.returncode == 0
    text = " ".join(r.stdout.split())
    for name in FIGURES:
        assert name in text


def test_every_option_has_help():
    missing = []
    for action in cli.parser()._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                missing += [f"{name} {b.option_strings or b.dest}" for b in sub._actions
                            if not b.help and not isinstance(b, argparse._HelpAction)]
    assert missing == []


def test_trajectory_json_has_no_nan():
    """A path through unreachable poses: strict JSON, no swept angle, and why."""
    r = udom("trajectory", "--path", "-3.9,0; 3.9,0", "--depth", "5", "--json")
    assert r.returncode == 0, r.stderr

    def no_constant(c):
        raise AssertionError(f"{c} in the JSON output")
    t = json.loads(r.stdout, parse_constant=no_constant)
    assert t["reachable"] is False
    assert all(s["degrees"] is None and s["why"] for s in t["swept_angles"])
    text = udom("trajectory", "--path", "-3.9,0; 3.9,0", "--depth", "5").stdout
    assert "nan" not in text.lower() and "e-324" not in text


def test_cusps_says_where_and_why_undecided():
    d = json.loads(udom("cusps", "--slice", "alpha2=0", "--json").stdout)
    text = udom("cusps", "--slice", "alpha2=0").stdout
    lines = [x for x in text.splitlines() if x.strip().startswith("undecided:")]
    assert len(lines) == len(d["undecided"])
    if not d["excluded_elsewhere"]:
        assert f"{len(d['undecided'])} part(s)" in text.splitlines()[0]
        for line, u in zip(lines, d["undecided"]):
            assert f"{u['K'][0]:.6g}" in line and u["reason"] in line


def test_loop_without_a_lift_says_why():
    r = udom("loop", "--centre", "5,0", "--radius", "0.1")
    js = udom("loop", "--centre", "5,0", "--radius", "0.1", "--json")
    d = json.loads(js.stdout)
    if d["certified"]:
        pytest.skip("a lift was certified there")
    assert r.returncode == 1 and d["reason"]
    assert d["reason"] in r.stdout


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_map_progress_counts_boxes_to_100(monkeypatch):
    err = _Tty()
    monkeypatch.setattr(sys, "stderr", err)
    m = build_map("workspace", "y=0.5", depth=8, quiet=False)
    out = err.getvalue()
    assert "box" in out and "level/s" not in out
    # the last drawing before the bar is cleared is complete: the projected
    # total was corrected to the boxes classified
    last = [s for s in out.split("\r") if "%" in s][-1]
    assert "100%" in last, last
    assert m.n_leaves > 0
    quiet = _Tty()
    monkeypatch.setattr(sys, "stderr", quiet)
    build_map("workspace", "y=0.5", depth=8, quiet=True)
    assert quiet.getvalue() == ""


def test_compile_notice_only_when_cold(tmp_path, monkeypatch):
    from octree import subdivision

    class Fake:
        signatures = []

        def __init__(self, index):
            self._cache = type("C", (), {"_cache_file": type("F", (), {
                "_index_path": str(index)})})

    have = tmp_path / "k.nbi"
    have.write_text("")
    assert subdivision.kernels_cold(Fake(tmp_path / "none.nbi"))
    assert not subdivision.kernels_cold(Fake(have))
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    monkeypatch.setattr(subdivision, "_announced", False)
    for _ in range(2):
        subdivision.announce_compile([Fake(tmp_path / "none.nbi")], quiet=False)
    assert err.getvalue().count("compiling kernels (once") == 1
    monkeypatch.setattr(subdivision, "_announced", False)
    subdivision.announce_compile([Fake(tmp_path / "none.nbi")], quiet=True)
    assert err.getvalue().count("compiling") == 1
    # the real kernels, once run here, are warm
    from octree.labels import classify_boxes
    build_map("workspace", "y=0.5", depth=3)
    assert not subdivision.kernels_cold(classify_boxes)


def test_named_results_unpack_as_before():
    from octree.refine import Refined, refine
    from octree.regions import Components, Regions, label_regions, q_aspects, w_aspects
    m = build_map("workspace", "y=0.5", depth=5)
    r = label_regions(m)
    assert isinstance(r, Regions)
    assert r._fields == ("component", "regions", "unresolved", "joins")
    comp, regs, unresolved, joins = r
    assert comp is r.component and regs is r.regions and unresolved is r.unresolved
    assert all(reg.id == i for i, reg in enumerate(r.regions))
    assert isinstance(w_aspects(m), Regions)
    jm = build_map("joint", "alpha2=asin(1/6)", depth=4)
    assert isinstance(q_aspects(jm, 1), Components)
    out = refine(jm, levels=1)
    assert isinstance(out, Refined) and out._fields == ("map", "certificate", "origin")
    rm, cert, origin = out
    assert rm is out.map and cert is out.certificate and origin is out.origin
    assert origin.shape == (rm.n_leaves,) and rm.status is not None

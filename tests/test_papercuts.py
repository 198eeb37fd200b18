"""Papercuts a new user met (issue "What a new user meets, second pass"), each
run in-process through ``octree.cli.main``: fast, and the same code path."""
import json

import numpy as np
import pytest

from octree.cli import _negative_values, main


def test_negative_numbers_are_values_not_options():
    """``--centre -1,2`` and ``--path "-1,1; 0,0.5"`` reach their options."""
    assert _negative_values(["loop", "--centre", "-1,2", "--radius", "0.1"]) == \
        ["loop", "--centre=-1,2", "--radius", "0.1"]
    assert _negative_values(["trajectory", "--path", "-1,1; 0,0.5"]) == \
        ["trajectory", "--path=-1,1; 0,0.5"]
    # a flag before another option is left alone, and so is a plain option value
    assert _negative_values(["map", "--json", "--depth", "3"]) == ["map", "--json", "--depth", "3"]
    assert _negative_values(["map", "--slice", "y=-0.5"]) == ["map", "--slice", "y=-0.5"]


def test_trajectory_path_with_a_leading_minus(capsys):
    """The README's path form with a first x < 0 runs (it failed with 'expected
    one argument')."""
    rc = main(["trajectory", "--path", "-1,1; 0,0.5", "--depth", "5", "--json", "--quiet"])
    out = capsys.readouterr()
    assert rc == 0, out.err
    assert json.loads(out.out)["points"] == [[-1.0, 1.0], [0.0, 0.5]]


@pytest.mark.parametrize("argv", [["map", "workspace", "--slice", "y=0.5", "--depth", "0"],
                                  ["figures", "-o", "x", "--depth", "0"]])
def test_depth_zero_refused(argv, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "must be >= 1" in err[0]


def test_label_codes_validated_on_load(tmp_path, capsys):
    """A map file whose label codes are no labels (99: dkp_in_aspect 3 > dkp 0) is
    refused in one line, exit status 2, where it was read as a label."""
    from octree.subdivision import build_map
    m = build_map("workspace", "y=0.5", depth=4)
    m.label[np.flatnonzero(m.label >= 0)[0]] = 99
    path = tmp_path / "bad.npz"
    m.save(path)
    assert main(["regions", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no labels" in err[0] and "99" in err[0]


@pytest.mark.parametrize("argv, words", [
    (["map", "joint", "--mechanism", "3rpr", "--param", "d1=-5", "--slice", "rho1=17"],
     "d1=-5 is a length"),
    (["map", "joint", "--mechanism", "fivebar", "--param", "l1=0"], "l1=0 is a length"),
    (["derive", "--mechanism", "rpr2prr", "--param", "a=-1"], "a=-1 is a length"),
])
def test_length_parameters_must_be_positive(argv, words, capsys):
    """Every length parameter is checked like the RPR-2PRR's --geometry: one line,
    status 2, before any computation."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0]


def test_an_unassemblable_mechanism_is_refused(tmp_path, capsys):
    """A leg that can never close (a sum of squares plus a constant) is refused by
    udom derive and by a map, in one line, status 2 (it derived silently, and
    udom cusps searched it for 300 s)."""
    from certify.mechanism import builtin_path
    text = builtin_path("3rpr").read_text()
    bad = text.replace('leg1 = "x^2 + y^2 - rho1^2"', 'leg1 = "x^2 + y^2 + rho1^2 + 1"')
    assert bad != text
    p = tmp_path / "bad.toml"
    p.write_text(bad)
    for argv in (["derive", "--mechanism", str(p)],
                 ["map", "joint", "--mechanism", str(p), "--slice", "rho1=17", "--depth", "3"]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "leg1 is proved non-zero" in err[0], err


@pytest.mark.parametrize("name", ["rpr2prr", "3rpr", "fivebar", "tests/data/3prr.toml",
                                  "tests/data/3prr_long.toml"])
def test_no_assemblable_mechanism_is_refused(name):
    """The proof that a leg cannot close finds nothing on a mechanism that closes
    (each of these has real assembly modes: its maps find them)."""
    from pathlib import Path

    from certify.derive import unassemblable
    from certify.mechanism import load
    root = Path(__file__).resolve().parent.parent
    m = load(str(root / name) if name.endswith(".toml") else name)
    assert unassemblable(m) is None


@pytest.mark.parametrize("missing", ["distributed", "pyarrow"])
def test_atlas_without_its_extra_says_so(missing, tmp_path, monkeypatch, capsys):
    """Dask and pyarrow are the [atlas] extra: without them udom atlas refuses in
    one line naming it, before any work."""
    import sys
    monkeypatch.setitem(sys.modules, missing, None)     # import now fails
    argv = ["atlas", "--vary", "a=1:2:3", "-o", str(tmp_path / "a.parquet")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"needs {missing}" in err[0] and "udom[atlas]" in err[0]


def test_map_titles_and_headers_say_what_was_mapped(tmp_path, capsys):
    """A five-bar map's header says 'the whole 2D space' (it said 'slice (3D)'),
    and the title of a mechanism's workspace picture names its working mode."""
    from certify.mechanism import load
    from octree.generic import pipeline
    from octree.plot import map_title
    assert main(["map", "workspace", "--mechanism", "fivebar", "--depth", "4",
                 "--quiet"]) == 0
    head = capsys.readouterr().out.splitlines()[0]
    assert "the whole 2D space" in head and "3D" not in head
    m = pipeline(load("fivebar")).build_map("workspace", None, depth=4, mode=1, quiet=True)
    assert "working mode 1 (" in map_title(m)


def test_a_mechanism_picture_gets_its_region_ids(tmp_path, monkeypatch, capsys):
    """udom map --mechanism ... --plot draws the region ids, as the RPR-2PRR's
    pictures do (the 3-RPR's picture had none): the regions reach the drawing."""
    import octree.plot
    seen = {}
    monkeypatch.setattr(octree.plot, "plot_map",
                        lambda m, path, regions=None, **kw: seen.update(regions=regions))
    assert main(["map", "joint", "--mechanism", "fivebar", "--depth", "5", "--json",
                 "--quiet", "--plot", str(tmp_path / "fb.png")]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert seen["regions"] is not None
    assert [r.id for r in seen["regions"]] == [r["id"] for r in summary["regions"]]

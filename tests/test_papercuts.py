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

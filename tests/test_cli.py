"""The udom command line."""
import json

import pytest
from cli_runner import udom


def test_map_json_and_files(tmp_path):
    out, png = tmp_path / "m.npz", tmp_path / "m.png"
    r = udom("map", "workspace", "--slice", "y=0.5", "--depth", "7", "-o", str(out),
             "--plot", str(png), "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    for k in ("space", "axes", "slice", "geometry", "depth", "leaves", "boundary_leaves",
              "seconds", "regions"):
        assert k in d
    assert d["axes"] == ["x", "phi"]
    assert {"id", "label", "measure", "leaves", "point"} <= set(d["regions"][0])
    assert png.stat().st_size > 10000 and png.read_bytes()[:4] == b"\x89PNG"
    r2 = udom("regions", str(out), "--json")
    assert r2.returncode == 0, r2.stderr
    d2 = json.loads(r2.stdout)
    assert d2["regions"] == d["regions"]
    r3 = udom("regions", str(out))
    assert "measure" in r3.stdout and r3.returncode == 0


def test_joint_slice_expression():
    r = udom("map", "joint", "--slice", "alpha2=pi-asin(1/6)", "--depth", "6", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert all(reg["label"]["mode"][0] == -1 for reg in d["regions"])


@pytest.mark.parametrize("args", [
    ["map", "table"],
    ["map", "workspace", "--slice", "y=9"],
    ["map", "workspace", "--slice", "y=nan"],
    ["map", "workspace", "--depth", "19"],
    ["map", "workspace", "--depth", "-1"],
    ["map", "workspace", "--geometry", "l2=0"],
    ["regions", "/nonexistent/file.npz"],
    ["map", "workspace", "--plot", "x.png"],
])
def test_bad_input_one_line_exit_2(args):
    r = udom(*args)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert r.stderr.startswith("udom: error:")


def test_certify_and_refine_json(tmp_path):
    src, out = tmp_path / "m.npz", tmp_path / "c.npz"
    assert udom("map", "joint", "--slice", "alpha2=asin(1/6)", "--depth", "7", "-o",
                str(src), "--quiet").returncode == 0
    r = udom("certify", str(src), "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    for k in ("leaves", "certified", "contradicted", "undecided", "straddle",
              "certified_measure_fraction", "seconds", "regions"):
        assert k in d
    assert d["contradicted"] == 0
    assert d["certified"] + d["undecided"] + d["straddle"] == d["leaves"]
    r = udom("certify", str(src), "--refine", "--levels", "2", "-o", str(out), "--json")
    assert r.returncode == 0, r.stderr
    d2 = json.loads(r.stdout)
    assert d2["certified_measure_fraction"] > d["certified_measure_fraction"]
    assert d2["depth"] == 9 and out.exists()
    text = udom("certify", str(out))
    assert text.returncode == 0 and "certified" in text.stdout


def test_certify_a_mechanism_map(tmp_path):
    """udom certify reads the mechanism and its working mode from the saved map."""
    src, out = tmp_path / "fb.npz", tmp_path / "fbc.npz"
    assert udom("map", "joint", "--mechanism", "fivebar", "--depth", "6", "-o", str(src),
                "--quiet").returncode == 0
    d = json.loads(udom("certify", str(src), "--json", "--quiet").stdout)
    assert d["contradicted"] == 0 and d["count_components_proved"] >= 1
    assert d["certified"] + d["undecided"] + d["straddle"] == d["leaves"]
    r = udom("certify", str(src), "--refine", "--levels", "2", "--json", "--quiet",
             "-o", str(out))
    assert r.returncode == 0, r.stderr
    d2 = json.loads(r.stdout)
    assert d2["contradicted"] == 0 and d2["depth"] == 8
    assert d2["certified_measure_fraction"] > d["certified_measure_fraction"]
    again = json.loads(udom("regions", str(out), "--json").stdout)
    assert again["mechanism"] == "fivebar"


def test_verify_paper_lines_and_exit_status():
    r = udom("verify-paper")
    assert r.returncode == 0, r.stdout + r.stderr
    lines = r.stdout.strip().splitlines()
    assert len(lines) == 7 and all(line.startswith("PASS") for line in lines)
    d = json.loads(udom("verify-paper", "--json", "--geometry", "l2=2.5,a=0.5").stdout)
    assert d["passed"] and any(c["passed"] is None for c in d["checks"])


def test_certify_refuses_a_file_that_is_not_a_map(tmp_path):
    bad = tmp_path / "x.npz"
    bad.write_bytes(b"not a zip")
    r = udom("certify", str(bad))
    assert r.returncode == 2 and r.stderr.count("\n") == 1


def test_cusps_json():
    r = udom("cusps", "--slice", "alpha2=asin(1/6)", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["excluded_elsewhere"] is True
    assert all(set(c) >= {"rho1", "alpha3", "phi"} for c in d["cusps"])
    r = udom("cusps", "--slice", "y=0.5")
    assert r.returncode == 2 and "alpha2" in r.stderr


def test_analyze_trajectory_loop_json(tmp_path):
    r = udom("analyze", "--slice", "y=0.5", "--depth", "8", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    for k in ("w_aspects", "basic_regions", "uniqueness_domains", "cusps", "paper"):
        assert k in d
    assert len(d["uniqueness_domains"]) == 4          # one entry per working mode
    assert all({"claim", "paper", "ours", "agree", "why"} <= set(p) for p in d["paper"])
    png = tmp_path / "t.png"
    r = udom("trajectory", "--slice", "y=0.5", "--path", "-1,1; 0,0.5; 1,-1; 0.5,-2",
             "--depth", "8", "--json", "--plot", str(png))
    assert r.returncode == 0, r.stderr
    t = json.loads(r.stdout)
    for k in ("sp_crossings", "sc_crossings", "domains", "swept_angles",
              "joins_uniqueness_domains"):
        assert k in t
    # the proof's gaps and the ends' provenance are in the output
    assert t["undecided"] == [] and t["budget_exhausted"] is False
    assert t["ends_located_in"] == "fast map"
    assert all(set(c) >= {"x", "phi"} for c in t["sc_crossings"])
    assert png.read_bytes()[:4] == b"\x89PNG"
    r = udom("loop", "--slice", "alpha2=asin(1/6)", "--json")
    assert r.returncode == 0, r.stderr
    lp = json.loads(r.stdout)
    for k in ("start_pose", "end_pose", "joint_start", "joint_end", "certified"):
        assert k in lp
    r = udom("trajectory", "--path", "1,2")
    assert r.returncode == 2


def test_figures_writes_pngs_and_tables(tmp_path):
    r = udom("figures", "-o", str(tmp_path), "--depth", "6", "--only",
             "singularities,aspects", "--quiet")
    assert r.returncode == 0, r.stderr
    for name in ("singularities", "aspects"):
        png = tmp_path / f"{name}.png"
        assert png.read_bytes()[:4] == b"\x89PNG" and png.stat().st_size > 20000
        assert "| quantity | paper | ours |" in (tmp_path / f"{name}.md").read_text()
    r = udom("figures", "-o", str(tmp_path), "--only", "nonsense")
    assert r.returncode == 2 and "unknown figure" in r.stderr


def test_analyze_another_mechanism_json():
    from certify.derive import derive
    from certify.mechanism import load
    r = udom("analyze", "--mechanism", "fivebar", "--depth", "6", "--json", "--quiet")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    # one entry per working mode the derivation finds, each with its domains
    assert len(d["uniqueness_domains"]) == len(derive(load("fivebar")).modes)
    assert all(u["domains"] for u in d["uniqueness_domains"])
    r = udom("analyze", "--mechanism", "3rpr", "--slice", "rho9=1")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1


def test_map_vtk_one_cell_per_leaf(tmp_path):
    meshio = pytest.importorskip("meshio")
    out, vtu = tmp_path / "m.npz", tmp_path / "m.vtu"
    r = udom("map", "workspace", "--slice", "y=0.5", "--depth", "6", "-o", str(out),
             "--vtk", str(vtu), "--quiet", "--json")
    assert r.returncode == 0, r.stderr
    mesh = meshio.read(vtu)
    assert sum(len(c.data) for c in mesh.cells) == json.loads(r.stdout)["leaves"]


"""The figures: one colour scheme, slice texts as written, the 3D view and the
VTK export (octree/plot.py, octree/figures.py, octree/export.py).

Small depths: these check what the pictures are made of, not the numbers (the
numbers have their own tests).
"""
import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.colors import to_rgba  # noqa: E402

from octree import figures as F  # noqa: E402
from octree.plot import SCHEME, field_meaning, label_text, plot_map, slice_words  # noqa: E402
from octree.subdivision import build_map  # noqa: E402


def _fills(fig):
    """meaning -> set of RGB face colours of the collections carrying that gid."""
    out = {}
    for c in fig.findobj(lambda a: hasattr(a, "get_gid") and hasattr(a, "get_facecolor")):
        gid = c.get_gid()
        if gid in SCHEME:
            fc = np.atleast_2d(c.get_facecolor())
            if fc.size:
                out.setdefault(gid, set()).update(tuple(np.round(r[:3], 3)) for r in fc)
    return out


def _titles(fig):
    return " | ".join([a.get_title() for a in fig.axes]
                      + [fig._suptitle.get_text() if fig._suptitle else ""])


@pytest.fixture(scope="module")
def drawn():
    """The label figures at depth 5 (the 3D one at octree depth 4)."""
    out = {name: F.FIGURES[name](5)[0] for name in ("aspects", "regions", "uniqueness_domains")}
    pytest.importorskip("skimage")
    out["spaces_3d"] = F.fig_3d(5, depth_3d=4, grid=16)[0]
    return out


def test_one_colour_per_meaning(drawn):
    """Every fill that means det A > 0 (or < 0) has the scheme's colour, in every
    figure, and the two signs never share a colour."""
    pos = tuple(np.round(to_rgba(SCHEME["det A > 0"][0])[:3], 3))
    neg = tuple(np.round(to_rgba(SCHEME["det A < 0"][0])[:3], 3))
    assert pos != neg
    for name, fig in drawn.items():
        fills = _fills(fig)
        assert "det A > 0" in fills and "det A < 0" in fills, name
        for key, cols in fills.items():
            want = np.array(to_rgba(SCHEME[key][0])[:3])
            for c in cols:
                if name == "spaces_3d":
                    # shaded: a darker copy of the same colour (one brightness factor)
                    f = np.array(c) / np.maximum(want, 1e-9)
                    assert np.ptp(f[want > 0.05]) < 0.02, (name, key)
                else:
                    assert np.allclose(c, want, atol=2e-3), (name, key, c)


def test_label_meanings_agree_between_spaces():
    """The map's label colour and the aspect's colour are one mapping: a
    workspace label with det A > 0 and 2 DKP solutions means what a W-aspect
    with det A > 0 means."""
    assert field_meaning(0, {"reachable": True, "sp_sign": 1, "dkp": 2}) == "det A > 0"
    assert field_meaning(0, {"reachable": True, "sp_sign": -1, "dkp": 2}) == "det A < 0"
    assert field_meaning(0, {"reachable": False}) == "unreachable"
    assert SCHEME["unreachable"][0] == SCHEME["no DKP"][0]
    # words, not raw fields
    text = label_text(0, 1 | 2 | (2 << 2) | (1 << 5))
    assert "det A > 0" in text and "=" not in text


def test_titles_carry_slice_text_as_written(drawn, tmp_path):
    assert "alpha2 = asin(1/6)" in _titles(drawn["aspects"])
    assert "Fig. 6" not in _titles(drawn["aspects"])
    assert "y = 0.5" in _titles(drawn["regions"])
    m = build_map("joint", "alpha2=asin(1/6)", depth=4)
    import matplotlib.pyplot as plt
    seen = []
    orig = plt.Figure.savefig

    def spy(self, *a, **k):
        seen.append(_titles(self))
        return orig(self, *a, **k)
    plt.Figure.savefig = spy
    try:
        plot_map(m, tmp_path / "j.png")
    finally:
        plt.Figure.savefig = orig
    assert "alpha2 = asin(1/6)" in seen[0] and "0.167" not in seen[0]
    assert slice_words("alpha2=asin(1/6)") == "alpha2 = asin(1/6)"


def test_legends_outside_axes(drawn):
    """No legend of the 2D label figures lies inside its axes."""
    fig = drawn["regions"]
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    for ax in fig.axes:
        box = ax.get_window_extent(r)
        for leg in [a for a in ax.artists if isinstance(a, matplotlib.legend.Legend)]:
            lb = leg.get_window_extent(r)
            assert lb.y1 <= box.y0 + 1, "a legend covers the data"


def test_vtu_round_trip(tmp_path):
    meshio = pytest.importorskip("meshio")
    from octree.export import write_vtu
    m = build_map("workspace", None, depth=4)
    f = tmp_path / "m.vtu"
    write_vtu(m, f)
    back = meshio.read(f)
    assert len(back.cells) == 1 and back.cells[0].type == "hexahedron"
    assert back.cells[0].data.shape == (m.n_leaves, 8)
    lab = back.cell_data["label"][0]
    assert np.array_equal(lab, m.label)
    assert np.array_equal(back.cell_data["boundary"][0], (m.label < 0).astype(int))
    # each hexahedron spans its leaf's box
    lo, hi = m.box_bounds()
    pts = back.points[back.cells[0].data]
    assert np.allclose(pts.min(axis=1), lo) and np.allclose(pts.max(axis=1), hi)


def test_vtu_of_a_slice(tmp_path):
    meshio = pytest.importorskip("meshio")
    from octree.export import write_vtu
    m = build_map("workspace", "y=0.5", depth=4)
    write_vtu(m, tmp_path / "s.vtu")
    back = meshio.read(tmp_path / "s.vtu")
    assert back.cells[0].type == "quad" and back.cells[0].data.shape == (m.n_leaves, 4)


def test_missing_extra_is_one_line():
    from certify.errors import InputError
    from octree.export import require
    with pytest.raises(InputError, match=r'pip install "udom\[viz\]"'):
        require("no_such_module_udom", "the 3D view")


def test_marching_cubes_picture(tmp_path):
    pytest.importorskip("skimage")
    from octree.plot import save
    fig, table = F.fig_3d(5, depth_3d=4, grid=16)
    assert any(r["quantity"] == "octree depth" and r["ours"] == 4 for r in table)
    assert "depth 4" in fig._suptitle.get_text()
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection
    surf = [c for c in fig.findobj(Poly3DCollection)]
    assert surf and sum(len(c.get_facecolor()) for c in surf) > 100
    f = tmp_path / "3d.png"
    save(fig, f)
    assert f.stat().st_size > 50_000


def test_domains_have_no_cracks():
    """Fig. 9: the boundary leaves along S_C between the basic regions of a
    domain belong to it (eq. 9 includes S_C): no boundary leaf next to a basic
    region is left out of every region (the white cracks of the old figure)."""
    from octree.domains import analyze_map
    from certify.adjacency import leaf_graph
    an = analyze_map(build_map("workspace", "y=0.5", depth=7))
    m = an.map
    src, dst = leaf_graph(m)

    def left_out(reg):
        nb = np.zeros(m.n_leaves, dtype=bool)
        for a, b in ((src, dst), (dst, src)):
            np.logical_or.at(nb, a, reg[b] >= 0)
        return int(((m.label < 0) & (reg < 0) & nb).sum())
    assert left_out(np.asarray(an.region_of_leaf)) > 0     # the cracks are there to close
    assert left_out(F.closed_regions(an)) == 0


def test_vtu_carries_basic_regions(tmp_path):
    meshio = pytest.importorskip("meshio")
    from octree.domains import analyze_map
    from octree.export import write_vtu
    an = analyze_map(build_map("workspace", "y=0.5", depth=6))
    write_vtu(an.map, tmp_path / "b.vtu", analysis=an)
    back = meshio.read(tmp_path / "b.vtu")
    assert np.array_equal(back.cell_data["basic_region"][0], an.region_of_leaf)
    assert set(np.unique(back.cell_data["status"][0])) == {-2}     # not certified

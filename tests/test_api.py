"""The public API: the names of ``certify`` and ``octree``, their lazy import, and
the conveniences of :class:`octree.maps.Map` (``label_at``, ``repr``, ``load``'s messages)."""
import inspect
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import certify
import octree
from certify.errors import InputError
from certify.labels import decode
from octree.regions import sampled_label

ROOT = Path(__file__).resolve().parent.parent


def _run(code):
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r.stdout


@pytest.mark.parametrize("pkg", [certify, octree], ids=lambda p: p.__name__)
def test_every_public_name_resolves_and_is_documented(pkg):
    assert pkg.__all__ and len(set(pkg.__all__)) == len(pkg.__all__)
    for name in pkg.__all__:
        obj = getattr(pkg, name)
        assert name in dir(pkg)
        if callable(obj):
            doc = inspect.getdoc(obj) or ""
            # a dataclass without a docstring gets its signature as __doc__
            assert doc and not doc.startswith(f"{name}("), f"{pkg.__name__}.{name}"
        else:   # data: described in the package's docstring
            assert f":data:`{name}`" in pkg.__doc__, f"{pkg.__name__}.{name}"
    with pytest.raises(AttributeError):
        getattr(pkg, "no_such_name")


def test_entry_points_are_the_modules_functions():
    from certify import cusps, generic_maps, maps, paper, paths, triple
    from octree import generic, regions, subdivision
    from octree import refine
    assert certify.certify_map is maps.certify_map
    assert certify.MechanismProver is generic_maps.MechanismProver
    assert certify.find_cusps is triple.find_cusps
    assert certify.find_cusps_rpr2prr is cusps.find_cusps
    assert certify.certify_path is paths.certify_path
    assert certify.verify_paper is paper.verify_paper
    assert octree.build_map is subdivision.build_map
    assert octree.label_regions is regions.label_regions
    assert octree.pipeline is generic.pipeline
    assert octree.refine_map is refine.refine
    assert certify.derive_mechanism is certify.derive.derive


def test_importing_the_packages_loads_no_kernels():
    out = _run("import sys, certify, octree; "
               "print(sorted(m for m in ('numba', 'scipy', 'flint', 'octree.maps', "
               "'certify.interval') if m in sys.modules))")
    assert out.strip() == "[]"


def test_no_public_name_is_a_submodule():
    # the import system binds a submodule to its parent's attribute: a public
    # function under a submodule's name would turn into the module
    out = _run("from certify.derive import discriminant_factors\n"
               "import certify, octree, octree.refine as r, certify.derive as d\n"
               "print(type(r).__name__, type(d).__name__, type(certify.derive).__name__)\n"
               "print(certify.derive_mechanism(certify.load('fivebar')).mechanism.name)")
    assert out.split() == ["module", "module", "module", "fivebar"]
    import pkgutil
    for pkg in (certify, octree):
        subs = {m.name for m in pkgutil.iter_modules(pkg.__path__)}
        assert not subs & set(pkg.__all__), pkg.__name__


def test_certify_names_do_not_import_octree():
    _run("import sys, certify\n"
         "for n in certify.__all__: getattr(certify, n)\n"
         "assert not [m for m in sys.modules if m.split('.')[0] == 'octree']")


# --- Map ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def ws():
    return octree.build_map("workspace", "y=0.5", depth=6)


def _holding_leaf(m, v):
    """The leaf whose half-open box holds v, by brute force over every leaf."""
    lo, hi = m.box_bounds()
    hit = np.flatnonzero(np.all((lo <= v) & (v < hi), axis=1))
    assert hit.size == 1
    return int(hit[0])


@pytest.mark.parametrize("space,slice_text", [("workspace", "y=0.5"),
                                              ("joint", "alpha2=asin(1/6)")])
def test_label_at_is_the_label_of_the_point(space, slice_text):
    m = octree.build_map(space, slice_text, depth=6)
    r = m.region
    rng = np.random.default_rng(3)
    V = r.lo + rng.random((300, r.ndim)) * (r.hi - r.lo)
    P = np.tile(r.fixed, (len(V), 1))
    P[:, r.axis_index] = V
    truth = octree.point_labels(space, P)
    uniform = 0
    for v, p, t in zip(V, P, truth):
        leaf = _holding_leaf(m, v)
        got = m.label_at(v)
        assert m.label_at(p) == got                  # full coordinates too
        if m.label[leaf] >= 0:                       # a uniform leaf: the point's own label
            uniform += 1
            assert got == decode(r.space, int(t)) == decode(r.space, int(m.label[leaf]))
        else:
            assert got == decode(r.space, int(sampled_label(m)[leaf]))
    assert uniform > 200


def test_label_at_wraps_angles_and_refuses_bad_points(ws):
    assert ws.label_at((0.3, 0.5 + 2 * np.pi)) == ws.label_at((0.3, 0.5))
    for point, words in [((10.0, 0.0), "outside the map's domain"),
                         ((0.0,), "2 coordinates (x, phi)"),
                         ((0.0, 0.0, 0.0), "off the map's slice y=0.5"),
                         ((np.nan, 0.0), "non-finite")]:
        with pytest.raises(InputError, match=words.replace("(", r"\(").replace(")", r"\)")):
            ws.label_at(point)


def test_label_at_on_a_map_of_a_mechanism():
    pipe = octree.pipeline(certify.load("fivebar"))
    m = pipe.build_map("joint", depth=5)
    inner = np.flatnonzero(m.label >= 0)[::7]
    C = m.centres()[inner]
    codes = pipe.point_labels("joint", C)
    assert len(inner) > 10
    for c, leaf, k in zip(C, inner, codes):
        assert m.label_at(c) == pipe.decode(m.region.space, int(k)) \
            == pipe.decode(m.region.space, int(m.label[leaf]))


def test_repr_is_short(ws, tmp_path):
    text = repr(ws)
    assert text == f"Map(space='workspace', slice='y=0.5', depth=6, leaves={ws.n_leaves})"
    pipe = octree.pipeline(certify.load("fivebar"))
    assert repr(pipe.build_map("workspace", depth=4)).startswith("Map(mechanism='fivebar', ")


def test_load_refuses_foreign_files_without_numpy_hints(tmp_path):
    files = {"text.npz": lambda p: p.write_text("not a map"),
             "array.npy": lambda p: np.save(p, np.arange(3)),
             "objects.npz": lambda p: np.savez(p, meta=np.array([{}], dtype=object)),
             "plain.npz": lambda p: np.savez(p, a=np.arange(3))}
    for name, make in files.items():
        path = tmp_path / name
        make(path)
        with pytest.raises(InputError) as e:
            octree.Map.load(path)
        msg = str(e.value)
        assert "udom map" in msg and "udom map ... -o FILE.npz" in msg, msg
        assert "pickle" not in msg, msg


def test_typed_markers_exist():
    for pkg in ("certify", "octree"):
        assert (ROOT / pkg / "py.typed").is_file()

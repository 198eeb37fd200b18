"""Maps held against an independent dense computation (octree.dense).

The dense grid counts real roots by companion eigenvalues at cell centres,
with no subdivision and no interval arithmetic: where a map proves a leaf's
DKP count, every grid cell inside the leaf must have it, and a region of the
map must lie in one connected set of the grid.
"""
import numpy as np
import pytest

from certify.mechanism import load
from octree.dense import compare, joint_grid, real_counts
from octree.generic import pipeline


@pytest.fixture(scope="module")
def rpr3():
    return pipeline(load("3rpr").with_params({"rho_max": "55"}))


def test_counts_of_known_points(rpr3):
    """The grid's root counter against the map's point labels at scattered
    points of the slice (two root finders: companion QR and the kernels')."""
    rng = np.random.default_rng(0)
    Q = np.column_stack([np.full(400, 17.0), rng.uniform(0, 55, 400), rng.uniform(0, 55, 400)])
    dense = real_counts(rpr3, Q)
    codes = rpr3.point_labels("joint", Q)
    assert set(dense.tolist()) >= {0, 2, 4}
    assert (dense == ((codes.astype(np.int64) >> 2) & 7)).mean() > 0.99


@pytest.mark.parametrize("mech, params, sl, depth", [
    ("3rpr", {"rho_max": "55"}, "rho1=17", 7),
    ("fivebar", {}, None, 7),
])
def test_map_agrees_with_dense_grid(mech, params, sl, depth):
    """Every cell of a 512^2 grid inside a proved leaf has the leaf's count,
    and each region of the map meets one connected set of the grid (a map
    region never joins what the grid keeps apart)."""
    pipe = pipeline(load(mech).with_params(params))
    m = pipe.build_map("joint", sl, depth=depth)
    grid = joint_grid(pipe, sl, 512)
    cells, mism, meets = compare(m, grid)
    assert cells > 0.5 * 512 ** 2
    assert mism == 0
    assert meets and all(len(v) == 1 for v in meets.values()), meets

"""Boundary leaves where a label changes, not where the elimination degenerates.

On the 3-RPR's joint slice rho1 = 17 two real DKP solutions lie a few
milliradians apart in phi next to the angle phi_D where the linear elimination
of x, y degenerates (D(phi_D) = 0): the reduced polynomial cannot separate them
over a joint box, and the map used to leave a band of unproved leaves there
(rho2 in [15.55, 15.87] at rho3 = 3) at every depth, with no label change. The
long fibre test hands those pieces to the equations
(:func:`certify.fibre.no_singular_solution`, an (x, y, phi) subdivision). The
independent check is :mod:`octree.dense`: real roots of the reduced
polynomial counted by companion eigenvalues at sample points, no intervals.
"""
import numpy as np
import pytest

from certify.labels import J_FULL
from certify.mechanism import load
from octree.dense import real_counts
from octree.generic import pipeline

RHO1 = 17.0


@pytest.fixture(scope="module")
def rpr3():
    return pipeline(load("3rpr").with_params({"rho_max": "55"}))


def _counts(pipe, rho2, rho3):
    rho2, rho3 = np.broadcast_arrays(np.asarray(rho2, float), np.asarray(rho3, float))
    Q = np.column_stack([np.full(rho2.size, RHO1), rho2.ravel(), rho3.ravel()])
    return real_counts(pipe, Q).reshape(rho2.shape)


def test_the_band_by_the_degenerate_angle_is_proved_and_the_fold_is_not(rpr3):
    """A row of level-12 boxes across rho3 = 3: every box is proved except
    those where the dense count changes (the fold where two solutions are born,
    found here by sampling), and the proved boxes include the band where the
    two new solutions pass phi_D."""
    region = rpr3.region("joint", f"rho1={RHO1:g}")
    classify, _, full = rpr3.box_test(region)
    assert full == J_FULL
    L = 12
    w = (region.hi[0] - region.lo[0]) / 2 ** L
    ix = np.arange(int(15.3 / w), int(16.1 / w))
    iy = int(3.0 / w)
    boxes = np.column_stack([ix, np.full(ix.size, iy)]).astype(np.int64)
    proved = classify(boxes, L) == full
    # the dense count on 9 x 9 points of each box
    s = (np.arange(9) + 0.5) / 9
    x = (ix[:, None] + s[None, :]) * w
    counts = np.stack([_counts(rpr3, x, (iy + t) * w) for t in s], axis=2)
    changes = counts.min(axis=(1, 2)) != counts.max(axis=(1, 2))
    assert changes.any() and (~changes).sum() > 10
    # where the sampled count changes no box is proved (soundness, sampled) ...
    assert not (proved & changes).any()
    # ... and where it does not, every box is, but for a few next to the fold
    # (its complex pair, or its new real pair, closer than such a box
    # separates): no band at phi_D
    fold = np.flatnonzero(changes)
    near = np.abs(np.arange(ix.size)[:, None] - fold[None, :]).min(axis=1) <= 3
    assert proved[~changes & ~near].all(), (ix[~changes & ~near & ~proved] * w)
    # the band holds 4 solutions, two of them next to phi_D
    band = (x[:, 0] > 15.6) & (x[:, 0] < 15.85)
    assert set(counts[band].ravel().tolist()) == {4}


def test_unproved_leaves_hold_a_label_change(rpr3):
    """Whiskers: an unproved leaf of the depth-8 map whose 3 x 3 leaf
    neighbourhood has one dense count on 12 x 12 samples is a boundary leaf
    where no label changes. Few remain (the thin lobes by the domain's edge
    rho2 = 0 near rho3 = 5.5 and rho3 = 0 near rho2 = 15, where two fold
    curves run closer than a leaf), against most of the boundary near
    phi_D before the long test."""
    m = rpr3.build_map("joint", f"rho1={RHO1:g}", depth=8)
    un = np.flatnonzero(m.label < 0)
    k = 12
    u = (np.arange(k) + 0.5) / k * 3 - 1
    U, V = (a.ravel() for a in np.meshgrid(u, u, indexing="ij"))
    w = 55.0 / 2.0 ** m.level[un]
    x = np.clip(m.coords[un, 0:1] * w[:, None] + U[None, :] * w[:, None], 0, 55)
    y = np.clip(m.coords[un, 1:2] * w[:, None] + V[None, :] * w[:, None], 0, 55)
    c = _counts(rpr3, x, y)
    flat = c.min(axis=1) == c.max(axis=1)
    assert un.size > 100
    assert flat.mean() < 0.05, flat.sum()
    # none of them lies in the band where the elimination degenerates
    centre = (m.coords[un] + 0.5) * w[:, None]
    near_band = (np.abs(centre[:, 0] - 15.7) < 0.3) & (centre[:, 1] > 2) & (centre[:, 1] < 8)
    assert not (flat & near_band).any()

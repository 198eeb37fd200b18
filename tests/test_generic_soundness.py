"""Soundness of the certifier of maps of any mechanism (review findings).

Each test builds a case where an earlier certifier reported a fact it had not
proved: a slice value outside its own enclosure, leaves outside the region,
per-mode counts carried through boxes proved only per det A sign, a bridge
outside the domain proof, straddles resting on points off the slice, derived
parameters rounded and trusted.
"""
from dataclasses import replace
from fractions import Fraction

import numpy as np
import pytest

from certify.errors import InputError
from certify.maps import certify_map
from certify.mechanism import load
from octree.generic import pipeline


@pytest.fixture(scope="module")
def fivebar():
    return pipeline(load("fivebar"))


@pytest.fixture(scope="module")
def fb_joint(fivebar):
    return fivebar.build_map("joint", depth=4)


def _with_leaf(m, level, coord):
    """A copy of m with one more leaf (level, coords) labelled as leaf 0."""
    def ext(a, v):
        return np.concatenate([a, np.array([v], dtype=a.dtype).reshape((1,) + a.shape[1:])])
    return replace(m, level=ext(m.level, level), coords=ext(m.coords, coord),
                   label=ext(m.label, m.label[0]), proven=ext(m.proven, 0),
                   seen=ext(m.seen, m.seen[0]), status=None)


@pytest.mark.parametrize("level, coord", [(4, (16, 0)), (4, (-1, 3)), (9, (0, 0)),
                                          (-1, (0, 0))])
def test_leaf_outside_region_refused(fb_joint, tmp_path, level, coord):
    """A leaf outside the region (coordinates past 2**level, or a level outside
    [min_depth, depth]) is refused: by certify_map in memory, by Map.load
    from a file (one line naming the file)."""
    bad = _with_leaf(fb_joint, level, coord)
    with pytest.raises(InputError):
        certify_map(bad)
    path = tmp_path / "bad.npz"
    bad.save(path)
    from octree.generic import load_map
    with pytest.raises(InputError) as e:
        load_map(path)
    assert str(path) in str(e.value) and "\n" not in str(e.value)

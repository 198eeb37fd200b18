import numpy as np
import pytest

from octree import Geometry, build_map


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)


@pytest.fixture(scope="session")
def paper():
    return Geometry()


@pytest.fixture(scope="session")
def slice_map():
    """The paper's workspace slice y = 1/2 (Fig. 2, 4, 8) at depth 9."""
    return build_map("workspace", "y=0.5", depth=9)


@pytest.fixture(scope="session")
def joint_map():
    """The paper's joint slice alpha2 = asin(1/6) (Fig. 3, 5, 7) at depth 9."""
    return build_map("joint", "alpha2=asin(1/6)", depth=9)


def random_poses(rng, n, geom, margin=0.02):
    """Reachable poses, away from the reachability boundary by ``margin``."""
    out = []
    while sum(len(o) for o in out) < n:
        X = np.column_stack([rng.uniform(-geom.l3 - geom.b, geom.l3 + geom.b, 4 * n),
                             rng.uniform(-geom.l2, geom.l2, 4 * n),
                             rng.uniform(-np.pi, np.pi, 4 * n)])
        ok = (np.abs(X[:, 1]) < geom.l2 - margin) & \
             (np.abs(X[:, 0] + geom.b * np.cos(X[:, 2])) < geom.l3 - margin)
        out.append(X[ok])
    return np.concatenate(out)[:n]

import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from octree import Geometry, build_map

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

# Every process of the suite imports the packages of this checkout, as the tests
# themselves do (``python -m pytest`` puts the working directory first on the
# path): the warm-up (``python tests/warmup.py``), ``python -m octree`` and the
# ``udom`` script that the docs' pipelines run, ``benchmarks/run.py``. Without
# this, after ``pip install .`` (not editable, what CI and the README do) those
# imported the installed copy in site-packages, whose kernels Numba caches in a
# folder of their own (its cache is per source directory): the warm-up compiled
# that copy for nothing and the workers compiled every kernel again (measured on
# a fresh clone: the warm-up's 358-614 s, then one test 529 s compiling).
_paths = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
if str(ROOT) not in _paths:
    os.environ["PYTHONPATH"] = os.pathsep.join([str(ROOT)] + _paths)


@pytest.hookimpl(tryfirst=True)
def pytest_sessionstart(session):
    """Before the xdist workers start (the whole suite on several workers):
    compile the kernels once, the stacks of tests/warmup.py in parallel
    processes, so that the workers load them from the cache instead of each
    compiling the same ones (module notes of tests/warmup.py)."""
    config = session.config
    workers = getattr(config.option, "numprocesses", None) or 0
    if hasattr(config, "workerinput") or workers < 2:
        return
    if [Path(a).resolve() for a in config.args] != [HERE]:
        return                        # a part of the suite: no warm-up
    from warmup import GROUPS
    t0 = time.perf_counter()

    def run(group):
        r = subprocess.run([sys.executable, str(HERE / "warmup.py"), *group],
                           capture_output=True, text=True, env=os.environ.copy())
        return group, r.returncode, r.stderr, r.stdout

    with ThreadPoolExecutor(len(GROUPS)) as pool:
        done = list(pool.map(run, GROUPS))
    failed = [f"{'+'.join(g)}: {err.strip().splitlines()[-1] if err.strip() else rc}"
              for g, rc, err, _ in done if rc != 0]
    # each stack's seconds, as warmup.py prints them ("name seconds" lines)
    times = ["; ".join(" then ".join(f"{line.split()[0]} {line.split()[1]} s"
                                     for line in out.splitlines() if len(line.split()) == 2)
                       for *_, out in done)]
    sys.stderr.write(f"kernels compiled in {time.perf_counter() - t0:.0f} s ("
                     + "; ".join(times) + ")"
                     + (f"; failed: {failed}" if failed else "") + "\n")


@pytest.fixture(autouse=True)
def _flint_precision():
    """Each test starts at python-flint's default precision and leaves it so:
    a test that sets ``flint.ctx.prec`` would otherwise change the enclosures
    that later tests on the same worker print (and compare with the docs)."""
    import flint
    prec = flint.ctx.prec
    yield
    flint.ctx.prec = prec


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

"""Compile the package's kernels before the test workers start, in parallel.

Numba compiles a kernel on its first call and caches it on disk; a fresh
machine's suite pays that once. Under pytest-xdist two workers meeting the
same kernels at the same time would each compile them (twice the work for
nothing), so the controller first runs the stacks below in parallel processes,
each compiling what a group of tests calls with small inputs; the workers then
load every kernel from the cache. Run as ``python tests/warmup.py STACK``;
``tests/conftest.py`` runs it when the whole suite runs on several workers.
"""
import sys

STACKS = {}
#: the stacks in as many processes as there are groups, each group in order: a
#: stack that needs another's kernels comes after it in the same process (the
#: provers certify fast maps of mechanisms: in a process of their own they
#: compiled the fast map's kernels again, beside the stack compiling them)
#: (measured on a fresh clone, 2 cores: generic 215 s then provers 147 s; paper 189,
#: cusps 17, atlas 26 s, then paths in the other process's last minutes)
GROUPS = (("generic", "provers"), ("paper", "cusps", "atlas", "paths"))


def stack(fn):
    STACKS[fn.__name__] = fn
    return fn


@stack
def generic():
    """The fast map of any mechanism: interpreted banks (3-RPR, five-bar) and
    compiled row kernels (the RPR-2PRR derived), both spaces."""
    import numpy as np

    from certify.mechanism import load
    from octree.generic import pipeline
    from octree.regions import mechanism_summary
    for name, joint, ws in (("3rpr", "rho1=17", "phi=0.5"), ("fivebar", None, None),
                            ("rpr2prr", "alpha2=asin(1/6)", "y=0.5")):
        p = pipeline(load(name))
        for space, sl in (("joint", joint), ("workspace", ws)):
            m = p.build_map(space, sl, depth=3, quiet=True)
            mechanism_summary(m)                    # regions, aspects, their joins
            p.point_labels(space, np.tile(m.region.fixed[:p.mechanism.dof], (4, 1)))


@stack
def paper():
    """The RPR-2PRR's dedicated maps and their certificates."""
    import numpy as np

    from certify.maps import certify_map
    from octree import build_map, point_labels
    from octree.regions import label_regions, q_aspects, w_aspects
    for space, sl in (("workspace", "y=0.5"), ("joint", "alpha2=asin(1/6)")):
        m = build_map(space, sl, depth=4)
        certify_map(m)
        label_regions(m)
        w_aspects(m) if space == "workspace" else q_aspects(m, 1)
        # points as the tests pass them (a C-contiguous (N, 3) array: another
        # layout is another specialization, compiled again)
        point_labels(space, np.tile(m.region.fixed, (4, 1)))
        m.label_at(m.region.fixed[m.region.axis_index])
    build_map("workspace", None, depth=2)


@stack
def provers():
    """The certificates of mechanism maps (certify.generic_maps)."""
    from certify.maps import certify_map
    from certify.mechanism import load
    from octree.generic import pipeline
    from octree.refine import refine
    for name, sl in (("fivebar", None), ("3rpr", "rho1=17")):
        m = pipeline(load(name)).build_map("joint", sl, depth=3, quiet=True)
        certify_map(m)
    refine(m, levels=1, quiet=True)                 # udom certify --refine


@stack
def cusps():
    """Cusp searches and loop lifts (the RPR-2PRR's and any mechanism's)."""
    from certify.cusps import find_cusps
    from certify.mechanism import load
    from certify.triple import find_cusps as triple_cusps
    from octree.loop import lift_loop
    find_cusps("alpha2=asin(1/6)")
    triple_cusps(load("fivebar"), None)
    lift_loop("alpha2=asin(1/6)", steps=200)


@stack
def atlas():
    """One design of an atlas, in this process: its workspace analysis and the
    row kernels of a design's banks, which the Dask workers then load (two
    workers meeting them cold compiled each of them twice)."""
    from certify.mechanism import load
    from octree.atlas import AtlasSpec, parse_vary, run_design
    m = load("rpr2prr")
    spec = AtlasSpec(m, parse_vary("a=1/2:1:2", m), "alpha2=asin(1/6)", depth=3,
                     workspace_slice="y=0.5")
    run_design(spec, {"a": "1/2"})
    fb = load("fivebar")
    run_design(AtlasSpec(fb, parse_vary("d=4/5:4/5:1", fb), None, depth=3), {"d": "4/5"})


@stack
def paths():
    """Certified paths (the paper's Fig. 10, a five-bar segment) and the
    RPR-2PRR's float kinematics (det A at poses), which the tests of paths,
    trajectories and the model call."""
    import numpy as np

    from certify.mechanism import load
    from certify.paths import certify_path, certify_path_mechanism
    from octree import det_a
    certify_path([(-1, 1), (0, 0.5), (1, -1), (0.5, -2)])
    det_a(np.array([[0.5, 0.5, 0.3], [-0.2, 0.5, 1.0]]))
    certify_path_mechanism(load("fivebar"), np.array([[0.1, 0.2], [0.3, 0.1]]), None, 0)


if __name__ == "__main__":
    import time
    for name in sys.argv[1:]:
        t0 = time.perf_counter()
        STACKS[name]()
        # read by tests/conftest.py, which prints each stack's seconds
        print(f"{name} {time.perf_counter() - t0:.0f}", flush=True)

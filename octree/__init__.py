"""Fast approximate maps of planar parallel robots (the RPR-2PRR of Chablat,
Moroz and Wenger by default; any mechanism given by its equations).

The entry points, importable from here (``from octree import build_map``):

* :func:`build_map` (a :class:`Map`; :meth:`Map.load`, :func:`load_map` for a
  file of any mechanism): subdivide a space or a slice and label its leaves;
* :func:`label_regions`, :func:`w_aspects`, :func:`q_aspects`: connected
  regions of a map; :meth:`Map.label_at` the label at a point;
* :func:`refine_map` (:func:`octree.refine.refine`): split the leaves the certifier leaves open and certify the
  result (``udom certify --refine``);
* :func:`analyze_map` (basic regions and uniqueness domains of a map),
  :func:`analyze` and :func:`analyze_mechanism` (``udom analyze``),
  :func:`analyze_trajectory` (``udom trajectory``), :func:`lift_loop` and
  :func:`lift_loop_mechanism` (``udom loop``);
* :func:`pipeline`: the derivation, kernels and maps of any mechanism
  (:func:`certify.load` reads one);
* the RPR-2PRR's kinematics :func:`ik`, :func:`dkp`, :func:`det_a`,
  :func:`det_b`, :data:`MODES`, and :func:`point_labels`;
* :class:`Geometry` and :class:`InputError`, :mod:`certify`'s, re-exported.

They are imported on first use (:mod:`certify.lazy`), so ``import octree`` does
not load the Numba kernels. Built on :mod:`certify` (geometry, exact
polynomials, box signs, label codes, certificates), which never imports this
package. Where things are:

* :mod:`octree.model` - IK, DKP, det A, det B (eq. 10, section IV.B)
* :mod:`octree.labels` - point labels and the box uniformity test
* :mod:`octree.spaces` - domains and slices
* :mod:`octree.subdivision` - the adaptive 2^n-tree
* :mod:`octree.generic` - maps of any mechanism
* :mod:`octree.refine` - ``--refine``: splitting the leaves the certifier leaves open
* :mod:`octree.regions` - connected regions, W- and Q-aspects
* :mod:`octree.domains` - basic regions, basic components, uniqueness domains
* :mod:`octree.trajectory` - paths in a slice and their joint images (Fig. 10)
* :mod:`octree.loop` - a loop around a cusp, lifted and certified
* :mod:`octree.report` - ``udom analyze`` and its table of the paper's claims
* :mod:`octree.maps` - the map container and its .npz file
* :mod:`octree.plot`, :mod:`octree.figures` - pictures; every figure of the paper
* :mod:`octree.cli` - the ``udom`` command

Examples
--------
>>> from octree import build_map
>>> m = build_map("workspace", "y=0.5", depth=6)
>>> m.label_at((0.0, 0.5))
{'reachable': True, 'sp_sign': 1, 'dkp': 2, 'dkp_in_aspect': 1}
"""
from certify.lazy import attach

__version__ = "0.1.0"

_EXPORTS = {
    "Geometry": "certify.geometry.Geometry", "InputError": "certify.errors.InputError",
    "Map": ".maps.Map", "load_map": ".generic.load_map", "build_map": ".subdivision.build_map",
    "MODES": ".model.MODES", "det_a": ".model.det_a", "det_b": ".model.det_b",
    "dkp": ".model.dkp", "ik": ".model.ik", "point_labels": ".labels.point_labels",
    "label_regions": ".regions.label_regions", "q_aspects": ".regions.q_aspects",
    "w_aspects": ".regions.w_aspects",
    "refine_map": ".refine.refine", "pipeline": ".generic.pipeline",
    "analyze_map": ".domains.analyze_map", "analyze": ".report.analyze",
    "analyze_mechanism": ".report.analyze_mechanism",
    "analyze_trajectory": ".trajectory.analyze_trajectory",
    "lift_loop": ".loop.lift_loop", "lift_loop_mechanism": ".loop.lift_loop_mechanism",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = attach(__name__, _EXPORTS)

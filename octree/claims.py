"""The maps of ``udom verify``: the ``mapper`` of :func:`certify.claims.verify_claims`.

certify checks claims on maps (W-aspects, uniqueness domains, a label's
measure) from certificates it proves itself (:func:`certify.maps.certify_map`)
but never builds a map: the maps are octree's. :func:`claim_mapper` is the
hook it is given: it builds (and keeps) the fast map of a space or slice at a
depth and working mode, refined when asked (:func:`octree.refine.refine`),
and the fast map's own counts, which certify only reports, labelled as not
proved:

* ``w_aspects``: the W-aspects of :func:`octree.regions.w_aspects` (pieces
  joined by chains of finer boxes; ``w_aspects_unresolved`` the pieces
  neither joined nor apart);
* ``uniqueness_domains``: the uniqueness domains of
  :func:`octree.domains.analyze_map` (maximal unions of basic regions with
  disjoint images, read from samples of the DKP).

The RPR-2PRR (the built-in ``rpr2prr``) is mapped with its dedicated kernels,
as ``udom map`` maps it, so that the measures are the ones ``udom map``
prints; any other mechanism through :mod:`octree.generic`.
"""
from __future__ import annotations

from fractions import Fraction

from certify.mechanism import DEFAULT, Mechanism


def dedicated_exactly(mech: Mechanism) -> bool:
    """Can the RPR-2PRR's dedicated kernels map ``mech`` itself?

    They take the four lengths as floats, which are the geometry exactly
    (:class:`certify.geometry.Geometry`): a built-in ``rpr2prr`` whose
    parameters are all floats (``3``, ``1/2``) is mapped by them, one with a
    parameter such as ``1/3`` by :mod:`octree.generic`, which encloses it, so
    that a verdict is never about the neighbouring float robot.
    """
    if mech.name != DEFAULT:
        return False
    # the four lengths only: the derived rho_max is the dedicated kernels' own
    return all(Fraction(float(mech.param_values[k])) == mech.param_values[k]
               for k in mech.geometry_dict())


def claim_mapper(mech: Mechanism, *, quiet: bool = True, dedicated: bool | None = None):
    """The map builder of :func:`certify.claims.verify_claims` for ``mech``.

    Parameters
    ----------
    mech : Mechanism
    quiet : bool
        No progress display while maps are built.
    dedicated : bool, optional
        Map with the RPR-2PRR's dedicated kernels (default: for the built-in
        ``rpr2prr`` with float parameters only, :func:`dedicated_exactly`).

    Returns
    -------
    callable
        ``mapper(space, slice_text, depth, *, mode=0, levels=0, estimate=())
        -> (map, estimates)``; maps are kept, so a claim asking for a map
        another claim built gets the same object.
    """
    if dedicated is None:
        dedicated = dedicated_exactly(mech)
    maps, counts = {}, {}

    def build(space, slice_text, depth, mode, levels):
        if dedicated:
            from certify.geometry import Geometry
            from .subdivision import build_map
            # the parameters as udom map --param gives them to --geometry
            # (floats, exactly: dedicated_exactly)
            geom = Geometry.parse(",".join(f"{k}={mech.param_values[k]}"
                                           for k in mech.geometry_dict()))
            m = build_map(space, slice_text, geom=geom, depth=depth, quiet=quiet)
        else:
            from .generic import MAP_KERNELS, pipeline
            from .subdivision import announce_compile
            announce_compile(MAP_KERNELS, quiet)
            m = pipeline(mech).build_map(space, slice_text, depth=depth, mode=mode,
                                         quiet=quiet)
        if levels:
            from .refine import refine
            m = refine(m, levels=levels, quiet=quiet).map
        return m

    def fast_counts(name, key, m):
        if (key, name) not in counts:
            if name == "w_aspects":
                from .regions import w_aspects
                wa = w_aspects(m)
                counts[key, name] = {"w_aspects": len(wa.regions),
                                     "w_aspects_unresolved": len(wa.unresolved)}
            elif name == "uniqueness_domains":
                from .domains import analyze_map
                an = analyze_map(m)
                counts[key, name] = {"uniqueness_domains": len(an.domains),
                                     "basic_regions": len(an.regions),
                                     "unresolved_pieces": len(an.unresolved)}
            else:
                raise ValueError(f"no estimate {name!r}")
        return counts[key, name]

    def mapper(space, slice_text, depth, *, mode=0, levels=0, estimate=()):
        key = (space, slice_text, int(depth), 0 if dedicated else int(mode), int(levels))
        if key not in maps:
            maps[key] = build(*key)
        m = maps[key]
        out = {}
        for name in estimate:
            out.update(fast_counts(name, key, m))
        return m, out

    return mapper

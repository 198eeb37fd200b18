"""Maps for other tools: VTK files of the leaves, label fields on regular grids,
surfaces by marching cubes.

meshio and scikit-image are an optional extra (``pip install "udom[viz]"``):
they are imported when a function needs them, and a missing one is reported
in one line that names the extra (:func:`require`).

* :func:`write_vtu` writes a map as a VTK unstructured grid (``.vtu``): one
  cell per leaf (a hexahedron in 3D, a quadrilateral for a 2D slice), with the
  label code, its decoded fields, the leaf level and the certificate status as
  cell data, for ParaView (threshold on ``dkp`` or ``sp_sign``, clip, contour).
* :func:`label_grid` samples a map's labels at the centres of a regular grid.
* :func:`surfaces` gives the boundary surfaces of sets of labels by marching
  cubes (Lorensen and Cline 1987; :func:`skimage.measure.marching_cubes`).
"""
from __future__ import annotations

import importlib

import numpy as np

from certify.errors import InputError
from certify.labels import fields

from .maps import Map, locate

EXTRA = "viz"
# status of a leaf in the .vtu file when the map carries no certificate
NOT_CERTIFIED = -2


def require(module: str, what: str, extra: str = EXTRA):
    """Import an optional module, or refuse in one line naming the extra
    (``viz`` by default; ``atlas`` for Dask and pyarrow).

    Raises
    ------
    InputError
        ``module`` is not installed (the CLI prints it as ``udom: error: ...``
        and exits with status 2).
    """
    try:
        return importlib.import_module(module)
    except ImportError:
        raise InputError(f"{what} needs {module.split('.')[0]}, an optional extra: "
                         f'pip install "udom[{extra}]"') from None


def _corners(m: Map):
    """Corner points of the leaves and each leaf's corner indices, VTK order."""
    r = m.region
    n = r.ndim
    shift = (m.depth - m.level.astype(np.int64))
    lo = m.coords.astype(np.int64) << shift[:, None]
    size = np.int64(1) << shift
    if n == 3:
        order = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0),
                 (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]      # VTK_HEXAHEDRON
    else:
        order = [(0, 0), (1, 0), (1, 1), (0, 1)]                  # VTK_QUAD
    off = np.array(order, dtype=np.int64)
    fine = lo[:, None, :] + off[None, :, :] * size[:, None, None]   # (L, k, n)
    side = (np.int64(1) << m.depth) + 1
    key = np.zeros(fine.shape[:2], dtype=np.int64)
    for d in range(n):
        key = key * side + fine[..., d]
    uniq, inverse = np.unique(key.ravel(), return_inverse=True)
    idx = np.empty((uniq.size, n), dtype=np.int64)
    rest = uniq.copy()
    for d in range(n - 1, -1, -1):
        idx[:, d] = rest % side
        rest //= side
    pts = r.lo + idx * ((r.hi - r.lo) / float(1 << m.depth))
    if n == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    return pts, inverse.reshape(fine.shape[:2]), ("hexahedron" if n == 3 else "quad")


def cell_fields(m: Map, analysis=None) -> dict:
    """The cell data of :func:`write_vtu`: one array per name, one value per leaf.

    ``label`` (the code, -1 on a boundary leaf), ``boundary`` (1 on a leaf whose
    label is mixed at the finest level), the decoded label fields
    (:func:`certify.labels.fields`; -1 on boundary leaves), ``level``,
    ``status`` (:mod:`certify.maps`: 1 certified, 0 undecided, -1 contradicted,
    2 boundary proved to straddle; ``NOT_CERTIFIED`` = -2 for a map without a
    certificate) and, given an :class:`octree.domains.Analysis`,
    ``basic_region`` (-1 outside every basic region).
    """
    lab = m.label.astype(np.int64)
    bnd = lab < 0
    out = {"label": lab.astype(np.int32), "boundary": bnd.astype(np.int32),
           "level": m.level.astype(np.int32)}
    for name, arr in fields(m.region.space, np.maximum(lab, 0)).items():
        out[name] = np.where(bnd, -1, np.asarray(arr, dtype=np.int64)).astype(np.int32)
    status = m.status if m.status is not None else np.full(m.n_leaves, NOT_CERTIFIED)
    out["status"] = np.asarray(status, dtype=np.int32)
    if analysis is not None:
        out["basic_region"] = np.asarray(analysis.region_of_leaf, dtype=np.int32)
    return out


def write_vtu(m: Map, path, analysis=None) -> dict:
    """Write a map's leaves as a VTK unstructured grid (``.vtu``, meshio).

    Parameters
    ----------
    m : Map
        A 3D map (hexahedra) or a 2D slice (quadrilaterals in the plane z = 0).
    path : str or path
        The ``.vtu`` file.
    analysis : Analysis, optional
        Adds each leaf's basic region (:func:`octree.domains.analyze_map`).

    Returns
    -------
    dict
        ``{"cells": ..., "points": ...}``, the sizes written.

    Notes
    -----
    Corners shared by neighbouring leaves are one point (leaf corners lie on
    the grid of the finest level, so they are matched exactly as integers);
    a leaf next to smaller ones has hanging nodes, which VTK renders without
    trouble. Angles are written as they are (phi, alpha2, alpha3 in
    ``[-pi, pi)``), not wrapped into a torus.

    Examples
    --------
    >>> import os, tempfile
    >>> from octree.subdivision import build_map
    >>> m = build_map("workspace", None, depth=3, quiet=True)
    >>> f = os.path.join(tempfile.mkdtemp(), "map.vtu")
    >>> write_vtu(m, f)["cells"] == m.n_leaves
    True
    """
    meshio = require("meshio", "writing a .vtu file")
    pts, cells, kind = _corners(m)
    data = cell_fields(m, analysis)
    mesh = meshio.Mesh(pts, [(kind, cells)], cell_data={k: [v] for k, v in data.items()})
    meshio.write(str(path), mesh, file_format="vtu")
    return {"cells": int(cells.shape[0]), "points": int(pts.shape[0])}


def label_grid(m: Map, n: int) -> tuple[np.ndarray, list]:
    """Label codes of a 3D map at the centres of a regular ``n``-per-axis grid.

    A sample in a boundary leaf takes the label of the nearest sample in a
    labelled leaf (:func:`scipy.ndimage.distance_transform_edt`), so the sets
    of one label tile the grid and their common surfaces lie midway in the
    boundary leaves, where the label changes.

    Returns
    -------
    codes : (n, n, n) int64
    axes : list of three (n,) arrays, the sample coordinates along each axis
    """
    from scipy import ndimage
    r = m.region
    if r.ndim != 3:
        raise ValueError("label_grid samples 3D maps")
    axes = [r.lo[k] + (np.arange(n) + 0.5) * (r.hi[k] - r.lo[k]) / n for k in range(3)]
    G = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    leaf = locate(m, G)
    codes = np.where(leaf >= 0, m.label[np.maximum(leaf, 0)], -1).astype(np.int64)
    codes = codes.reshape(n, n, n)
    missing = codes < 0
    if missing.any() and not missing.all():
        ind = ndimage.distance_transform_edt(missing, return_distances=False,
                                             return_indices=True)
        codes = codes[tuple(ind)]
    return codes, axes


def surfaces(m: Map, groups: dict, n: int = 64, smooth: float = 0.8) -> dict:
    """Boundary surfaces of sets of labels of a 3D map, by marching cubes.

    Parameters
    ----------
    m : Map (3D)
    groups : dict
        ``name -> callable(codes) -> bool array``: the set of grid samples
        whose surface is wanted (e.g. the codes with ``sp_sign > 0``).
    n : int
        Grid samples per axis (:func:`label_grid`).
    smooth : float
        Standard deviation, in grid cells, of the Gaussian applied to each
        set's indicator before the level 1/2 is traced: the staircase of
        the leaves would otherwise show; 0 keeps it.

    Returns
    -------
    dict
        ``name -> (verts (V, 3), faces (F, 3))`` in the map's coordinates; a
        set with no sample is left out. The grid is padded by one empty
        sample, so that every surface is closed (sets reaching the domain's
        edge, phi = +-pi included, are capped there).
    """
    from scipy import ndimage
    measure = require("skimage.measure", "the 3D surface view")
    codes, axes = label_grid(m, n)
    step = np.array([a[1] - a[0] for a in axes])
    origin = np.array([a[0] for a in axes]) - step
    out = {}
    for name, member in groups.items():
        ind = np.asarray(member(codes), dtype=np.float64)
        if not ind.any():
            continue
        vol = np.pad(ind, 1)
        if smooth > 0:
            vol = ndimage.gaussian_filter(vol, smooth)
        if vol.max() <= 0.5:
            continue
        verts, faces, _, _ = measure.marching_cubes(vol, 0.5, spacing=tuple(step))
        out[name] = (verts + origin, faces)
    return out

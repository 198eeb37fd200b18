"""A map: the leaves of one subdivision, as flat arrays, and its ``.npz`` file."""
from __future__ import annotations

import json
import os
import zipfile
from dataclasses import dataclass, field

import numpy as np

from certify.adjacency import morton_keys
from certify.errors import InputError
from certify.files import replaced
from certify.geometry import Geometry

from .spaces import Region, make_region

FORMAT = "udom-map"
FORMAT_VERSION = 1


@dataclass(repr=False)
class Map:
    """Leaves of an adaptive 2^n-tree over a :class:`~octree.spaces.Region`.

    Attributes
    ----------
    region : Region
    geom : Geometry
    depth, min_depth : int
        Maximum and minimum leaf level.
    level : (L,) int8
        Level of each leaf; its box has side ``(hi - lo) / 2**level``.
    coords : (L, n) int64
        Integer box coordinates at the leaf's level.
    label : (L,) int16
        Label code (:mod:`octree.labels`); -1 for a boundary leaf, mixed at
        ``depth``.
    proven : (L,) uint8
        Label fields proved constant on the leaf by intervals.
    seen : (L, K) int16
        Label codes seen in the leaf (centre first, then distinct corner
        labels of boundary leaves), -1 padded.
    seconds : float
        Wall time of the subdivision.
    status : (L,) int8 or None
        Certificate of each leaf (:mod:`certify.maps`: 1 certified, 0
        undecided, -1 contradicted, 2 boundary proved to straddle), or None
        for a map that has not been certified.
    """

    region: Region
    geom: Geometry
    depth: int
    min_depth: int
    level: np.ndarray
    coords: np.ndarray
    label: np.ndarray
    proven: np.ndarray
    seen: np.ndarray
    seconds: float = 0.0
    extra: dict = field(default_factory=dict)
    status: np.ndarray | None = None
    _faces: tuple | None = field(default=None, init=False, repr=False, compare=False)

    def __repr__(self) -> str:
        r = self.region
        mech = self.extra.get("mechanism")
        parts = [f"space={r.space_name!r}", f"slice={r.slice_text!r}",
                 f"depth={self.depth}", f"leaves={self.n_leaves}"]
        if mech is not None:
            parts.insert(0, f"mechanism={mech!r}")
        if self.status is not None:
            parts.append("certified")
        return f"{type(self).__name__}({', '.join(parts)})"

    @property
    def n_leaves(self) -> int:
        """Number of leaves."""
        return int(self.level.shape[0])

    @property
    def boundary(self) -> np.ndarray:
        return self.label < 0

    def box_bounds(self):
        """(lo, hi) arrays of shape (L, n): the leaf boxes in coordinates."""
        r = self.region
        w = (r.hi - r.lo)[None, :] / (2.0 ** self.level.astype(np.float64))[:, None]
        lo = r.lo[None, :] + self.coords * w
        hi = r.lo[None, :] + (self.coords + 1) * w
        return lo, hi

    def faces(self):
        """``(order, table)``: the leaves in Z-order and the leaf across each
        face of every leaf (:func:`certify.adjacency.face_table`).

        Computed once and kept (2n int32 and one int64 a leaf, 32 bytes in 3D),
        so that the label regions and the aspects of a map share one search of
        its adjacency; recomputed if ``level`` or ``coords`` are replaced.
        """
        from certify.adjacency import face_table, sorted_leaf_keys
        c = self._faces
        if c is None or c[0] is not self.level or c[1] is not self.coords:
            index = sorted_leaf_keys(self.level, self.coords, self.depth)
            table = face_table(self.level, self.coords, self.depth, self.region.periodic, index)
            c = self._faces = (self.level, self.coords, index[1], table)
        return c[2], c[3]

    def measures(self) -> np.ndarray:
        """Area (2D) or volume (3D) of each leaf."""
        r = self.region
        return np.prod(r.hi - r.lo) / (2.0 ** (r.ndim * self.level.astype(np.float64)))

    def centres(self) -> np.ndarray:
        """Centre of each leaf box, (L, n)."""
        lo, hi = self.box_bounds()
        return 0.5 * (lo + hi)

    def label_at(self, point) -> dict:
        """The label of the leaf holding a point, as ``udom regions`` lists it.

        Parameters
        ----------
        point : sequence of float
            Coordinates along the map's axes (``(x, phi)`` in the slice
            ``y=0.5``, ``(rho1, alpha3)`` in a joint slice ``alpha2=...``), or
            all the space's coordinates with the sliced one at the slice
            value. Angles are wrapped into ``[-pi, pi)``.

        Returns
        -------
        dict
            The decoded label (:func:`certify.labels.decode`, or the
            mechanism's decoding for a map of another mechanism) of the leaf,
            read as the region listing reads it
            (:func:`sampled_label`): a boundary leaf whose
            samples agree takes their label, one with mixed samples gives
            ``{"boundary": True}``.

        Raises
        ------
        InputError
            The point has the wrong number of coordinates, is off the slice,
            or lies outside the map's domain.

        Examples
        --------
        >>> from octree import build_map
        >>> m = build_map("joint", "alpha2=asin(1/6)", depth=6)
        >>> m.label_at((4.0, 1.0))["mode"]
        [1, 1]
        """
        r = self.region
        v = np.asarray(point, dtype=np.float64).ravel()
        full = r.fixed.shape[0]
        if v.size == r.ndim:
            P = r.fixed.astype(np.float64).copy()
            P[r.axis_index] = v
        elif v.size == full:
            P = v.copy()
            off = [k for k in range(full) if k not in set(r.axis_index.tolist())]
            for k in off:
                if abs(P[k] - r.fixed[k]) > 1e-12 * max(1.0, abs(r.fixed[k])):
                    raise InputError(f"the point is off the map's slice {r.slice_text}; "
                                     f"give its {', '.join(r.axes)} only")
        else:
            raise InputError(f"a point of this map has {r.ndim} coordinates "
                             f"({', '.join(r.axes)}), not {v.size}")
        if not np.all(np.isfinite(v)):
            raise InputError(f"the point {tuple(v.tolist())} has a non-finite coordinate")
        leaf = int(locate(self, P[None, :])[0])
        if leaf < 0:
            dom = ", ".join(f"{a} in [{lo:g}, {hi:g}]" for a, lo, hi in zip(r.axes, r.lo, r.hi))
            raise InputError(f"the point {tuple(P[r.axis_index].tolist())} lies outside "
                             f"the map's domain ({dom})")
        return self.geom.decode(r.space, int(sampled_label(self)[leaf]))

    def meta(self) -> dict:
        """The file's metadata: format, space, slice, geometry, depths, timing."""
        r = self.region
        return {"format": FORMAT, "version": FORMAT_VERSION, "space": r.space_name,
                "slice": r.slice_text, "geometry": self.geom.as_dict(),
                "depth": self.depth, "min_depth": self.min_depth,
                "seconds": self.seconds, "extra": self.extra}

    def equals(self, other: "Map") -> bool:
        """Same domain, geometry, depths and leaves (timing ignored)."""
        if (self.status is None) != (other.status is None):
            return False
        if self.status is not None and not np.array_equal(self.status, other.status):
            return False
        return (self.meta() | {"seconds": 0} == other.meta() | {"seconds": 0}
                and all(np.array_equal(getattr(self, k), getattr(other, k))
                        for k in ("level", "coords", "label", "proven", "seen")))

    # --- files ---------------------------------------------------------------
    def save(self, path) -> None:
        """Write the map to ``path`` (.npz) atomically.

        The file is written under a temporary name in the same folder and
        renamed over ``path``, so an interrupted run never leaves a
        half-written map.
        """
        arrays = dict(level=self.level, coords=self.coords, label=self.label,
                      proven=self.proven, seen=self.seen)
        if self.status is not None:
            arrays["status"] = self.status
        with replaced(path, ".npz") as fh:
            np.savez_compressed(fh, meta=np.array(json.dumps(self.meta())), **arrays)

    @classmethod
    def load(cls, path, resolve=None) -> "Map":
        """Read a map written by :meth:`save`; a foreign or corrupt file raises InputError.

        ``resolve(meta) -> (geom, region)`` rebuilds the geometry and the
        domain from the file's metadata; the default is the RPR-2PRR's
        (:func:`octree.generic.load_map` passes the one for any mechanism).
        """
        path = os.fspath(path)
        how = "make one with 'udom map ... -o FILE.npz'"
        if os.path.isfile(path) and not zipfile.is_zipfile(path):
            # np.load would read any other file as a pickle and refuse it, naming
            # its allow_pickle option: a hint a user must not follow here
            raise InputError(f"cannot read {path} as a udom map: it is not an .npz archive "
                             f"(or it is a truncated one); {how}")
        try:
            with np.load(path, allow_pickle=False) as data:
                if "meta" not in data.files:
                    raise InputError(f"{path} is not a udom map (no metadata); {how}")
                meta = json.loads(str(data["meta"]))
                arrays = {k: data[k] for k in ("level", "coords", "label", "proven", "seen")}
                status = data["status"] if "status" in data.files else None
        except InputError:
            raise
        except FileNotFoundError:
            raise InputError(f"no such file: {path}")
        except (OSError, KeyError, zipfile.BadZipFile, EOFError,
                json.JSONDecodeError) as exc:
            raise InputError(f"cannot read {path} as a udom map ({type(exc).__name__}: "
                             f"{exc}); it may be truncated or not an .npz map")
        except ValueError as exc:
            if "pickle" not in str(exc):
                raise InputError(f"cannot read {path} as a udom map ({exc}); it may be "
                                 "truncated or not an .npz map")
            # object arrays: numpy's message would point to its allow_pickle option
            raise InputError(f"{path} is not a udom map (it holds Python objects, which "
                             f"a map never does); {how}")
        if meta.get("format") != FORMAT:
            raise InputError(f"{path} is not a udom map (format {meta.get('format')!r})")
        if meta.get("version") != FORMAT_VERSION:
            raise InputError(f"{path} has map format version {meta.get('version')}; "
                             f"this udom reads version {FORMAT_VERSION}")
        if resolve is None:
            geom = Geometry(**meta["geometry"])
            region = make_region(meta["space"], meta["slice"], geom)
        else:
            geom, region = resolve(meta)
        n = arrays["coords"].shape[1] if arrays["coords"].ndim == 2 else -1
        lengths = {len(a) for a in arrays.values()}
        if status is not None:
            lengths.add(len(status))
        if n != region.ndim or len(lengths) != 1:
            raise InputError(f"{path}: leaf arrays are inconsistent; the file is corrupt")
        from certify.maps import leaf_problem
        why = leaf_problem(arrays["level"], arrays["coords"], region.ndim,
                           int(meta["depth"]), int(meta["min_depth"]))
        if why is not None:
            raise InputError(f"{path}: {why}; the file is corrupt")
        from certify.labels import valid_codes
        for key in ("label", "seen"):
            bad = ~valid_codes(region.space, arrays[key])
            if bad.any():
                raise InputError(f"{path}: {int(bad.sum())} {key} code(s) are no labels "
                                 f"(e.g. {int(np.asarray(arrays[key])[bad][0])}); the file "
                                 "is corrupt")
        return cls(region=region, geom=geom, depth=int(meta["depth"]),
                   min_depth=int(meta["min_depth"]), seconds=float(meta["seconds"]),
                   extra=meta.get("extra", {}), status=status, **arrays)


def locate(m: Map, P) -> np.ndarray:
    """Index of the leaf holding each point (N, 3) of full coordinates, -1 outside.

    Uses the same Morton keys as :mod:`certify.adjacency`: the holding leaf is the
    one with the largest leaf key not above the point's finest-cell key.
    Angles on periodic axes are wrapped into the domain first.
    """
    r = m.region
    P = np.atleast_2d(np.asarray(P, dtype=np.float64))
    V = P[:, r.axis_index].copy()
    top = np.int64(1) << m.depth
    for d in range(r.ndim):
        if r.periodic[d]:
            span = r.hi[d] - r.lo[d]
            V[:, d] = r.lo[d] + np.mod(V[:, d] - r.lo[d], span)
    u = (V - r.lo) / (r.hi - r.lo)
    inside = np.all((u >= 0) & (u <= 1), axis=1) & np.all(np.isfinite(u), axis=1)
    cells = np.clip(np.floor(np.nan_to_num(u) * top).astype(np.int64), 0, top - 1)
    shift = (m.depth - m.level.astype(np.int64))
    keys = morton_keys(m.coords << shift[:, None], m.depth)
    order = np.argsort(keys, kind="stable")
    pos = np.searchsorted(keys[order], morton_keys(cells, m.depth), side="right") - 1
    return np.where(inside & (pos >= 0), order[np.maximum(pos, 0)], -1)


def sampled_label(m: Map) -> np.ndarray:
    """The label of each leaf as samples read it (pictures, :meth:`Map.label_at`).

    A uniform leaf keeps its proved label. A boundary leaf whose sampled
    labels (centre and corners) all agree takes that label; leaves with mixed
    samples give -1. Regions are not built from it (a leaf whose samples
    agree can still hold a boundary): see :func:`octree.joins.region_key`.
    """
    seen = m.seen
    valid = seen >= 0
    agree = np.where(valid, seen == seen[:, :1], True).all(axis=1)
    return np.where(m.label >= 0, m.label, np.where(agree, seen[:, 0], -1)).astype(np.int64)

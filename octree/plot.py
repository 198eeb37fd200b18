"""Pictures of maps (matplotlib, Agg backend: no screen needed), one colour scheme.

Every figure colours what it fills through :data:`SCHEME`: one colour per
meaning, from the colour-blind-safe palette of Okabe and Ito (2008), the same
in the maps, the aspects, the uniqueness domains and the 3D views:

* det A > 0 is sky blue and det A < 0 orange, wherever it is drawn (a W-aspect,
  a basic region, a uniqueness domain or its joint image); a region of the
  same sign with more than two DKP solutions (the RPR-2PRR's dkp = 4 regions,
  bounded by S_C) takes the darker shade of the same hue (blue, vermillion);
* unreachable poses and joint points with no DKP solution recede in light
  grey, boundary leaves (label mixed at the finest level) in mid grey; on a
  certified map, boundary leaves proved to straddle stay mid grey and
  undecided leaves are black (:func:`leaf_meanings`);
* joint points are coloured by their number of DKP solutions (2 reddish
  purple, 4 bluish green, 6 yellow): each has as many solutions with
  det A > 0 as with det A < 0 in the RPR-2PRR, so the sign is no meaning there.

Curves keep the paper's colours (section IV.B, Figs. 2, 3, 7): serial
singularities red (vermillion), parallel blue, the characteristic surface
green, drawn on top of the fills with a white halo so that they stay visible
on any fill and on the axes.

Each filled collection carries its meaning as its ``gid``, so a test (or a
reader of an SVG) can check which colour a figure used for which meaning.
"""
from __future__ import annotations

import math

import numpy as np

from certify.boxes import JOINT, WORKSPACE
from certify.derive import derive
from certify.expressions import split_slice
from certify.labels import decode
from certify.leaves import CONTRADICTED, STRADDLE, UNDECIDED

from .design import Design
from .maps import Map
from .spaces import UNITS

# Okabe and Ito (2008), "Color Universal Design"
OKABE_ITO = {"orange": "#E69F00", "sky blue": "#56B4E9", "bluish green": "#009E73",
             "yellow": "#F0E442", "blue": "#0072B2", "vermillion": "#D55E00",
             "reddish purple": "#CC79A7", "black": "#000000"}
LIGHT_GREY, MID_GREY = "#E8E8E8", "#A6A6A6"

# meaning -> (colour, words of the legend); the one mapping every figure uses
SCHEME = {
    "det A > 0": (OKABE_ITO["sky blue"], "det A > 0"),
    "det A > 0, more DKP": (OKABE_ITO["blue"], "det A > 0, more DKP solutions"),
    "det A < 0": (OKABE_ITO["orange"], "det A < 0"),
    "det A < 0, more DKP": (OKABE_ITO["vermillion"], "det A < 0, more DKP solutions"),
    "unreachable": (LIGHT_GREY, "unreachable"),
    "no DKP": (LIGHT_GREY, "no DKP solution"),
    "outside": (LIGHT_GREY, "outside"),
    "boundary": (MID_GREY, "boundary leaf (label changes inside)"),
    "2 DKP": (OKABE_ITO["reddish purple"], "2 DKP solutions"),
    "4 DKP": (OKABE_ITO["bluish green"], "4 DKP solutions"),
    "6 DKP": (OKABE_ITO["yellow"], "6 DKP solutions"),
    # certificate of a leaf (certify.maps): certified leaves keep their label's colour
    "straddle": (MID_GREY, "boundary leaf, proved to straddle"),
    "undecided": (OKABE_ITO["black"], "undecided"),
    "contradicted": (OKABE_ITO["yellow"], "contradicted (circled)"),
}
LINES = {"serial": OKABE_ITO["vermillion"], "parallel": OKABE_ITO["blue"],
         "characteristic": OKABE_ITO["bluish green"], "path": OKABE_ITO["black"]}
CUSP = dict(marker="*", color=OKABE_ITO["yellow"], mec="black", mew=0.8)


def colour(meaning: str) -> str:
    """The colour of a meaning of :data:`SCHEME` (a colour string passes through)."""
    return SCHEME[meaning][0] if meaning in SCHEME else meaning


# --- labels in words --------------------------------------------------------------
def _plural(n: int, what: str) -> str:
    return f"{n} {what}" + ("" if n == 1 else "s")


def aspect_meaning(sign: int, dkp: int | None = None) -> str:
    """The :data:`SCHEME` key of a workspace set with one sign of det A."""
    key = "det A > 0" if sign > 0 else "det A < 0"
    return key + (", more DKP" if dkp is not None and dkp > 2 else "")


def field_meaning(space: int, d: dict) -> str:
    """The :data:`SCHEME` key of a decoded label (any mechanism's labels)."""
    if d.get("boundary"):
        return "boundary"
    if space == WORKSPACE or "sp_sign" in d or "reachable" in d:
        if d.get("reachable") is False:
            return "unreachable"
        if "sp_sign" in d:
            return aspect_meaning(d["sp_sign"], d.get("dkp"))
    n = d.get("dkp")
    if n is None:
        return "outside"
    if n == 0:
        return "no DKP"
    return f"{n} DKP" if f"{n} DKP" in SCHEME else "6 DKP"


def fields_text(d: dict, space: int | None = None) -> str:
    """A decoded label in words (any mechanism's labels)."""
    if d.get("boundary"):
        return SCHEME["boundary"][1]
    if d.get("reachable") is False:
        return "unreachable"
    if "sp_sign" in d:
        sign = "det A > 0" if d["sp_sign"] > 0 else "det A < 0"
        out = f"{sign}, reachable"
        if "dkp" in d:
            out += f", {_plural(d['dkp'], 'DKP solution')}"
            if "dkp_in_aspect" in d:
                out += f" ({d['dkp_in_aspect']} in its aspect)"
        return out
    if "dkp" in d:
        if d["dkp"] == 0:
            return "no DKP solution"
        out = _plural(d["dkp"], "DKP solution")
        if "dkp_pos" in d:
            out += f" ({d['dkp_pos']} with det A > 0, {d['dkp_neg']} with det A < 0)"
        return out
    return ", ".join(f"{k} = {v}" for k, v in d.items() if k != "reachable")


def label_text(space: int, code: int, describe=None) -> str:
    """A label code in words; the working mode of a joint label is left out (the
    joint panels name it beside the axes, :func:`mark_modes`)."""
    return fields_text(decode(space, code) if describe is None else describe(code), space)


def label_meanings(m: Map, describe=None) -> dict:
    """code -> (SCHEME key, words) for the codes of a map."""
    sp = m.region.space
    out = {}
    for c in np.unique(m.label):
        d = decode(sp, c) if describe is None else describe(int(c))
        out[int(c)] = (field_meaning(sp, d), fields_text(d, sp))
    return out


def slice_words(text: str | None) -> str:
    """A slice as the user wrote it, spaced: ``"alpha2=asin(1/6)"`` -> ``"alpha2 = asin(1/6)"``."""
    if not text:
        return ""
    name, value = split_slice(text)
    return f"{name} = {value}"


# --- drawing ---------------------------------------------------------------------
def draw_boxes(ax, lo, hi, meanings, alpha=1.0, hatch=None, zorder=1) -> None:
    """Fill axis-aligned rectangles ``[lo, hi]`` (arrays (N, 2)).

    ``meanings`` holds one :data:`SCHEME` key (or a colour) per box; boxes of
    one meaning are one collection, whose ``gid`` is the meaning.
    """
    lo, hi = np.asarray(lo), np.asarray(hi)
    verts = np.stack([np.stack([lo[:, 0], lo[:, 1]], 1), np.stack([hi[:, 0], lo[:, 1]], 1),
                      np.stack([hi[:, 0], hi[:, 1]], 1), np.stack([lo[:, 0], hi[:, 1]], 1)],
                     axis=1)
    meanings = np.asarray(meanings, dtype=object)
    for key in dict.fromkeys(meanings.tolist()):
        sel = meanings == key
        _fill(ax, verts[sel], key, alpha, hatch, zorder)


def _fill(ax, verts, key, alpha=1.0, hatch=None, zorder=1):
    from matplotlib.collections import PolyCollection
    from matplotlib.colors import to_rgb
    # a faded fill is the colour mixed with white, drawn opaque: with alpha the
    # overlapping edges of neighbouring boxes would show as a grid
    c = tuple(alpha * np.array(to_rgb(colour(key))) + (1.0 - alpha))
    # edges in the face colour close the hairline gaps antialiasing leaves
    # between neighbouring boxes (the "white cracks")
    kw = dict(facecolors=[c], edgecolors=[c], linewidths=0.25, zorder=zorder)
    if hatch:
        kw.update(hatch=hatch)
        try:   # hatchcolor: matplotlib >= 3.10; older ones hatch in the edge colour
            pc = PolyCollection(list(verts), hatchcolor="white", **kw)
        except (TypeError, AttributeError):
            kw.update(edgecolors="white")
            pc = PolyCollection(list(verts), **kw)
    else:
        pc = PolyCollection(list(verts), **kw)
    pc.set_gid(key if key in SCHEME else None)
    ax.add_collection(pc)
    return pc


def patch(meaning: str, text: str | None = None, hatch=None):
    """A legend handle of a meaning of :data:`SCHEME`."""
    from matplotlib.patches import Patch
    kw = dict(hatch=hatch, edgecolor="white") if hatch else dict(edgecolor="0.5")
    return Patch(facecolor=colour(meaning), label=text or SCHEME[meaning][1], **kw)


def line_handle(colour_, text, **kw):
    from matplotlib.lines import Line2D
    return Line2D([], [], color=colour_, label=text, **kw)


def legend_under(ax, handles, ncol=2, offset=0.11, right=False) -> None:
    """One legend under the axes (right of them with ``right``): outside them,
    so that it covers no data.

    Handles with the same text are shown once. The legend is an artist of its
    own: a later ``ax.legend()`` does not replace it.
    """
    from matplotlib.legend import Legend
    seen = {}
    for h in handles:
        seen.setdefault(h.get_label(), h)
    hs = list(seen.values())
    where = (dict(loc="upper left", bbox_to_anchor=(1.04, 1.0), ncol=1) if right else
             dict(loc="upper center", bbox_to_anchor=(0.5, -offset), ncol=ncol))
    leg = Legend(ax, hs, list(seen), fontsize=8, frameon=False, **where)
    # outside the axes: the layout leaves it out (it would squeeze the axes to
    # nothing) and the saved picture grows to hold it (:func:`save`)
    leg.set_in_layout(False)
    ax.add_artist(leg)


def halo(lw=1.6):
    """Path effects: a white halo under a curve, visible on any fill."""
    from matplotlib import patheffects as pe
    return [pe.Stroke(linewidth=lw + 2.2, foreground="white"), pe.Normal()]


#: certificate status (:mod:`certify.maps`) -> SCHEME key of a leaf drawn by
#: its status rather than its label (a certified leaf keeps its label's colour)
STATUS_MEANINGS = {STRADDLE: "straddle", UNDECIDED: "undecided",
                   CONTRADICTED: "contradicted"}


def leaf_meanings(m: Map, describe=None) -> list:
    """The :data:`SCHEME` key of each leaf: its label's meaning, or on a
    certified map (``m.status`` set) its status's where it is not certified
    (:data:`STATUS_MEANINGS`): a boundary proved to straddle is mid grey, an
    undecided leaf black, so that what is proved and what is not differ in
    the picture."""
    mean = label_meanings(m, describe)
    keys = [mean[int(c)][0] for c in m.label]
    if m.status is not None:
        st = np.asarray(m.status)
        for code, key in STATUS_MEANINGS.items():
            for i in np.flatnonzero(st == code):
                keys[i] = key
    return keys


def map_handles(m: Map, describe=None) -> list:
    """Legend handles of a map's labels, in words; one per meaning and text; on a
    certified map, the statuses drawn (:func:`leaf_meanings`) too."""
    out, seen = [], set()
    order = sorted(label_meanings(m, describe).items(), key=lambda kv: (kv[0] < 0, kv[0]))
    drawn = set(leaf_meanings(m, describe)) if m.status is not None else None
    for _, (key, text) in order:
        if drawn is not None and key not in drawn:
            continue         # every leaf of this meaning is drawn by its status
        if (key, text) not in seen:
            seen.add((key, text))
            out.append(patch(key, text))
    if drawn is not None:
        out += [patch(k) for k in STATUS_MEANINGS.values() if k in drawn]
    return out


def mark_serial_joint(ax, rho_lo=0.0, lw=2.4, alpha3=(-math.pi, 0.0, math.pi)) -> list:
    """The RPR-2PRR's serial singularities in a joint slice (rho1, alpha3):
    ``sin alpha3 = 0`` (the values ``alpha3`` shown) and ``rho1 = 0``, drawn on
    top and clipped to the axes grown by 2 %, so that those on the axes' edges
    are seen whole while those outside a zoom's view are not drawn at all (not
    clipping them drew them across the figure and broke its layout)."""
    from matplotlib.transforms import Bbox, TransformedBbox
    kw = dict(color=LINES["serial"], lw=lw, zorder=6, solid_capstyle="butt")
    grown = TransformedBbox(Bbox([[-0.02, -0.02], [1.02, 1.02]]), ax.transAxes)
    lines = [ax.axhline(v, **kw) for v in alpha3]
    if rho_lo <= 0.0:
        lines.append(ax.axvline(0.0, **kw))
    for line in lines:
        line.set_clip_box(grown)
    return [line_handle(LINES["serial"], "serial: sin(alpha3) = 0, rho1 = 0", lw=lw)]


def mark_modes(ax, alpha2: float) -> None:
    """Name the working mode (sign cos alpha2, sign sin alpha3) of each half of a
    joint slice ``alpha2 = const``, right of the axes (outside the data)."""
    s2 = "+1" if math.cos(alpha2) > 0 else "-1"
    for a3, s3 in ((math.pi / 2, "+1"), (-math.pi / 2, "-1")):
        ax.annotate(f"mode ({s2},{s3})", (1.01, a3), xycoords=("axes fraction", "data"),
                    rotation=90, va="center", ha="left", fontsize=8, color="0.25",
                    annotation_clip=False)


def axis_label(r, k):
    """``"x [length]"``, ``"phi [rad]"``: axis ``k`` of a region with its unit."""
    return f"{r.axes[k]} [{UNITS.get(r.axes[k], 'rad' if r.periodic[k] else 'length')}]"


def draw_map(ax, m: Map, regions=None, legend=True, alpha=1.0, legend_below=False,
             describe=None, shift=0.0, modes=True) -> list:
    """Draw a 2D map on matplotlib axes, coloured by :data:`SCHEME`, region ids.

    Parameters
    ----------
    ax : matplotlib Axes
    m : Map (2D)
    regions : list of :class:`octree.regions.Component`, optional
        Their ids are written at their interior points (small regions are
        skipped to keep the picture readable).
    legend : bool
        A legend of the labels in words, right of the axes (below them with
        ``legend_below``); it stays when the caller adds a legend of its own.
    describe : callable, optional
        ``code -> dict`` of label fields, for a mechanism other than the
        RPR-2PRR.
    shift : float
        Drawn shifted by this much along the second axis (a periodic copy).
    modes : bool
        Name the working modes of a joint slice beside the axes (:func:`mark_modes`).

    Returns
    -------
    list
        The legend handles of the labels (for a caller's own legend).
    """
    r = m.region
    if r.ndim != 2:
        raise ValueError("only 2D slices can be drawn; map a slice with --slice")
    lo, hi = m.box_bounds()
    if shift:
        lo, hi = lo + [0.0, shift], hi + [0.0, shift]
    draw_boxes(ax, lo, hi, leaf_meanings(m, describe), alpha)
    ax.set_xlim(r.lo[0], r.hi[0])
    ax.set_ylim(r.lo[1], r.hi[1])
    ax.set_xlabel(axis_label(r, 0))
    ax.set_ylabel(axis_label(r, 1))
    if regions:
        total = np.prod(r.hi - r.lo)
        for reg in regions:
            if reg.measure > 2e-3 * total and reg.label.get("reachable", True):
                ax.annotate(str(reg.id), reg.point, ha="center", va="center", fontsize=8,
                            bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="0.3",
                                      lw=0.5, alpha=0.85))
    handles = map_handles(m, describe)
    if modes and describe is None and r.space == JOINT and r.axes == ("rho1", "alpha3"):
        mark_modes(ax, r.slice_value)
    if legend:
        if legend_below:
            legend_under(ax, handles)
        else:
            from matplotlib.legend import Legend
            ax.add_artist(Legend(ax, handles, [h.get_label() for h in handles], fontsize=8,
                                 frameon=False, loc="upper left",
                                 bbox_to_anchor=(1.06, 1.0)))
    return handles


def figure(*args, **kw):
    """A matplotlib figure on the Agg backend (no screen needed)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt.subplots(*args, **kw)


def save(fig, path) -> None:
    """Save a figure (legends outside the axes included) and close it."""
    import matplotlib.pyplot as plt
    from matplotlib.legend import Legend
    if fig.get_layout_engine() is None:
        fig.tight_layout()
    # legends drawn outside the axes are not in the tight box unless named
    extra = [a for ax in fig.axes for a in ax.artists if isinstance(a, Legend)]
    extra += list(fig.legends) + list(fig.texts) + [t for ax in fig.axes for t in ax.texts]
    extra += [t for t in (getattr(fig, "_suptitle", None),) if t is not None]
    fig.savefig(path, bbox_inches="tight", bbox_extra_artists=extra)
    plt.close(fig)


def working_mode_words(design) -> str:
    """``"working mode 1 (+1, -1)"`` of a mechanism's workspace map, or
    ``"every working mode"`` where the derivation proved the labels the same."""
    d = derive(design.mechanism)
    if d.mode_independent:
        return "every working mode"
    signs = ", ".join(f"{s:+d}" for s in d.mode_names[design.mode])
    return f"working mode {design.mode} ({signs})"


def map_title(m: Map, what: str | None = None) -> str:
    """``RPR-2PRR workspace, y = 0.5: ...``: the slice as the user wrote it."""
    r = m.region
    name = m.extra.get("mechanism", "RPR-2PRR")
    where = f", {slice_words(r.slice_text)}" if r.slice_text else ""
    if r.space == WORKSPACE and isinstance(m.geom, Design):
        where += f", {working_mode_words(m.geom)}"
    return (f"{name} {r.space_name}{where}: "
            + (what or f"labels of {m.n_leaves} leaves, depth {m.depth}"))


def plot_map(m: Map, path, regions=None, title=None, describe=None) -> None:
    """Draw a 2D map to a PNG file (see :func:`draw_map`), its legend below it."""
    if m.region.ndim != 2:
        raise ValueError("only 2D slices can be drawn; map a slice with --slice")
    fig, ax = figure(figsize=(8, 7.4), dpi=120)
    handles = draw_map(ax, m, regions, describe=describe, legend=False)
    if describe is None and m.region.space == JOINT and m.region.axes == ("rho1", "alpha3"):
        handles += mark_serial_joint(ax)
    legend_under(ax, handles)
    ax.set_title(title or map_title(m), fontsize=10)
    save(fig, path)


# --- paths on maps: periodic axes --------------------------------------------------
def _unwrapped(phi):
    """phi along a path, unwrapped (continuous), shifted so that it starts in [-pi, pi)."""
    u = np.unwrap(np.asarray(phi, dtype=np.float64))
    return u - 2 * math.pi * math.floor((u[0] + math.pi) / (2 * math.pi))


def draw_periodic_path(ax, m: Map, x, phi, alpha=1.0, **line) -> tuple:
    """A path drawn on a map with a periodic second axis, unwrapped so that it
    can be followed across phi = +-pi: the axis is extended past the wrap and
    the map drawn again there (a periodic copy), with the wrap dashed.

    Returns the (lower, upper) limits of the second axis.
    """
    r = m.region
    u = _unwrapped(phi)
    lo_y, hi_y = r.lo[1], r.hi[1]
    span = hi_y - lo_y
    y0, y1 = min(lo_y, u.min() - 0.15), max(hi_y, u.max() + 0.15)
    if y0 < lo_y:
        draw_map(ax, m, legend=False, alpha=alpha * 0.8, shift=-span, modes=False)
        ax.axhline(lo_y, color="0.2", lw=1, ls="--", zorder=4)
    if y1 > hi_y:
        draw_map(ax, m, legend=False, alpha=alpha * 0.8, shift=span, modes=False)
        ax.axhline(hi_y, color="0.2", lw=1, ls="--", zorder=4)
    ax.plot(x, u, zorder=7, path_effects=halo(line.get("lw", 2)), **line)
    _arrows(ax, np.asarray(x), u, line.get("color", "black"))
    ax.set_ylim(y0, y1)
    return y0, y1


def _arrows(ax, x, y, col, n=3):
    """Arrowheads along a path, in its direction."""
    k = len(x)
    for j in range(1, n + 1):
        i = int(j * (k - 1) / (n + 1))
        if i + 1 < k:
            ax.annotate("", (x[i + 1], y[i + 1]), (x[i], y[i]), zorder=8,
                        arrowprops=dict(arrowstyle="-|>", color=col, lw=0, mutation_scale=14))


# --- the trajectory and loop figures (udom trajectory / loop --plot) ----------------
def _joint_slice_of(slice_text: str, geom) -> str:
    """The joint slice holding the images of a workspace slice ``y=EXPR``:
    ``alpha2=asin(EXPR/l2)`` (docs/model.md, fact 4), written as the user wrote y."""
    expr = split_slice(slice_text)[1]
    try:
        float(expr)
    except ValueError:
        expr = f"({expr})"
    return f"alpha2=asin({expr}/{geom.l2:g})"


def plot_trajectory(result: dict, analysis, path=None, geom=None, depth: int = 9):
    """Workspace and joint panels of a trajectory, like the paper's Fig. 10.

    Left, the path on the workspace slice with its certified S_C and S_P
    crossings and the basic regions B; right, its images in the working modes
    (1, 1) and (1, -1) on the joint slice ``alpha2 = asin(y / l2)``, with the
    certified cusps. Saved to ``path`` (PNG), or returned as a figure when
    ``path`` is None.
    """
    from certify.geometry import Geometry

    from .subdivision import build_map
    geom = geom or Geometry()
    fig, (a1, a2) = figure(1, 2, figsize=(15, 8.4), dpi=100)
    h1 = draw_map(a1, analysis.map, alpha=0.85, legend=False)
    S = np.array(result["_samples"])
    a1.plot(S[:, 0], S[:, 1], color=LINES["path"], lw=2, zorder=7, path_effects=halo(2))
    _arrows(a1, S[:, 0], S[:, 1], LINES["path"])
    P = np.array(result["points"])
    a1.plot(P[0, 0], P[0, 1], "o", color="white", mec="black", ms=8, zorder=8)
    a1.plot(P[-1, 0], P[-1, 1], "s", color="white", mec="black", ms=8, zorder=8)
    for c in result["sc_crossings"]:
        a1.plot(np.mean(c["x"]), np.mean(c["phi"]), "v", color=LINES["characteristic"],
                mec="black", ms=9, zorder=8)
    for c in result["sp_crossings"]:
        a1.plot(np.mean(c["x"]), np.mean(c["phi"]), "X", color=LINES["parallel"],
                mec="black", ms=9, zorder=8)
    for r in analysis.regions:
        a1.annotate(f"B{r.id}", r.point, fontsize=8, ha="center", zorder=9,
                    bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="0.3", lw=0.5))
    h1 = [line_handle(LINES["path"], "path", lw=2),
          line_handle("white", "start", marker="o", mec="black", ls="none", ms=8),
          line_handle("white", "end", marker="s", mec="black", ls="none", ms=8),
          line_handle(LINES["characteristic"], "S_C crossing (certified)", marker="v",
                      mec="black", ls="none", ms=9),
          line_handle(LINES["parallel"], "S_P crossing (certified)", marker="X",
                      mec="black", ls="none", ms=9)] + h1
    legend_under(a1, h1, ncol=3)
    a1.set_title(f"workspace, {slice_words(result['slice'])}: the path and the basic "
                 "regions B", fontsize=10)
    jslice = _joint_slice_of(result["slice"], geom)
    jm = build_map("joint", jslice, geom=geom, depth=depth)
    h2 = draw_map(a2, jm, alpha=0.85, legend=False)
    h2 = mark_serial_joint(a2) + h2
    styles = {(1, 1): ("-", "black"), (1, -1): ("--", "0.15")}
    for im in result["_images"]:
        key = tuple(im["mode"])
        if key in styles:
            ls, col = styles[key]
            a3 = (np.array(im["alpha3"], dtype=np.float64) + math.pi) % (2 * math.pi) - math.pi
            rho = np.array(im["rho1"], dtype=np.float64)
            cut = np.flatnonzero(np.abs(np.diff(a3)) > math.pi) + 1   # break at the wrap
            for rr, aa in zip(np.split(rho, cut), np.split(a3, cut)):
                a2.plot(rr, aa, ls, color=col, lw=2, zorder=7, path_effects=halo(2))
            _arrows(a2, rho, a3, col)
            h2.insert(0, line_handle(col, f"image, mode {key}", ls=ls, lw=2))
    for c in result["cusps"]:
        a2.plot(np.mean(c["rho1"]), np.mean(c["alpha3"]), ms=13, zorder=8, ls="none", **CUSP)
    h2.insert(0, line_handle(CUSP["color"], "cusp (certified)", ms=13, ls="none",
                             **{k: v for k, v in CUSP.items() if k != "color"}))
    legend_under(a2, h2, ncol=2)
    a2.set_title(f"joint space, {slice_words(jslice)}: images of the path", fontsize=10)
    verdict = ("joins two uniqueness domains without a singularity"
               if result["joins_uniqueness_domains"] else "does not join two uniqueness domains")
    fig.suptitle(f"Trajectory {verdict}", fontsize=11)
    if path is None:
        return fig
    save(fig, path)


def _zoom_box(ax, box, label="zoom"):
    """Mark on ``ax`` the rectangle ``(x0, x1, y0, y1)`` that another panel zooms on."""
    from matplotlib.patches import Rectangle
    x0, x1, y0, y1 = box
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ec="black", lw=1.2,
                           zorder=9))
    ax.annotate(label, (x1, y1), xytext=(3, 3), textcoords="offset points", fontsize=8,
                zorder=9)


def plot_loop(result: dict, path=None, geom=None, depth: int = 9, zoom: float = 3.0):
    """A loop in a joint slice and its certified lift in the workspace, each with a zoom.

    Top, the joint slice and, right of it, the square of half-side
    ``zoom * r`` around the loop's centre (the loop's radius ``r`` is 0.1 by
    default: it would hide under its markers). Bottom, the workspace slice
    holding the lift and a zoom on the lift. The lift is drawn with phi
    unwrapped (:func:`draw_periodic_path`): where it passes phi = -pi (or pi)
    the axis goes on past it and the map is drawn again there, so the lift is
    one unbroken line that can be followed. Arrowheads give the direction.
    Saved to ``path`` (PNG), or returned when ``path`` is None.
    """
    from certify.geometry import Geometry

    from .subdivision import build_map
    geom = geom or Geometry()
    fig, axes = figure(2, 2, figsize=(15, 14), dpi=100)
    (a1, az), (a2, a2z) = axes
    jm = build_map("joint", result["slice"], geom=geom, depth=depth)
    p = result["path"]
    rc, ac = result["centre"]
    h = zoom * result["radius"]
    start = result["joint_start"]
    hj = hs = None
    for ax in (a1, az):
        hj = draw_map(ax, jm, alpha=0.85, legend=False, modes=ax is a1)
        hs = mark_serial_joint(ax)
        ax.plot(p["rho1"], p["alpha3"], color=LINES["path"], lw=1.6, zorder=7)
        ax.plot(start[0], start[2], "o", color="white", mec="black", ms=5, zorder=8)
        ax.plot(rc, ac, ms=9, zorder=8, ls="none", **CUSP)
    az.set_xlim(rc - h, rc + h)
    az.set_ylim(ac - h, ac + h)
    _arrows(az, np.array(p["rho1"]), np.array(p["alpha3"]), LINES["path"], n=4)
    _zoom_box(a1, (rc - h, rc + h, ac - h, ac + h))
    common = [line_handle(LINES["path"], "joint loop", lw=1.6),
              line_handle("white", "start = end joint point", marker="o", mec="black",
                          ls="none", ms=6),
              line_handle(CUSP["color"], "centre (a certified cusp)", ms=10, ls="none",
                          **{k: v for k, v in CUSP.items() if k != "color"})]
    legend_under(az, common + hs + hj, right=True)
    a1.set_title(f"joint space, {slice_words(result['slice'])}", fontsize=10)
    az.set_title(f"zoom: the loop of radius {result['radius']:g} around "
                 f"({rc:.4g}, {ac:.4g})", fontsize=10)
    y = result["start_pose"][1]
    a2text = split_slice(result["slice"])[1]
    wm = build_map("workspace", f"y={y!r}", geom=geom, depth=depth)
    x = np.asarray(p["x"], dtype=np.float64)
    u = _unwrapped(p["phi"])
    hw = None
    for ax in (a2, a2z):
        hw = draw_map(ax, wm, alpha=0.85, legend=False)
        draw_periodic_path(ax, wm, x, p["phi"], alpha=0.85, color=LINES["path"], lw=2)
        ax.plot(x[0], u[0], "o", color="white", mec="black", ms=8, zorder=9)
        ax.plot(x[-1], u[-1], "s", color="white", mec="black", ms=8, zorder=9)
    mx = max(0.15, 0.15 * np.ptp(x))
    my = max(0.15, 0.15 * np.ptp(u))
    box = (x.min() - mx, x.max() + mx, u.min() - my, u.max() + my)
    a2z.set_xlim(*box[:2])
    a2z.set_ylim(*box[2:])
    _zoom_box(a2, box)
    hl = [line_handle(LINES["path"], "the lift (phi unwrapped)", lw=2),
          line_handle("white", "start pose", marker="o", mec="black", ls="none", ms=8),
          line_handle("white", "end pose", marker="s", mec="black", ls="none", ms=8)]
    lo_y, hi_y = a2.get_ylim()
    if lo_y < wm.region.lo[1] or hi_y > wm.region.hi[1]:
        hl.append(line_handle("0.2", "phi = +-pi: the map goes on past it (periodic)",
                              ls="--", lw=1))
    legend_under(a2z, hl + hw, right=True)
    sign = result.get("det_a_sign")
    a2.set_title(f"workspace, y = l2 sin({a2text}) = {y:.6g}: the lift"
                 + (f" (det A {'> 0' if sign > 0 else '< 0'} all along)" if sign else ""),
                 fontsize=10)
    a2z.set_title("zoom: the lift, from the start pose (circle) to the end pose (square)",
                  fontsize=10)
    what = ("changes assembly mode" if result["assembly_mode_changed"]
            else "returns to its start pose")
    fig.suptitle(f"Certified lift {what}" if result["certified"] else "Lift not certified",
                 fontsize=11)
    if path is None:
        return fig
    save(fig, path)

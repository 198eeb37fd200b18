"""Certified cells of a design plane on disk and in pictures (``udom cells``).

The computation is :func:`certify.cells.design_cells`: the curves of the
design plane where the cusp count of a joint slice can change, derived
exactly, enclosed by certified boxes, and the cells between them, each with
its count certified at one rational design. This module writes the cells to
Parquet (one row per cell, :func:`write_cells`), draws them
(:func:`plot_cells`: cells coloured by count with the Okabe-Ito palette of
:mod:`octree.atlas`, the critical boxes that enclose the curves in dark
colours) and runs the command (:func:`run_cells`).

Parquet columns: ``id``, ``count`` (null when ``undecided``), ``status``
(``certified`` or ``undecided``), per varied parameter ``NAME`` the rational
point (``NAME`` as float64, ``NAME_exact`` as text) and the bounding box
(``NAME_min``, ``NAME_max``, rounded outwards), ``area`` (of the cell's
boxes), ``boxes``, ``seconds`` and ``boxes_examined`` (the count's cusp
search), ``message``. The schema metadata ``udom_cells`` holds the summary
(:meth:`certify.cells.Cells.summary`: the curves, the settings, the times).
"""
from __future__ import annotations

import json
import math
import time
from fractions import Fraction

from certify.cells import design_cells

from .atlas import OKABE_ITO
from .export import require
from .subdivision import progress as progress_bar

#: schema metadata key of a cells file (the summary, JSON)
META_KEY = b"udom_cells"
#: colours of the critical boxes of each curve (dark; the cells take OKABE_ITO)
CURVE_COLOURS = ("#000000", "#D55E00", "#0072B2", "#CC79A7", "#999999", "#009E73")


def _down(q: Fraction) -> float:
    f = float(q)
    return math.nextafter(f, -math.inf) if Fraction(f) > q else f


def _up(q: Fraction) -> float:
    f = float(q)
    return math.nextafter(f, math.inf) if Fraction(f) < q else f


def cells_table(cells):
    """The cells as a ``pyarrow.Table``, one row per cell (module notes)."""
    pa = require("pyarrow", "writing the cells", "atlas")
    names = [r.name for r in cells.ranges]
    fields = [pa.field("id", pa.int32(), nullable=False), pa.field("count", pa.int32()),
              pa.field("status", pa.string(), nullable=False)]
    for n in names:
        fields += [pa.field(n, pa.float64()), pa.field(f"{n}_exact", pa.string()),
                   pa.field(f"{n}_min", pa.float64()), pa.field(f"{n}_max", pa.float64())]
    fields += [pa.field("area", pa.float64()), pa.field("boxes", pa.int32()),
               pa.field("seconds", pa.float64()), pa.field("boxes_examined", pa.int32()),
               pa.field("message", pa.string())]
    rows = []
    for c in cells.cells:
        row = {"id": c["id"], "count": c["count"], "status": c["status"],
               "area": float(c["area"]), "boxes": c["boxes"], "seconds": c["seconds"],
               "boxes_examined": c["boxes_examined"], "message": c["message"]}
        for n in names:
            lo, hi = c["bbox"][n]
            row.update({n: float(c["point"][n]), f"{n}_exact": str(c["point"][n]),
                        f"{n}_min": _down(lo), f"{n}_max": _up(hi)})
        rows.append(row)
    meta = {META_KEY: json.dumps(cells.summary()).encode()}
    return pa.Table.from_pylist(rows, schema=pa.schema(fields, metadata=meta))


def write_cells(cells, path) -> None:
    """Write the cells to ``path`` (Parquet), whole or not at all."""
    import os
    import uuid
    from pathlib import Path
    pq = require("pyarrow.parquet", "writing the cells", "atlas")
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    pq.write_table(cells_table(cells), tmp)
    os.replace(tmp, path)


def read_cells(path):
    """``(table, summary)``: the cells written by :func:`write_cells` and the summary
    in their metadata."""
    pq = require("pyarrow.parquet", "reading the cells", "atlas")
    t = pq.read_table(path)
    return t, json.loads((t.schema.metadata or {})[META_KEY])


def _short(text: str, n: int = 38) -> str:
    return text if len(text) <= n else text[:n - 3] + "..."


def _events(events) -> str:
    """The events of a curve in a few words (the legend)."""
    words = []
    for e in events:
        if e.startswith("joint edge"):
            w = e.split()[-1].split("=")[0]
            e = f"cusps reach {w} = +-1"
        elif e == "degenerate":
            e = "cusps born or merged"
        if e not in words:
            words.append(e)
    return "; ".join(words)


def plot_cells(cells, out, *, points=(), mark=None, title=None, zoom=None) -> None:
    """Draw the cells: colour by certified count, the critical boxes of each curve.

    The critical boxes are filled in the curve's colour and outlined (the
    outline is the edge of the enclosure: at depth 10 a box is narrower than
    a pixel of the picture).

    Parameters
    ----------
    cells : certify.cells.Cells
    out : str or Path
        The picture (.png, .pdf, .svg).
    points : sequence of ((x, y), label)
        Designs to dot (e.g. the atlas's bisection brackets), one legend entry
        per distinct label.
    mark : (x, y), optional
        A design to star (e.g. the paper's geometry).
    zoom : ((x0, x1), (y0, y1)), optional
        An inset of this part of the plane, drawn the same way.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    rx, ry = cells.ranges
    lab = cells.labels
    n = lab.shape[0]
    counts = {c["id"]: c["count"] for c in cells.cells}
    levels = sorted({v for v in counts.values() if v is not None})
    # one colour per count (as octree.atlas: sorted counts, Okabe-Ito), grey when undecided
    palette = [OKABE_ITO[k % len(OKABE_ITO)] for k in range(len(levels))] + ["#dddddd"]
    index = np.full(lab.shape, np.nan)
    for cid, v in counts.items():
        index[lab == cid] = len(levels) if v is None else levels.index(v)
    extent = (float(rx.lo), float(rx.hi), float(ry.lo), float(ry.hi))
    # the critical boxes of each curve that some critical box keeps
    present = cells.curves_present()
    masks = []
    for k in [k for k, c in enumerate(present) if c > 0]:
        mask = np.zeros(lab.shape, dtype=bool)
        for lv, i, j, alive in cells.partition.critical:
            if k in alive:
                w = 2 ** (cells.partition.depth - lv)
                mask[i * w:(i + 1) * w, j * w:(j + 1) * w] = True
        masks.append((k, mask, CURVE_COLOURS[len(masks) % len(CURVE_COLOURS)]))
    # cell centres of the finest grid, for the outlines
    xc = np.linspace(extent[0], extent[1], n + 1)
    yc = np.linspace(extent[2], extent[3], n + 1)
    xc, yc = 0.5 * (xc[1:] + xc[:-1]), 0.5 * (yc[1:] + yc[:-1])

    def draw(ax, dots):
        ax.imshow(np.ma.masked_invalid(index.T), origin="lower", extent=extent,
                  aspect="auto", cmap=ListedColormap(palette), vmin=-0.5,
                  vmax=len(palette) - 0.5, interpolation="nearest")
        for _, mask, colour in masks:
            ax.imshow(np.ma.masked_where(~mask.T, np.ones(mask.T.shape)), origin="lower",
                      extent=extent, aspect="auto", cmap=ListedColormap([colour]),
                      interpolation="nearest")
            ax.contour(xc, yc, mask.T.astype(float), levels=[0.5], colors=[colour],
                       linewidths=0.9)
        out_h = []
        seen = set()
        for (x, y), label in points:
            h, = ax.plot([float(x)], [float(y)], "o", ms=dots, mfc="white", mec="k",
                         mew=0.8, ls="")
            if label not in seen:
                seen.add(label)
                h.set_label(label)
                out_h.append(h)
        if mark is not None:
            h, = ax.plot([float(mark[0])], [float(mark[1])], marker="*", ms=15, mfc="white",
                         mec="k", ls="", label="paper's geometry")
            out_h.append(h)
        return out_h

    fig, ax = plt.subplots(figsize=(6.4, 7.4))
    handles = [Patch(facecolor=palette[k], label=f"{lev} cusps (certified)")
               for k, lev in enumerate(levels)]
    if any(v is None for v in counts.values()):
        handles.append(Patch(facecolor=palette[-1], label="undecided"))
    for k, _, colour in masks:
        curve = cells.system.curves[k]
        handles.append(Patch(facecolor=colour, label=f"{_short(curve.text)} = 0 (degree "
                             f"{curve.degree}): {_events(curve.events)}"))
    handles += draw(ax, 4.5)
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_xlabel(rx.name)
    ax.set_ylabel(ry.name)
    if zoom is not None:
        (x0, x1), (y0, y1) = ((float(u), float(v)) for u, v in zoom)
        ins = ax.inset_axes([0.56, 0.36, 0.4, 0.3])
        draw(ins, 6)
        ins.set_xlim(x0, x1)
        ins.set_ylim(y0, y1)
        ins.tick_params(labelsize=6)
        ax.indicate_inset_zoom(ins, edgecolor="k")
    fixed = ", ".join(f"{k}={float(v):g}" for k, v in cells.system.mechanism.params
                      if k not in cells.system.names)
    ax.set_title(title or f"{cells.system.mechanism.name}: cells of constant cusp count, "
                 f"slice {cells.system.slice_text}\n{fixed}; {n} x {n} finest boxes",
                 fontsize=9)
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.09),
              fontsize=7.5, frameon=False)
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    plt.close(fig)


def run_cells(mech, slice_text: str, ranges, *, depth: int, output, plot=None,
              budget: float | None = None, max_boxes: int | None = None,
              quiet: bool = False, points=(), mark=None) -> dict:
    """Compute the cells, write them (Parquet) and draw them; the summary.

    The one call of ``udom cells``: :func:`certify.cells.design_cells`, then
    :func:`write_cells` and :func:`plot_cells`. Progress bars on stderr on a
    terminal only, unless ``quiet``.

    Returns
    -------
    dict: :meth:`certify.cells.Cells.summary` with ``file`` and ``plot``.
    """
    require("pyarrow", "udom cells", "atlas")
    t0 = time.perf_counter()
    bars = {}

    def progress(stage, done, total):
        bar = bars.get(stage)
        if stage not in bars:
            bar = bars[stage] = progress_bar(total, quiet, stage,
                                             "level" if stage == "partition" else "cell")
        if bar is not None:
            bar.update(done - bar.n)

    try:
        cells = design_cells(mech, slice_text, ranges, depth, budget=budget,
                             max_boxes=max_boxes, progress=progress)
    finally:
        for bar in bars.values():
            if bar is not None:
                bar.close()
    write_cells(cells, output)
    if plot:
        plot_cells(cells, plot, points=points, mark=mark)
    out = cells.summary()
    out["file"] = str(output)
    out["plot"] = str(plot) if plot else None
    out["seconds"]["with_files"] = time.perf_counter() - t0
    return out

"""Every figure of the paper, recomputed; the notebooks call these.

Each ``fig_*`` function computes what it draws (maps, certificates, exact
polynomials) and returns ``(figure, table)``: a matplotlib figure and rows
``{"quantity", "paper", "ours"}`` that set the paper's figure or claim beside
ours. :func:`write_all` saves every figure as PNG (``udom figures``).

Fills follow one scheme, :data:`octree.plot.SCHEME` (det A > 0 sky blue,
det A < 0 orange in every figure; unreachable and no-solution areas light
grey); curves follow the paper where it names them (serial singularities red,
parallel blue, characteristic surfaces green) in Okabe-Ito shades; axes carry
their units; titles give the slices as they are written (``asin(1/6)``);
legends sit outside the axes.
"""
from __future__ import annotations

import math
import os
import sys

import numpy as np

from certify.adjacency import leaf_graph
from certify.algebra import kernel_polynomials
from certify.cusps import find_cusps
from certify.expressions import parse_value, split_slice
from certify.geometry import Geometry
from certify.labels import fields
from certify.maps import CERTIFIED, CONTRADICTED, STRADDLE, UNDECIDED
from certify.paper import verify_paper

from .domains import analyze_map
from .loop import lift_loop
from .model import ik
from .plot import (CUSP, LINES, SCHEME, aspect_meaning, axis_label, colour, draw_boxes,
                   draw_map, figure, halo, label_meanings, legend_under, line_handle, map_handles,
                   mark_modes, mark_serial_joint, patch, plot_loop, plot_trajectory, save,
                   slice_words)
from .refine import refine
from .regions import label_regions, q_aspects, w_aspects
from .report import region_counts
from .subdivision import build_map
from .trajectory import FIG10_PATH, analyze_trajectory

RED, BLUE, GREEN = LINES["serial"], LINES["parallel"], LINES["characteristic"]
PAPER_SLICE, JOINT_SLICE = "y=0.5", "alpha2=asin(1/6)"


# --- helpers ---------------------------------------------------------------------
def _poly(bank, k, V):
    """Float value of form ``k`` of a bank (its value row) on arrays ``V``."""
    return bank.evaluate(4 * k, V)


def _ws_grid(geom, y, n=700):
    x = np.linspace(-(geom.l3 + geom.b), geom.l3 + geom.b, n)
    p = np.linspace(-math.pi, math.pi, n)
    X, P = np.meshgrid(x, p, indexing="ij")
    return X, P, [X, np.full_like(X, y), np.cos(P), np.sin(P)]


def _jt_grid(geom, alpha2, n=700):
    r = np.linspace(0, geom.rho_max, n)
    a = np.linspace(-math.pi, math.pi, n)
    R, A = np.meshgrid(r, a, indexing="ij")
    return R, A, [R, np.full_like(R, geom.l2 * math.sin(alpha2)), geom.l3 * np.cos(A)]


def _cusp_marks(ax, cusps, workspace=False, geom=None, label="cusp point (certified)",
                ms=14):
    for c in cusps["cusps"]:
        if workspace:
            K, phi = np.mean(c["K"]), np.mean(c["phi"])
            xy = (K - geom.b * math.cos(phi), phi)
        else:
            xy = (np.mean(c["rho1"]), np.mean(c["alpha3"]))
        ax.plot(*xy, ms=ms, zorder=9, ls="none", **CUSP)
    return [line_handle(CUSP["color"], label, ms=ms, ls="none",
                        **{k: v for k, v in CUSP.items() if k != "color"})]


def _contour(ax, X, Y, F, colour_, label, lw=1.6):
    """The zero curve of ``F``, on top of any fill (white halo); its legend handle."""
    cs = ax.contour(X, Y, F, levels=[0.0], colors=[colour_], linewidths=lw, zorder=6)
    cs.set(path_effects=halo(lw))
    return [line_handle(colour_, label, lw=lw)], cs


def _ws_axes(ax, geom):
    ax.set_xlim(-(geom.l3 + geom.b), geom.l3 + geom.b)
    ax.set_ylim(-math.pi, math.pi)
    ax.set_xlabel("x [length]")
    ax.set_ylabel("phi [rad]")


def _jt_axes(ax, geom):
    ax.set_xlim(0, geom.rho_max)
    ax.set_ylim(-math.pi, math.pi)
    ax.set_xlabel("rho1 [length]")
    ax.set_ylabel("alpha3 [rad]")


def _slice_value(text):
    name, expr = split_slice(text)
    return parse_value(expr, angle=name.startswith("alpha"))


def _ws_singular(ax, geom, y, lw=1.6):
    """The workspace slice's parallel (S_P) and serial (x + b cos phi = +-l3) curves."""
    wb, _ = kernel_polynomials(geom)
    X, P, V = _ws_grid(geom, y)
    h, _ = _contour(ax, X, P, _poly(wb, 0, V), BLUE, "parallel: S_P = 0", lw)
    W = X + geom.b * np.cos(P)
    h += _contour(ax, X, P, W - geom.l3, RED, "serial: x + b cos(phi) = +-l3", lw)[0]
    _contour(ax, X, P, W + geom.l3, RED, "_", lw)
    return h


# --- the figures ---------------------------------------------------------------------
def fig_singularities(depth=10, geom=None, ws_slice=PAPER_SLICE, jt_slice=JOINT_SLICE):
    """Figs. 2 and 3: serial (red) and parallel (blue) singularities, cusps marked.

    The serial singularities of the joint slice lie on its edges (alpha3 = +-pi,
    rho1 = 0) as well as across it (alpha3 = 0): they are drawn on top of the
    axes' frame.
    """
    geom = geom or Geometry()
    _, jb = kernel_polynomials(geom)
    y = _slice_value(ws_slice)
    a2 = _slice_value(jt_slice)
    fig, (a1, a2x) = figure(1, 2, figsize=(13, 6.2), dpi=100)
    h1 = _ws_singular(a1, geom, y)
    cusps = find_cusps(jt_slice, geom)
    h1 += _cusp_marks(a1, cusps, workspace=True, geom=geom, label="projection of a cusp")
    _ws_axes(a1, geom)
    legend_under(a1, h1)
    a1.set_title(f"Fig. 2: workspace slice {slice_words(ws_slice)}", fontsize=10)
    R, A, Vj = _jt_grid(geom, a2)
    h2, _ = _contour(a2x, R, A, _poly(jb, 0, Vj), BLUE, "parallel: eq. (11) = 0")
    h2 += mark_serial_joint(a2x)
    h2 += _cusp_marks(a2x, cusps)
    _jt_axes(a2x, geom)
    mark_modes(a2x, a2)
    legend_under(a2x, h2)
    a2x.set_title(f"Fig. 3: joint slice {slice_words(jt_slice)}", fontsize=10)
    table = [{"quantity": f"cusp points in {jt_slice}", "paper": 4,
              "ours": len(cusps["cusps"])},
             {"quantity": "other cusps excluded (certified)", "paper": "-",
              "ours": cusps["excluded_elsewhere"]}]
    return fig, table


def _label_ids(ax, regs, prefix, words=None):
    for r in regs:
        text = f"{prefix}{r.id}" + (f"\n{words(r)}" if words else "")
        ax.annotate(text, r.point, ha="center", va="center", fontsize=8, zorder=9,
                    bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="0.3", lw=0.5,
                              alpha=0.9))


def fig_aspects(depth=10, geom=None):
    """Figs. 4 and 5: the W-aspects of the slice y = 1/2 and the Q-aspects of
    alpha2 = asin(1/6) (det A > 0, one per working mode).

    The paper's Fig. 6 shows the W-aspects in 3D: see :func:`fig_3d`.
    """
    geom = geom or Geometry()
    wm = build_map("workspace", PAPER_SLICE, geom=geom, depth=depth)
    jm = build_map("joint", JOINT_SLICE, geom=geom, depth=depth)
    wcomp, wregs = w_aspects(wm)[:2]
    qcomp, qregs = q_aspects(jm, 1)
    fig, axes = figure(1, 2, figsize=(13, 6.4), dpi=100)
    wsign = {r.id: r.label["sp_sign"] for r in wregs}
    lo, hi = wm.box_bounds()
    draw_boxes(axes[0], lo, hi, [aspect_meaning(wsign[c]) if c >= 0 else "outside"
                                 for c in wcomp])
    h0 = [patch("det A > 0", "W-aspect, det A > 0 (reachable)"),
          patch("det A < 0", "W-aspect, det A < 0 (reachable)"),
          patch("outside", "unreachable, or a leaf on a singularity")]
    h0 += _ws_singular(axes[0], geom, _slice_value(PAPER_SLICE), lw=1.2)
    _label_ids(axes[0], wregs, "W")
    lo, hi = jm.box_bounds()
    draw_boxes(axes[1], lo, hi, ["det A > 0" if c >= 0 else "outside" for c in qcomp])
    h1 = [patch("det A > 0", "Q-aspect: a DKP solution with det A > 0"),
          patch("outside", "no such solution, or a leaf on a singularity")]
    h1 += mark_serial_joint(axes[1])
    _label_ids(axes[1], qregs, "Q",
               lambda r: "mode ({:+d},{:+d})".format(*r.label["mode"]))
    _ws_axes(axes[0], geom)
    _jt_axes(axes[1], geom)
    mark_modes(axes[1], _slice_value(JOINT_SLICE))
    legend_under(axes[0], h0)
    legend_under(axes[1], h1)
    axes[0].set_title(f"Fig. 4: W-aspects of the workspace slice {slice_words(PAPER_SLICE)}",
                      fontsize=10)
    axes[1].set_title(f"Fig. 5: Q-aspects (det A > 0) of the joint slice "
                      f"{slice_words(JOINT_SLICE)}", fontsize=10)
    table = [{"quantity": "W-aspects (y = 1/2)", "paper": 2, "ours": len(wregs)},
             {"quantity": "Q-aspects (alpha2 = asin(1/6), det A > 0)", "paper": 2,
              "ours": len(qregs)}]
    return fig, table


def _curve_image(ax, segs, y, geom, colour_, lw=1.6):
    """Draw the joint images (modes (1, +-1)) of workspace curves ``segs`` as lines."""
    for seg in segs:
        if len(seg) < 2:
            continue
        Xs = np.column_stack([seg[:, 0], np.full(len(seg), y), seg[:, 1]])
        for s3 in (1, -1):
            q, ok = ik(Xs, mode=(1, s3), geom=geom)
            rho, a3 = np.where(ok, q[:, 0], np.nan), np.where(ok, q[:, 2], np.nan)
            # break the line where the image wraps or jumps
            cut = np.flatnonzero(np.abs(np.diff(a3)) > 0.5) + 1
            for rr, aa in zip(np.split(rho, cut), np.split(a3, cut)):
                ax.plot(rr, aa, color=colour_, lw=lw, zorder=6)


def fig_regions(depth=10, geom=None):
    """Figs. 7, 8: characteristic surfaces, regions and numbers of DKP solutions."""
    geom = geom or Geometry()
    wb, jb = kernel_polynomials(geom)
    y = _slice_value(PAPER_SLICE)
    wm = build_map("workspace", PAPER_SLICE, geom=geom, depth=depth)
    fig, (a1, a2) = figure(1, 2, figsize=(14, 6.8), dpi=100)
    regs = label_regions(wm).regions
    hm = draw_map(a1, wm, regs, legend=False)
    X, P, V = _ws_grid(geom, y)
    h1, _ = _contour(a1, X, P, _poly(wb, 0, V), BLUE, "S_P = 0")
    hc, cs = _contour(a1, X, P, _poly(wb, 1, V), GREEN, "S_C = 0")
    legend_under(a1, h1 + hc + hm)
    a1.set_title(f"Fig. 8: regions of the workspace slice {slice_words(PAPER_SLICE)}, "
                 "S_P and S_C", fontsize=10)
    # Fig. 7: the image of S_C in the joint slice, with eq. (11) and S_s
    a2v = _slice_value(JOINT_SLICE)
    R, A, Vj = _jt_grid(geom, a2v)
    h2, _ = _contour(a2, R, A, _poly(jb, 0, Vj), BLUE, "parallel: eq. (11) = 0")
    h2 += mark_serial_joint(a2)
    _curve_image(a2, cs.allsegs[0], y, geom, GREEN)
    h2.append(line_handle(GREEN, "characteristic: image of S_C (modes (1, +-1))", lw=1.6))
    _jt_axes(a2, geom)
    mark_modes(a2, a2v)
    legend_under(a2, h2)
    a2.set_title(f"Fig. 7: joint slice {slice_words(JOINT_SLICE)}: characteristic surfaces",
                 fontsize=10)
    c = region_counts(wm)
    table = [{"quantity": "regions of constant label, phi periodic (reachable)",
              "paper": "-", "ours": c["periodic"]["reachable"]},
             {"quantity": "regions cut at phi = pi (reachable)", "paper": 10,
              "ours": c["cut_at_pi"]["reachable"]},
             {"quantity": "unresolved pieces (joins neither proved nor excluded)",
              "paper": "-", "ours": c["periodic"]["unresolved"]}]
    return fig, table


def closed_regions(an, graph=None, rounds: int = 6) -> np.ndarray:
    """The basic region of each leaf, boundary leaves included (-1 for none).

    A uniqueness domain is a union of closed basic regions (eq. 9 includes
    S_C): the boundary leaves between them belong to it. Each boundary leaf
    takes the region of a labelled neighbour (the largest id, for a fixed
    answer), repeated ``rounds`` times for bands a few leaves wide; the
    unreachable leaves stay out.
    """
    m = an.map
    reg = np.asarray(an.region_of_leaf, dtype=np.int64).copy()
    src, dst = graph if graph is not None else leaf_graph(m)
    s, d = np.concatenate([src, dst]), np.concatenate([dst, src])
    open_ = m.label < 0
    for _ in range(rounds):
        todo = open_ & (reg < 0)
        e = todo[s] & (reg[d] >= 0)
        if not e.any():
            break
        new = np.full(m.n_leaves, -1, dtype=np.int64)
        np.maximum.at(new, s[e], reg[d[e]])
        reg = np.where(todo & (new >= 0), new, reg)
    return reg


def _leaf_outlines(lo, hi, k=3):
    """Boundary points of boxes, ``k`` per edge, counter-clockwise: (N, 4k, 2)."""
    t = np.linspace(0, 1, k, endpoint=False)
    x0, y0, x1, y1 = lo[:, :1], lo[:, 1:], hi[:, :1], hi[:, 1:]
    xs = np.concatenate([x0 + t * (x1 - x0), np.repeat(x1, k, 1), x1 - t * (x1 - x0),
                         np.repeat(x0, k, 1)], axis=1)
    ys = np.concatenate([np.repeat(y0, k, 1), y0 + t * (y1 - y0), np.repeat(y1, k, 1),
                         y1 - t * (y1 - y0)], axis=1)
    return np.stack([xs, ys], axis=-1)


def _image_polygons(m, idx, mode, geom):
    """The joint images (rho1, alpha3) of the leaves ``idx`` of a workspace slice in
    one working mode: each leaf's outline mapped by the IK (a smooth injective map
    on a uniqueness domain)."""
    lo, hi = m.box_bounds()
    out = _leaf_outlines(lo[idx], hi[idx])
    n, k, _ = out.shape
    P = np.tile(m.region.fixed, (n * k, 1))
    P[:, m.region.axis_index] = out.reshape(-1, 2)
    # corners past the serial singularity |x + b cos phi| = l3 are moved onto it
    # (their image is alpha3 = 0 or pi), so that the leaves along it keep their image
    bc = geom.b * np.cos(P[:, 2])
    lim = geom.l3 * (1 - 1e-12)
    P[:, 0] = np.clip(P[:, 0], -lim - bc, lim - bc)
    q, ok = ik(P, mode=mode, geom=geom)
    ok = ok.reshape(n, k).all(axis=1)
    poly = np.stack([q[:, 0], q[:, 2]], axis=-1).reshape(n, k, 2)
    return poly[ok], ok


def fig_uniqueness(depth=10, geom=None, mode=(1, 1)):
    """Fig. 9: the uniqueness domains of one working mode and their joint images.

    Each domain shows its basic regions in the colours of their meaning (sky
    blue / orange for the det A sign, the darker shade where the region has 4
    DKP solutions); the regions it shares with another domain are hatched
    (the paper's red and blue "common regions"). The boundary leaves between
    its basic regions belong to it (:func:`closed_regions`), so S_C leaves no
    crack. Below, the image of each domain in the working mode: every leaf's
    outline mapped by the IK and filled.
    """
    geom = geom or Geometry()
    an = analyze_map(build_map("workspace", PAPER_SLICE, geom=geom, depth=depth))
    m = an.map
    n = len(an.domains)
    fig, axes = figure(2, max(n, 1), figsize=(4.4 * max(n, 1), 9.4), dpi=100, squeeze=False)
    lo, hi = m.box_bounds()
    reg = closed_regions(an)
    by = {r.id: r for r in an.regions}
    count = {}
    for d in an.domains:
        for b in d["basic_regions"]:
            count[b] = count.get(b, 0) + 1
    shared = {b for b, c in count.items() if c > 1}
    yv = m.region.slice_value
    jslice = f"alpha2 = asin({slice_words(PAPER_SLICE).split('= ')[1]}/{geom.l2:g})"
    a2 = math.asin(yv / geom.l2) if mode[0] > 0 else math.pi - math.asin(yv / geom.l2)
    _, jb = kernel_polynomials(geom)
    R, A, Vj = _jt_grid(geom, a2, n=500)
    F11 = _poly(jb, 0, Vj)
    cusps = find_cusps(f"alpha2={a2!r}", geom)
    for k, d in enumerate(an.domains):
        ax, axj = axes[0, k], axes[1, k]
        inside = np.isin(reg, d["basic_regions"])
        draw_boxes(ax, lo[~inside], hi[~inside], ["outside"] * int((~inside).sum()))
        for b in d["basic_regions"]:
            r = by[b]
            sel = reg == b
            key = aspect_meaning(r.aspect, r.dkp)
            hatch = "//" if b in shared else None
            draw_boxes(ax, lo[sel], hi[sel], [key] * int(sel.sum()), hatch=hatch)
            poly, _ = _image_polygons(m, np.flatnonzero(sel), mode, geom)
            from matplotlib.collections import PolyCollection
            kw = dict(facecolors=colour(key), edgecolors=colour(key), linewidths=0.3,
                      zorder=2)
            if hatch:
                try:
                    pc = PolyCollection(list(poly), hatch=hatch, hatchcolor="white", **kw)
                except (TypeError, AttributeError):
                    pc = PolyCollection(list(poly), hatch=hatch, **kw)
            else:
                pc = PolyCollection(list(poly), **kw)
            pc.set_gid(key)
            axj.add_collection(pc)
            ax.annotate(f"B{b}" + (" (shared)" if b in shared else ""), r.point, fontsize=8,
                        ha="center", va="center", zorder=9,
                        bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="0.3", lw=0.5))
        _ws_axes(ax, geom)
        sign = "det A > 0" if d["aspect"] > 0 else "det A < 0"
        ax.set_title(f"U{d['id']}: {sign}, basic regions "
                     + ", ".join(f"B{b}" for b in d["basic_regions"]), fontsize=9)
        axj.contour(R, A, F11, levels=[0.0], colors=[BLUE], linewidths=0.8, zorder=5)
        mark_serial_joint(axj, lw=2, alpha3=(0.0, math.pi) if mode[1] > 0 else
                          (-math.pi, 0.0))
        for c in cusps["cusps"]:
            axj.plot(np.mean(c["rho1"]), np.mean(c["alpha3"]), ms=10, zorder=9, ls="none",
                     **CUSP)
        _jt_axes(axj, geom)
        # the mode's sign of sin(alpha3) keeps its images in one half of the slice
        axj.set_ylim((0, math.pi) if mode[1] > 0 else (-math.pi, 0))
        axj.set_title(f"image of U{d['id']} in mode ({mode[0]:+d},{mode[1]:+d}), "
                      f"{jslice}", fontsize=9)
    handles = [patch("det A > 0", "det A > 0, 2 DKP solutions"),
               patch("det A > 0, more DKP", "det A > 0, 4 DKP solutions"),
               patch("det A < 0", "det A < 0, 2 DKP solutions"),
               patch("det A < 0, more DKP", "det A < 0, 4 DKP solutions"),
               patch("det A > 0", "hatched: shared with another domain (the paper's "
                     "red and blue)", hatch="//"),
               patch("outside", "not in the domain"),
               line_handle(BLUE, "parallel: eq. (11) = 0", lw=1),
               line_handle(RED, "serial: sin(alpha3) = 0, rho1 = 0", lw=2),
               line_handle(CUSP["color"], "cusp (certified)", ms=10, ls="none",
                           **{k: v for k, v in CUSP.items() if k != "color"})]
    fig.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=5,
               fontsize=8, frameon=False)
    fig.suptitle(f"Fig. 9: uniqueness domains of the workspace slice "
                 f"{slice_words(PAPER_SLICE)} (depth {depth}) and their joint images",
                 fontsize=11)
    table = [{"quantity": "uniqueness domains per working mode", "paper": 4, "ours": n}]
    table += [{"quantity": f"U{d['id']} (aspect {d['aspect']:+d})", "paper": "-",
               "ours": f"basic regions {d['basic_regions']}, measure {d['measure']:.4g}"}
              for d in an.domains]
    return fig, table


def fig_trajectory(depth=10, geom=None):
    """Fig. 10: the paper's path in both spaces (:func:`octree.plot.plot_trajectory`)."""
    geom = geom or Geometry()
    an = analyze_map(build_map("workspace", PAPER_SLICE, geom=geom, depth=depth))
    res = analyze_trajectory(FIG10_PATH, PAPER_SLICE, geom, analysis=an)
    fig = plot_trajectory(res, an, None, geom, depth=max(depth - 1, 4))
    best = max(res["swept_angles"], key=lambda s: abs(s["degrees"]))
    table = [{"quantity": "joins two uniqueness domains without a singularity",
              "paper": True, "ours": res["joins_uniqueness_domains"]},
             {"quantity": "S_P crossings (certified)", "paper": 0,
              "ours": len(res["sp_crossings"])},
             {"quantity": "S_C crossings (certified)", "paper": "-",
              "ours": len(res["sc_crossings"])},
             {"quantity": "largest angle swept around a cusp", "paper": "encircles",
              "ours": f"{abs(best['degrees']):.1f} degrees"}]
    return fig, table


def fig_loop(depth=10, geom=None):
    """Past the paper: a certified loop around a cusp that changes assembly mode
    (:func:`octree.plot.plot_loop`: a zoom on the loop, the lift unwrapped)."""
    geom = geom or Geometry()
    out = lift_loop(JOINT_SLICE, geom)
    fig = plot_loop(out, None, geom, depth=max(depth - 1, 4))
    table = [{"quantity": "lift certified", "paper": "-", "ours": out["certified"]},
             {"quantity": "assembly mode changed", "paper": "-",
              "ours": out["assembly_mode_changed"]},
             {"quantity": "sign of det A along the lift", "paper": "-",
              "ours": out.get("det_a_sign")}]
    return fig, table


def fig_certificate(depth=10, geom=None, refine_levels=2):
    """The certificate: certified leaves in their label's colour (faded),
    boundary leaves proved to straddle grey, undecided black, contradicted
    circled (a single one is seen at any size)."""
    geom = geom or Geometry()
    fig, axes = figure(1, 2, figsize=(13, 6.6), dpi=100)
    table = []
    for ax, (space, sl) in zip(axes, (("workspace", PAPER_SLICE), ("joint", JOINT_SLICE))):
        m = build_map(space, sl, geom=geom, depth=depth)
        rm, cert, _ = refine(m, levels=refine_levels)
        lo, hi = rm.box_bounds()
        mean = label_meanings(rm)
        st = np.asarray(cert.status)
        ok = st == CERTIFIED
        draw_boxes(ax, lo[ok], hi[ok], [mean[int(c)][0] for c in rm.label[ok]], alpha=0.45)
        for s, key in ((STRADDLE, "straddle"), (UNDECIDED, "undecided"),
                       (CONTRADICTED, "contradicted")):
            sel = st == s
            draw_boxes(ax, lo[sel], hi[sel], [key] * int(sel.sum()), zorder=3)
        bad = np.flatnonzero(st == CONTRADICTED)
        if bad.size:
            c = 0.5 * (lo[bad] + hi[bad])
            ax.plot(c[:, 0], c[:, 1], "o", ms=12, mfc="none", mec="black", mew=1.5, zorder=8)
        handles = [patch(k) for k in ("straddle", "undecided", "contradicted")]
        handles.insert(0, patch("outside", "certified: the label's colour, faded"))
        handles[0].set_facecolor("white")
        (_ws_axes if space == "workspace" else _jt_axes)(ax, geom)
        s = cert.summary(rm)
        ax.set_title(f"{space} {slice_words(sl)}, depth {depth} + {refine_levels} refined: "
                     f"{100 * s['certified_measure_fraction']:.3f} % certified", fontsize=10)
        if space == "joint":
            handles += mark_serial_joint(ax)
            mark_modes(ax, _slice_value(sl))
        legend_under(ax, handles + [h for h in map_handles(rm)
                                    if h.get_label() != SCHEME["boundary"][1]])
        table.append({"quantity": f"{space}: leaves / certified / straddle / undecided / "
                      "contradicted", "paper": "-",
                      "ours": f"{s['leaves']} / {s['certified']} / {s['straddle']} / "
                      f"{s['undecided']} / {s['contradicted']}"})
        table.append({"quantity": f"{space}: certified measure fraction", "paper": "-",
                      "ours": f"{s['certified_measure_fraction']:.6f}"})
    cusps = find_cusps(JOINT_SLICE, geom)
    _cusp_marks(axes[1], cusps)
    for c in cusps["cusps"]:
        table.append({"quantity": "cusp box (rho1, alpha3)", "paper": "-",
                      "ours": f"[{c['rho1'][0]:.13g}, {c['rho1'][1]:.13g}] x "
                      f"[{c['alpha3'][0]:.13g}, {c['alpha3'][1]:.13g}]"})
    return fig, table


def _slices_3d(ax, m, axis, value, title):
    """Draw the leaves of a 3D map that meet the plane ``coordinate[axis] = value``."""
    lo, hi = m.box_bounds()
    keep = (lo[:, axis] <= value) & (value < hi[:, axis])
    other = [d for d in range(3) if d != axis]
    mean = label_meanings(m)
    draw_boxes(ax, lo[keep][:, other], hi[keep][:, other],
               [mean[int(c)][0] for c in m.label[keep]])
    r = m.region
    ax.set_xlim(r.lo[other[0]], r.hi[other[0]])
    ax.set_ylim(r.lo[other[1]], r.hi[other[1]])
    ax.set_xlabel(axis_label(r, other[0]))
    ax.set_ylabel(axis_label(r, other[1]))
    ax.set_title(title, fontsize=9)


def draw_surfaces(ax, surf: dict, styles: dict) -> None:
    """Render marching-cubes surfaces (:func:`octree.export.surfaces`) on 3D axes:
    ``styles[name] = (SCHEME key, alpha)``; each collection's gid is its meaning."""
    from matplotlib.colors import to_rgb
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection
    light = np.array([-0.4, -0.5, 0.77])
    for name, (verts, faces) in surf.items():
        key, alpha = styles[name]
        tri = verts[faces]
        # Lambert shading with a fixed light, so that the shape of a surface reads
        # (the surface has one colour, its meaning; only its brightness varies)
        nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
        shade = 0.55 + 0.45 * np.abs(nrm @ (light / np.linalg.norm(light)))
        rgba = np.column_stack([np.clip(np.outer(shade, to_rgb(colour(key))), 0, 1),
                                np.full(len(tri), alpha)])
        pc = Poly3DCollection(tri, facecolors=rgba, edgecolors="none", linewidths=0)
        pc.set_gid(key)
        ax.add_collection3d(pc)


def _box3d(ax, m):
    r = m.region
    ax.set_xlim(r.lo[0], r.hi[0])
    ax.set_ylim(r.lo[1], r.hi[1])
    ax.set_zlim(r.lo[2], r.hi[2])
    ax.set_xlabel(axis_label(r, 0))
    ax.set_ylabel(axis_label(r, 1))
    ax.set_zlabel(axis_label(r, 2))


def fig_3d(depth=10, geom=None, depth_3d=None, grid=64):
    """The 3D workspace and joint space: slices through the octrees and surfaces.

    The octrees are mapped at ``depth_3d`` (default ``min(depth - 3, 7)``, at
    least 4: an octree has up to 8**depth leaves, a quadtree 4**depth), and
    the titles say so. The 3D views are surfaces, not leaves: each set of
    labels is sampled on a regular ``grid``-per-axis grid from the leaves and
    its boundary traced by marching cubes (:func:`octree.export.surfaces`;
    scikit-image, the optional extra ``viz``). The W-aspects in 3D are the
    paper's Fig. 6.
    """
    from .export import require, surfaces
    require("skimage.measure", "the 3D view of spaces_3d")
    geom = geom or Geometry()
    d3 = depth_3d if depth_3d is not None else max(4, min(7, depth - 3))
    said = f"depth {d3}" if depth_3d is not None else \
        f"depth {d3} = min(--depth - 3, 7)"
    wm = build_map("workspace", None, geom=geom, depth=d3)
    jm = build_map("joint", None, geom=geom, depth=d3)
    an = analyze_map(wm)
    fig = figure(figsize=(22, 10), dpi=90)[0]
    fig.clf()
    for k, yv in enumerate(("-1.5", "0.5", "2")):
        _slices_3d(fig.add_subplot(2, 5, k + 1), wm, 1, float(yv), f"workspace at y = {yv}")
    for k, av in enumerate(("asin(1/6)", "0.8", "2.5")):
        _slices_3d(fig.add_subplot(2, 5, k + 6), jm, 1, parse_value(av, angle=True),
                   f"joint space at alpha2 = {av}")
    wf = lambda c: fields(0, c)                          # noqa: E731
    jf = lambda c: fields(1, c)                          # noqa: E731
    n = min(grid, 1 << d3)
    ws = surfaces(wm, {
        "pos": lambda c: wf(c)["reachable"] & (wf(c)["sp_sign"] > 0),
        "neg": lambda c: wf(c)["reachable"] & (wf(c)["sp_sign"] < 0)}, n=n)
    ws4 = surfaces(wm, {
        "pos4": lambda c: wf(c)["reachable"] & (wf(c)["sp_sign"] > 0) & (wf(c)["dkp"] > 2),
        "neg4": lambda c: wf(c)["reachable"] & (wf(c)["sp_sign"] < 0) & (wf(c)["dkp"] > 2)},
        n=n, smooth=0.6)
    js = surfaces(jm, {"2": lambda c: jf(c)["dkp"] == 2, "4": lambda c: jf(c)["dkp"] == 4},
                  n=n, smooth=0.6)
    ax = fig.add_subplot(2, 5, 4, projection="3d")
    draw_surfaces(ax, {k: v for k, v in ws.items() if k == "pos"}, {"pos": ("det A > 0", 1.0)})
    _box3d(ax, wm)
    ax.set_title("cf. Fig. 6: the W-aspect det A > 0", fontsize=9)
    ax = fig.add_subplot(2, 5, 5, projection="3d")
    draw_surfaces(ax, {k: v for k, v in ws.items() if k == "neg"}, {"neg": ("det A < 0", 1.0)})
    _box3d(ax, wm)
    ax.set_title("cf. Fig. 6: the W-aspect det A < 0", fontsize=9)
    ax = fig.add_subplot(2, 5, 9, projection="3d")
    draw_surfaces(ax, ws4, {"pos4": ("det A > 0, more DKP", 1.0),
                            "neg4": ("det A < 0, more DKP", 1.0)})
    _box3d(ax, wm)
    ax.set_title("workspace: the basic regions with 4 DKP solutions", fontsize=9)
    ax = fig.add_subplot(2, 5, 10, projection="3d")
    draw_surfaces(ax, js, {"2": ("2 DKP", 0.45), "4": ("4 DKP", 1.0)})
    _box3d(ax, jm)
    ax.set_title("joint points with " + " and ".join(
        {"2": "2 DKP solutions (translucent)", "4": "4 DKP solutions"}[k] for k in js)
        + ("" if "4" in js else "\n(no sample with 4 at this depth)"), fontsize=9)
    keys = ["det A > 0", "det A < 0", "det A > 0, more DKP", "det A < 0, more DKP",
            "unreachable", "boundary", "no DKP", "2 DKP", "4 DKP"]
    words = {"det A > 0, more DKP": "det A > 0, 4 DKP solutions",
             "det A < 0, more DKP": "det A < 0, 4 DKP solutions"}
    fig.legend(handles=[patch(k, words.get(k)) for k in keys], loc="upper center",
               bbox_to_anchor=(0.5, 0.0), ncol=5, fontsize=9, frameon=False)
    fig.suptitle(f"3D workspace (top) and joint space (bottom), octrees of {said} "
                 f"({wm.n_leaves} and {jm.n_leaves} leaves); surfaces by marching cubes "
                 f"on a {n}^3 grid", fontsize=11)
    table = [{"quantity": "W-aspects in 3D", "paper": 2, "ours": an.w_aspects},
             {"quantity": "basic regions in 3D", "paper": "-", "ours": len(an.regions)},
             {"quantity": "uniqueness domains in 3D per working mode", "paper": 4,
              "ours": len(an.domains)},
             {"quantity": "octree depth", "paper": "-", "ours": d3},
             {"quantity": "leaves (workspace / joint)", "paper": "-",
              "ours": f"{wm.n_leaves} / {jm.n_leaves}"}]
    return fig, table


OTHER_GEOMETRY = "l2=2.5,l3=3,a=0.5,b=1.5"


def fig_other_geometry(depth=10, geom=None):
    """A geometry other than the paper's, re-derived and mapped end to end."""
    geom = geom or Geometry.parse(OTHER_GEOMETRY)
    checks = verify_paper(geom)
    y = 0.5
    a2 = f"alpha2=asin(0.5/{geom.l2:g})"
    wm = build_map("workspace", f"y={y}", geom=geom, depth=depth)
    jm = build_map("joint", a2, geom=geom, depth=depth)
    an = analyze_map(wm)
    cusps = find_cusps(a2, geom)
    fig, (a1, a2x) = figure(1, 2, figsize=(14, 7), dpi=100)
    h1 = draw_map(a1, wm, label_regions(wm).regions, legend=False)
    h1 = _cusp_marks(a1, cusps, workspace=True, geom=geom, label="projection of a cusp") + h1
    legend_under(a1, h1)
    a1.set_title(f"workspace y = {y}, geometry {OTHER_GEOMETRY}", fontsize=10)
    h2 = draw_map(a2x, jm, legend=False)
    h2 = _cusp_marks(a2x, cusps) + mark_serial_joint(a2x) + h2
    legend_under(a2x, h2)
    a2x.set_title(f"joint slice {slice_words(a2)}", fontsize=10)
    table = [{"quantity": c.name, "paper": "-",
              "ours": {True: "PASS", False: "FAIL", None: "n/a"}[c.passed]} for c in checks]
    table += [{"quantity": "W-aspects", "paper": "-", "ours": an.w_aspects},
              {"quantity": "basic regions", "paper": "-", "ours": len(an.regions)},
              {"quantity": "uniqueness domains per mode", "paper": "-",
               "ours": len(an.domains)},
              {"quantity": "cusp points (certified)", "paper": "-",
               "ours": len(cusps["cusps"])}]
    return fig, table


FIGURES = {"singularities": fig_singularities, "aspects": fig_aspects,
           "regions": fig_regions, "uniqueness_domains": fig_uniqueness,
           "trajectory": fig_trajectory, "loop": fig_loop, "certificate": fig_certificate,
           "spaces_3d": fig_3d, "other_geometry": fig_other_geometry}


def table_markdown(table) -> str:
    """A table of (quantity, paper, ours) rows as markdown."""
    lines = ["| quantity | paper | ours |", "|---|---|---|"]
    lines += [f"| {r['quantity']} | {r['paper']} | {r['ours']} |" for r in table]
    return "\n".join(lines)


def write_all(outdir, depth=10, quiet=True, only=None, depth_3d=None) -> dict:
    """Save every figure as ``outdir/NAME.png`` and its table as ``NAME.md``.

    ``depth`` is the depth of the 2D maps; ``spaces_3d`` maps its octrees at
    ``depth_3d`` (default ``min(depth - 3, 7)``, said in its title).
    """
    names = [n for n in FIGURES if only is None or n in only]
    if "spaces_3d" in names:
        # refused before any figure is computed, not after the others
        from .export import require
        require("skimage.measure", "the figure spaces_3d")
    os.makedirs(outdir, exist_ok=True)
    done = {}
    bar = None
    if not quiet:
        if sys.stderr.isatty():
            from tqdm import tqdm
            bar = tqdm(names, desc="figures", file=sys.stderr, leave=False)
    for name in (bar or names):
        kw = {"depth_3d": depth_3d} if name == "spaces_3d" and depth_3d is not None else {}
        fig, table = FIGURES[name](depth, **kw)
        path = os.path.join(outdir, f"{name}.png")
        save(fig, path)
        with open(os.path.join(outdir, f"{name}.md"), "w") as fh:
            fh.write(table_markdown(table) + "\n")
        done[name] = path
    return done

"""How tight are the box enclosures? Undecided boxes per level, natural vs ours.

Run: ``python benchmarks/bench_tightness.py [--depth 13]``.

Subdivides the y = 1/2 slice level by level, keeping the boxes whose signs
(reachability, S_P, S_C) are not all proved, and prints their count per
level and the growth factor per halving of the box width, for

* ``natural``: the natural interval extension alone (the gradient rows of the
  bank are replaced by the whole line, so the mean-value form never helps);
* ``ours``: natural intersected with the mean-value form (certify.boxes).

A curve allows a factor 2 per halving; clouds of undecided boxes around the
cusps of S_C = 0 push the natural extension above it.
"""
import argparse
from dataclasses import replace

import numpy as np

from certify.algebra import kernel_polynomials
from certify.geometry import Geometry
from certify.labels import uniform
from certify.maps import leaf_signs
from octree import build_map


def natural_only(bank):
    clo, chi = bank.clo.copy(), bank.chi.copy()
    for f in range(len(bank.offsets) // 4):
        a, b = bank.offsets[4 * f + 1], bank.offsets[4 * f + 4]
        clo[a:b], chi[a:b] = -np.inf, np.inf
    return replace(bank, clo=clo, chi=chi)


def undecided_per_level(depth, bank):
    base = build_map("workspace", "y=0.5", depth=0)
    boxes = np.zeros((1, 2), dtype=np.int64)
    offs = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], dtype=np.int64)
    counts = []
    for level in range(depth + 1):
        signs = leaf_signs(base, np.full(len(boxes), level), boxes, bank=bank)
        open_ = ~uniform(0, signs)
        counts.append(int(open_.sum()))
        boxes = ((2 * boxes[open_])[:, None, :] + offs[None]).reshape(-1, 2)
    return counts


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--depth", type=int, default=13)
    a = p.parse_args()
    bank = kernel_polynomials(Geometry())[0]
    rows = {"natural": undecided_per_level(a.depth, natural_only(bank)),
            "ours": undecided_per_level(a.depth, bank)}
    print("| level | natural | ratio | natural + mean value | ratio |")
    print("|---:|---:|---:|---:|---:|")
    for L in range(a.depth + 1):
        cells = []
        for k in ("natural", "ours"):
            c = rows[k]
            r = c[L] / c[L - 1] if L and c[L - 1] else float("nan")
            cells += [f"{c[L]}", f"{r:.2f}"]
        print(f"| {L} | " + " | ".join(cells) + " |")
    for k, c in rows.items():
        tail = [c[L] / c[L - 1] for L in range(a.depth - 3, a.depth + 1)]
        print(f"{k}: mean growth over the last 4 levels x{np.mean(tail):.3f}")


if __name__ == "__main__":
    main()

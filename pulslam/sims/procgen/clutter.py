"""Family ``clutter``: halls full of cylinders, crates, pillars and furniture (env1-like, bigger).

A hall (a rectangle, an L or a U; ``shape``) is filled with obstacles at ``density`` per m²,
uniformly or, with probability ``gradient``, growing from a quarter of the mean at one end
of the hall to 1.75 times it at the other (like env1). Obstacles keep ``min_gap`` from each
other and from the walls, so the robot can get between any two of them; rectangular halls
may have ``partitions``, walls that stick out of a side wall.
"""

from __future__ import annotations

import math

import numpy as np

from pulslam.sims.procgen import furniture as fur
from pulslam.sims.procgen.layout import Plan, Rect, cells
from pulslam.sims.procgen.params import Params

OBSTACLE_SHARE = 0.08
"""Rough share of the hall floor covered by obstacles (sizing only; the area is checked)."""


def _hall(shape: str, width: int, height: int, off: int, rng: np.random.Generator
          ) -> list[Rect]:
    """Rectangles (cells) whose union is the hall; the L misses its top-right corner, the
    U a notch in the middle of its top side."""
    full = Rect(off, off, off + height, off + width)
    if shape == "rect":
        return [full]
    fx, fy = float(rng.uniform(0.3, 0.5)), float(rng.uniform(0.3, 0.55))
    cut_w, cut_h = max(int(width * fx), 1), max(int(height * fy), 1)
    low = Rect(off, off, off + height - cut_h, off + width)
    if shape == "L":
        return [low, Rect(off, off, off + height, off + width - cut_w)]
    left = (width - cut_w) // 2
    return [low, Rect(off, off, off + height, off + left),
            Rect(off, off + left + cut_w, off + height, off + width)]


def _area_factor(shape: str) -> float:
    return {"rect": 1.0, "L": 1 - 0.4 * 0.425, "U": 1 - 0.4 * 0.425}[shape]


def _obstacle(kind: str, x: float, y: float, res: float, rng: np.random.Generator
              ) -> fur.Piece:
    if kind == "cylinder":
        return fur.cylinder(x, y, float(rng.uniform(0.08, 0.3)))
    if kind == "crate":
        return fur.crate(x, y, float(rng.uniform(0.2, 1.0)), float(rng.uniform(0.2, 0.8)),
                         float(rng.uniform(0.0, math.pi)))
    if kind == "pillar":
        side = float(rng.uniform(0.3, 0.5))
        return fur.solid("pillar", x - side / 2, y - side / 2, side, side)
    w, h = float(rng.uniform(0.8, 1.6)), float(rng.uniform(0.5, 0.9))
    if rng.random() < 0.5:
        w, h = h, w
    if kind == "table":
        return fur.legged("table", x - w / 2, y - h / 2, w, h, res)
    return fur.dining_set(x - w / 2, y - h / 2, w, h, res, rng)


_KINDS = ("cylinder", "crate", "pillar", "table", "dining_set")
_KIND_P = np.array([0.45, 0.3, 0.1, 0.1, 0.05])


def generate_plan(params: Params, rng: np.random.Generator) -> tuple[Plan, str]:
    """A ``clutter`` plan and a one-line description."""
    res = params.res
    t = params.wall_cells
    shape = str(params["shape"][int(rng.integers(len(params["shape"])))])
    target = float(rng.uniform(*params["area"]))
    density = float(rng.uniform(*params["density"]))
    hall_m2 = target * (1 + OBSTACLE_SHARE * min(density / 0.4, 2.0)) / _area_factor(shape)
    aspect = float(rng.uniform(1.0, 3.5))
    wc = cells(math.sqrt(hall_m2 * aspect), res)
    hc = cells(hall_m2 / (wc * res), res)
    off = t + 1
    plan = Plan.empty(hc + 2 * off, wc + 2 * off, res, t)
    rects = _hall(shape, wc, hc, off, rng)
    for r in rects:
        plan.carve(r, "hall")
    gap = float(rng.uniform(*params["min_gap"]))
    areas = [r.metres(res) for r in rects]
    placer = fur.Placer(areas, gap, walls_touchable=False)
    x0, y0, x1, y1 = off * res, off * res, (off + wc) * res, (off + hc) * res
    n_part = 0
    if shape == "rect":
        lo, hi = params["partitions"]
        for _ in range(int(rng.integers(int(lo), int(hi) + 1))):
            thick = t * res
            if rng.random() < 0.5:  # from the south wall, upwards
                length = float(rng.uniform(0.3, 0.6)) * (y1 - y0)
                x = float(rng.uniform(x0 + 1.5, max(x1 - 1.5, x0 + 1.6)))
                piece = fur.solid("partition", x, y0, thick, length)
            else:  # from the west wall, eastwards
                length = float(rng.uniform(0.3, 0.6)) * (x1 - x0)
                y = float(rng.uniform(y0 + 1.5, max(y1 - 1.5, y0 + 1.6)))
                piece = fur.solid("partition", x0, y, length, thick)
            if placer.add(piece, touch=True):
                piece.paint(plan.solid, res)
                n_part += 1
    gradient = rng.random() < params["gradient"]
    along_x = (x1 - x0) >= (y1 - y0)
    floor = sum(r.cells for r in rects) * res * res
    wanted = round(density * floor)
    placed = 0
    tries = 6 * wanted
    # candidates drawn in one go: position, the gradient's acceptance draw, the kind
    cx = rng.uniform(x0, x1, tries)
    cy = rng.uniform(y0, y1, tries)
    keep = rng.random(tries) * 1.75
    kinds = rng.choice(len(_KINDS), size=tries, p=_KIND_P)
    if gradient:
        u = (cx - x0) / (x1 - x0) if along_x else (cy - y0) / (y1 - y0)
        passed = np.flatnonzero(keep <= 0.25 + 1.5 * u)
    else:
        passed = np.arange(tries)
    for k in passed:
        if placed >= wanted:
            break
        piece = _obstacle(_KINDS[int(kinds[k])], float(cx[k]), float(cy[k]), res, rng)
        if placer.add(piece):
            piece.paint(plan.solid, res)
            placed += 1
    # random orientation: the notch of an L/U and the density gradient point anywhere
    if rng.random() < 0.5:
        plan.solid = plan.solid[::-1].copy()
    if rng.random() < 0.5:
        plan.solid = plan.solid[:, ::-1].copy()
    grad = "growing along the hall" if gradient else "uniform"
    return plan, (f"{shape}-shaped hall: {placed} obstacles ({grad} density "
                  f"{density:.2f}/m², gaps ≥ {gap:.2f} m), {n_part} partition(s)")

"""Furniture as the lidar sees it, and placement that never seals a passage.

The lidar sits 0.19 m above the floor, so a table is its legs, a chair four small legs, a
round table its pedestal; cabinets, beds, sofas and crates are solid boxes. Each piece has
an axis-aligned *hull* (its footprint, legs included) used for placement.

Placement rule (why the robot can always get around): every two hulls keep at least
``gap`` metres apart, and a hull either touches a wall or keeps ``gap`` from it, never
spans its room and stays off the keep-out zones in front of doors. With ``gap`` above the
footprint diameter, every channel between obstacles is wide enough to drive through.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pulslam.sims import shapes

Box = tuple[float, float, float, float]
"""An axis-aligned box ``(x0, y0, x1, y1)`` in metres."""

LEG = 0.05
"""Side of a table or chair leg (m); never below one cell, so a leg is always painted."""


@dataclass(frozen=True)
class Piece:
    """One piece of furniture: what is painted, and its placement hull.

    ``boxes`` are ``(cx, cy, w, h, angle)`` rectangles, ``circles`` ``(cx, cy, r)``.
    """

    kind: str
    hull: Box
    boxes: tuple[tuple[float, float, float, float, float], ...] = ()
    circles: tuple[tuple[float, float, float], ...] = ()

    def paint(self, grid: NDArray[np.bool_], res: float) -> None:
        """Paint onto a plan raster whose cell (0, 0) has its lower-left corner at (0, 0)."""
        origin = np.zeros(2)
        for cx, cy, w, h, angle in self.boxes:
            w, h = max(w, res), max(h, res)
            if angle == 0.0:
                paint_upright(grid, res, cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2)
            else:
                shapes.paint_box(grid, origin, res, cx, cy, w, h, angle)
        for cx, cy, r in self.circles:
            shapes.paint_circle(grid, origin, res, cx, cy, max(r, res))


def paint_upright(grid: NDArray[np.bool_], res: float, x0: float, y0: float, x1: float,
                  y1: float) -> None:
    """Occupy the cells whose centre lies in the box ``[x0, x1] × [y0, y1]`` (m, plan frame
    with cell (0, 0) at the origin): ``shapes.paint_box`` without the per-cell test."""
    h, w = grid.shape
    c0 = max(math.ceil(x0 / res - 0.5), 0)
    c1 = min(math.floor(x1 / res - 0.5) + 1, w)
    r0 = max(math.ceil(y0 / res - 0.5), 0)
    r1 = min(math.floor(y1 / res - 0.5) + 1, h)
    if c0 < c1 and r0 < r1:
        grid[r0:r1, c0:c1] = True


def _hull(x0: float, y0: float, x1: float, y1: float) -> Box:
    return (min(x0, x1), min(y0, y1), max(x0, x1), max(y0, y1))


def solid(kind: str, x0: float, y0: float, w: float, h: float) -> Piece:
    """A solid axis-aligned box with lower-left corner ``(x0, y0)`` (cabinet, bed, sofa…)."""
    return Piece(kind, _hull(x0, y0, x0 + w, y0 + h), boxes=((x0 + w / 2, y0 + h / 2, w, h,
                                                              0.0),))


def legged(kind: str, x0: float, y0: float, w: float, h: float, res: float) -> Piece:
    """A table, desk or bench with lower-left corner ``(x0, y0)``: four legs at the corners."""
    leg = max(LEG, res)
    xs = (x0 + leg / 2, x0 + w - leg / 2)
    ys = (y0 + leg / 2, y0 + h - leg / 2)
    legs = tuple((x, y, leg, leg, 0.0) for x in xs for y in ys)
    return Piece(kind, _hull(x0, y0, x0 + w, y0 + h), boxes=legs)


def dining_set(x0: float, y0: float, w: float, h: float, res: float,
               rng: np.random.Generator) -> Piece:
    """A legged table with chairs (four legs each, 0.4 m) along its long sides."""
    table = legged("table", x0, y0, w, h, res)
    chair = 0.4
    boxes = list(table.boxes)
    long_x = w >= h
    length = w if long_x else h
    n_side = max(1, int(length // 0.6))
    for side in (0, 1):
        for k in range(n_side):
            if rng.random() < 0.25:
                continue  # a chair pushed away
            t = (k + 0.5) / n_side * length
            if long_x:
                cx, cy = x0 + t, (y0 - 0.1 - chair / 2) if side == 0 else (y0 + h + 0.1 + chair / 2)
            else:
                cx, cy = (x0 - 0.1 - chair / 2) if side == 0 else (x0 + w + 0.1 + chair / 2), y0 + t
            boxes.extend(legged("chair", cx - chair / 2, cy - chair / 2, chair, chair,
                                res).boxes)
    pad = 0.1 + chair
    hull = (_hull(x0, y0 - pad, x0 + w, y0 + h + pad) if long_x
            else _hull(x0 - pad, y0, x0 + w + pad, y0 + h))
    return Piece("dining_set", hull, boxes=tuple(boxes))


def round_table(cx: float, cy: float, radius: float) -> Piece:
    """A round table on one pedestal: the lidar sees only the pedestal."""
    return Piece("round_table", _hull(cx - radius, cy - radius, cx + radius, cy + radius),
                 circles=((cx, cy, 0.06),))


def cylinder(cx: float, cy: float, r: float) -> Piece:
    """A pillar, bin or plant pot."""
    return Piece("cylinder", _hull(cx - r, cy - r, cx + r, cy + r), circles=((cx, cy, r),))


def crate(cx: float, cy: float, w: float, h: float, angle: float) -> Piece:
    """A box at any angle; its hull bounds the rotated rectangle."""
    c, s = abs(math.cos(angle)), abs(math.sin(angle))
    hw, hh = (w * c + h * s) / 2, (w * s + h * c) / 2
    return Piece("crate", _hull(cx - hw, cy - hh, cx + hw, cy + hh),
                 boxes=((cx, cy, w, h, angle),))


def box_gap(a: Box, b: Box) -> float:
    """Euclidean distance between two axis-aligned boxes (0 if they touch or overlap)."""
    dx = max(b[0] - a[2], a[0] - b[2], 0.0)
    dy = max(b[1] - a[3], a[1] - b[3], 0.0)
    return math.hypot(dx, dy)


class Placer:
    """Accepts pieces inside a set of areas without closing any passage (see module doc).

    Args:
        areas: boxes the hulls must lie in (a room; the rectangles of a hall).
        gap: least distance between hulls, and between a hull and a wall it does not touch.
        keep_out: boxes no hull may enter (door approaches, the start region).
        walls_touchable: whether hulls may touch the walls of their area.
    """

    def __init__(self, areas: list[Box], gap: float, keep_out: list[Box] | None = None,
                 walls_touchable: bool = True) -> None:
        self.areas = areas
        self.gap = gap
        self.keep_out = list(keep_out or [])
        self.walls_touchable = walls_touchable
        self.placed: list[Piece] = []
        self._hulls = np.empty((16, 4))  # hulls of the placed pieces, grown as needed

    def _fits_area(self, h: Box, touch: bool) -> bool:
        eps = 1e-9
        for x0, y0, x1, y1 in self.areas:
            if h[0] < x0 - eps or h[1] < y0 - eps or h[2] > x1 + eps or h[3] > y1 + eps:
                continue
            margins = (h[0] - x0, h[1] - y0, x1 - h[2], y1 - h[3])
            ok = all(m >= self.gap or (touch and m <= eps) for m in margins)
            # never touch two opposite walls (that would split the room)
            spans = (margins[0] <= eps and margins[2] < self.gap) or (
                margins[2] <= eps and margins[0] < self.gap) or (
                margins[1] <= eps and margins[3] < self.gap) or (
                margins[3] <= eps and margins[1] < self.gap)
            if ok and not spans:
                return True
        return False

    def fits(self, piece: Piece, touch: bool | None = None) -> bool:
        """Whether ``piece`` keeps every rule against the pieces placed so far (``touch``:
        whether it may touch a wall; default: the placer's ``walls_touchable``)."""
        h = piece.hull
        if not self._fits_area(h, self.walls_touchable if touch is None else touch):
            return False
        if any(box_gap(h, k) <= 1e-9 or _overlap(h, k) for k in self.keep_out):
            return False
        n = len(self.placed)
        if n == 0:
            return True
        hulls = self._hulls[:n]
        dx = np.maximum(np.maximum(hulls[:, 0] - h[2], h[0] - hulls[:, 2]), 0.0)
        dy = np.maximum(np.maximum(hulls[:, 1] - h[3], h[1] - hulls[:, 3]), 0.0)
        return bool(np.all(dx * dx + dy * dy >= self.gap * self.gap))

    def add(self, piece: Piece, touch: bool | None = None) -> bool:
        """Place ``piece`` if it fits; returns whether it was placed."""
        if not self.fits(piece, touch):
            return False
        n = len(self.placed)
        if n == len(self._hulls):
            self._hulls = np.concatenate([self._hulls, np.empty_like(self._hulls)])
        self._hulls[n] = piece.hull
        self.placed.append(piece)
        return True


def _overlap(a: Box, b: Box) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def against_wall(area: Box, depth: float, length: float, rng: np.random.Generator
                 ) -> tuple[float, float, float, float] | None:
    """A random box ``(x0, y0, w, h)`` touching one wall of ``area``, ``depth`` deep and
    ``length`` long along the wall; ``None`` if the area is too small."""
    x0, y0, x1, y1 = area
    side = int(rng.integers(4))
    along = (x1 - x0) if side in (0, 2) else (y1 - y0)
    if length >= along or depth >= ((y1 - y0) if side in (0, 2) else (x1 - x0)):
        return None
    t = float(rng.uniform(0.0, along - length))
    if side == 0:  # south wall
        return (x0 + t, y0, length, depth)
    if side == 2:  # north wall
        return (x0 + t, y1 - depth, length, depth)
    if side == 1:  # east wall
        return (x1 - depth, y0 + t, depth, length)
    return (x0, y0 + t, depth, length)  # west wall


def door_zones(doors_m: list[tuple[Box, int]], depth: float) -> list[Box]:
    """Keep-out boxes in front of and behind each door: ``(door box, passage axis)``."""
    zones = []
    for (x0, y0, x1, y1), axis in doors_m:
        if axis == 1:  # passage along x
            zones.append((x0 - depth, y0 - 0.1, x1 + depth, y1 + 0.1))
        else:
            zones.append((x0 - 0.1, y0 - depth, x1 + 0.1, y1 + depth))
    return zones

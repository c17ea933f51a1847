"""Floor-plan primitives in cells: rectangles, the plan raster, splits, shared walls, doors.

A plan starts as solid rock; rooms and corridors are *carved* out of it as free rectangles,
so whatever lies between two carved rectangles is wall. Rectangles are half-open cell
ranges ``rows [r0, r1) × cols [c0, c1)``; cell ``(r, c)`` spans ``x ∈ [c·res, (c+1)·res)``,
``y ∈ [r·res, (r+1)·res)`` in the plan frame (the world frame up to a shift, see
``build.finish``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class Rect:
    """A half-open cell rectangle ``rows [r0, r1) × cols [c0, c1)``."""

    r0: int
    c0: int
    r1: int
    c1: int

    @property
    def h(self) -> int:
        return self.r1 - self.r0

    @property
    def w(self) -> int:
        return self.c1 - self.c0

    @property
    def cells(self) -> int:
        return max(self.h, 0) * max(self.w, 0)

    def metres(self, res: float) -> tuple[float, float, float, float]:
        """``(x0, y0, x1, y1)`` of the rectangle's outer cell boundaries, m."""
        return (self.c0 * res, self.r0 * res, self.c1 * res, self.r1 * res)

    def split(self, axis: int, at: int, wall: int) -> tuple[Rect, Rect]:
        """Two rectangles either side of a wall ``wall`` cells thick starting at row/col ``at``
        (``axis`` 0 cuts across rows, 1 across columns)."""
        if axis == 0:
            return (Rect(self.r0, self.c0, at, self.c1), Rect(at + wall, self.c0, self.r1, self.c1))
        return (Rect(self.r0, self.c0, self.r1, at), Rect(self.r0, at + wall, self.r1, self.c1))


@dataclass(frozen=True)
class Door:
    """An opening carved through a wall.

    Attributes:
        rect: the carved cells.
        axis: direction of passage through it: 0 along rows (y), 1 along columns (x).
        a, b: indices of the two spaces it joins (``-1`` when not part of a room graph).
    """

    rect: Rect
    axis: int
    a: int = -1
    b: int = -1


@dataclass(frozen=True)
class SharedWall:
    """The wall between two carved rectangles ``a`` and ``b``.

    ``axis`` is the direction through the wall (0: ``a`` below ``b``, 1: ``a`` left of
    ``b``); the wall spans ``[lo, hi)`` in that direction and ``[start, stop)`` across it.
    """

    a: int
    b: int
    axis: int
    lo: int
    hi: int
    start: int
    stop: int

    @property
    def length(self) -> int:
        return self.stop - self.start


@dataclass
class Plan:
    """A floor plan under construction: a solid raster with carved spaces and doors.

    Attributes:
        solid: ``(H, W) bool`` blocked cells (starts all ``True``).
        res: metres per cell.
        wall: wall thickness in cells.
        spaces: carved rooms and corridors, in the order they were added.
        kinds: ``"room"``/``"corridor"``/``"hall"`` per space.
        doors: every door carved so far.
        sealed: indices of the spaces left without a door (``sealed_rooms``).
    """

    solid: NDArray[np.bool_]
    res: float
    wall: int
    spaces: list[Rect] = field(default_factory=list)
    kinds: list[str] = field(default_factory=list)
    doors: list[Door] = field(default_factory=list)
    sealed: list[int] = field(default_factory=list)

    def sealed_mask(self) -> NDArray[np.bool_]:
        """``(H, W) bool``: the cells of the sealed spaces."""
        mask = np.zeros_like(self.solid)
        for i in self.sealed:
            r = self.spaces[i]
            mask[max(r.r0, 0):max(r.r1, 0), max(r.c0, 0):max(r.c1, 0)] = True
        return mask

    @classmethod
    def empty(cls, height_cells: int, width_cells: int, res: float, wall: int) -> Plan:
        """A plan of solid rock, large enough for an interior plus outer walls."""
        return cls(np.ones((height_cells, width_cells), dtype=bool), res, wall)

    def carve(self, rect: Rect, kind: str | None = None) -> None:
        """Make ``rect`` free; with a ``kind`` it is also recorded as a space."""
        self.solid[max(rect.r0, 0):max(rect.r1, 0), max(rect.c0, 0):max(rect.c1, 0)] = False
        if kind is not None:
            self.spaces.append(rect)
            self.kinds.append(kind)

    def fill(self, rect: Rect) -> None:
        """Make ``rect`` solid again."""
        self.solid[max(rect.r0, 0):max(rect.r1, 0), max(rect.c0, 0):max(rect.c1, 0)] = True

    def add_door(self, door: Door) -> None:
        self.carve(door.rect)
        self.doors.append(door)


def cells(metres: float, res: float) -> int:
    """Whole cells covering ``metres`` (rounded up past a 1 % tolerance)."""
    return max(1, math.ceil(metres / res - 0.01))


def split_rect(rect: Rect, axis: int, min_side: int, wall: int,
               rng: np.random.Generator) -> tuple[Rect, Rect] | None:
    """Cut ``rect`` by a wall across ``axis`` at a uniform position keeping both parts at
    least ``min_side`` cells; ``None`` if it is too small to cut."""
    length = rect.h if axis == 0 else rect.w
    lo = min_side
    hi = length - min_side - wall
    if hi < lo:
        return None
    at = int(rng.integers(lo, hi + 1)) + (rect.r0 if axis == 0 else rect.c0)
    return rect.split(axis, at, wall)


def subdivide(blocks: list[Rect], count: int, min_side: int, wall: int,
              rng: np.random.Generator) -> list[Rect]:
    """Binary space partition: cut the largest splittable piece along its longer side until
    there are ``count`` pieces (or none can be cut)."""
    pieces = list(blocks)
    while len(pieces) < count:
        order = sorted(range(len(pieces)), key=lambda i: (-pieces[i].cells, i))
        for i in order:
            piece = pieces[i]
            # cut across the longer side; near-square pieces pick either at random
            ratio = piece.w / max(piece.h, 1)
            axis = 1 if ratio > 1.25 else 0 if ratio < 0.8 else int(rng.integers(2))
            cut = split_rect(piece, axis, min_side, wall, rng)
            if cut is None:
                cut = split_rect(piece, 1 - axis, min_side, wall, rng)
            if cut is not None:
                pieces[i:i + 1] = list(cut)
                break
        else:
            break
    return pieces


def strips(length: int, n: int, width: int, min_band: int, wall: int,
           rng: np.random.Generator) -> tuple[list[tuple[int, int]], list[tuple[int, int]]]:
    """Place ``n`` corridor strips of ``width`` cells across an interior of ``length`` cells.

    Returns ``(corridors, bands)``: half-open intervals of the corridors and of the bands
    of rooms between them (walls of ``wall`` cells separate each band from a corridor).
    Bands are at least ``min_band`` cells; the two outer bands may be empty (a corridor
    along the outer wall). Fewer corridors are placed when they do not fit.
    """
    for k in range(n, 0, -1):
        inner = k - 1  # bands strictly between corridors
        fixed = k * width + inner * (min_band + 2 * wall)
        slack = length - fixed
        outer_need = min_band + wall
        if slack < 0:
            continue
        # outer bands: empty, or ≥ min_band (+ a wall); pick which ones exist
        options = [(a, b) for a in (0, 1) for b in (0, 1) if (a + b) * outer_need <= slack]
        weights = np.array([1.0 + 3.0 * (a + b) for a, b in options])
        a, b = options[int(rng.choice(len(options), p=weights / weights.sum()))]
        spare = slack - (a + b) * outer_need
        # share the spare cells between the existing bands at random
        parts = inner + a + b
        share = (rng.dirichlet(np.ones(parts)) * spare).astype(int) if parts else np.zeros(0,
                                                                                     int)
        corridors, bands = [], []
        pos = 0
        j = 0
        if a:
            size = min_band + int(share[j])
            j += 1
            bands.append((0, size))
            pos = size + wall
        for i in range(k):
            corridors.append((pos, pos + width))
            pos += width
            if i < k - 1:
                size = min_band + int(share[j])
                j += 1
                bands.append((pos + wall, pos + wall + size))
                pos += 2 * wall + size
        if b:
            bands.append((pos + wall, length))
        elif corridors:  # no outer band: the last corridor takes the leftover cells
            last = corridors[-1]
            corridors[-1] = (last[0], length) if length - last[1] < min_band else last
        return corridors, bands
    return [], [(0, length)]


def shared_walls(spaces: list[Rect], wall: int, min_length: int) -> list[SharedWall]:
    """Every pair of spaces separated by exactly one wall and overlapping across it by at
    least ``min_length`` cells, in a fixed order."""
    found = []
    n = len(spaces)
    for i in range(n):
        a = spaces[i]
        for j in range(i + 1, n):
            b = spaces[j]
            for first, second, ii, jj in ((a, b, i, j), (b, a, j, i)):
                if first.c1 + wall == second.c0:
                    start, stop = max(first.r0, second.r0), min(first.r1, second.r1)
                    if stop - start >= min_length:
                        found.append(SharedWall(ii, jj, 1, first.c1, second.c0, start, stop))
                if first.r1 + wall == second.r0:
                    start, stop = max(first.c0, second.c0), min(first.c1, second.c1)
                    if stop - start >= min_length:
                        found.append(SharedWall(ii, jj, 0, first.r1, second.r0, start, stop))
    return found


def overlapping(spaces: list[Rect]) -> list[tuple[int, int]]:
    """Pairs of spaces whose carved cells overlap (crossing corridors): already joined."""
    pairs = []
    for i, a in enumerate(spaces):
        for j in range(i + 1, len(spaces)):
            b = spaces[j]
            if a.r0 < b.r1 and b.r0 < a.r1 and a.c0 < b.c1 and b.c0 < a.c1:
                pairs.append((i, j))
    return pairs


def door_through(w: SharedWall, width: int, margin: int, rng: np.random.Generator) -> Door:
    """A door ``width`` cells wide through shared wall ``w``, at least ``margin`` cells from
    its ends (uniform position)."""
    lo = w.start + margin
    hi = w.stop - margin - width
    at = int(rng.integers(lo, hi + 1)) if hi >= lo else (w.start + w.stop - width) // 2
    if w.axis == 1:
        return Door(Rect(at, w.lo, at + width, w.hi), axis=1, a=w.a, b=w.b)
    return Door(Rect(w.lo, at, w.hi, at + width), axis=0, a=w.a, b=w.b)


class UnionFind:
    """Disjoint sets over ``0 … n−1`` (path halving)."""

    def __init__(self, n: int) -> None:
        self.parent = list(range(n))

    def find(self, i: int) -> int:
        while self.parent[i] != i:
            self.parent[i] = self.parent[self.parent[i]]
            i = self.parent[i]
        return i

    def union(self, i: int, j: int) -> bool:
        """Join the sets of ``i`` and ``j``; ``False`` if they were already one."""
        ri, rj = self.find(i), self.find(j)
        if ri == rj:
            return False
        self.parent[max(ri, rj)] = min(ri, rj)
        return True

    def groups(self) -> int:
        return sum(1 for i in range(len(self.parent)) if self.find(i) == i)

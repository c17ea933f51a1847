"""Rasterise geometric primitives onto an occupancy raster (vectorised numpy).

A cell becomes occupied when its *centre* lies inside the shape, so a rasterised boundary is
within half a cell (perpendicular) of the analytic one. Every function paints into a
``(H, W) bool`` array in place; ``origin`` is the lower-left corner of cell (0, 0) and the row
index grows with y. Parts of a shape outside the raster are clipped.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
from numpy.typing import NDArray

from pulslam.types import FloatArray

_CHUNK_CELLS = 1 << 20
"""Cells handled at once: a shape covering a huge raster is painted in row chunks, so the
temporary coordinate arrays stay around 16 MB."""


def _windows(grid: NDArray[np.bool_], origin: FloatArray, res: float,
             xmin: float, xmax: float, ymin: float, ymax: float
             ) -> Iterator[tuple[slice, slice, FloatArray, FloatArray]]:
    """Cell slices covering a bounding box (in row chunks) with their centre coordinates."""
    h, w = grid.shape
    c0 = max(math.floor((xmin - origin[0]) / res) - 1, 0)
    c1 = min(math.ceil((xmax - origin[0]) / res) + 1, w)
    r0 = max(math.floor((ymin - origin[1]) / res) - 1, 0)
    r1 = min(math.ceil((ymax - origin[1]) / res) + 1, h)
    if c0 >= c1 or r0 >= r1:
        return
    xs = origin[0] + (np.arange(c0, c1) + 0.5) * res
    step = max(1, _CHUNK_CELLS // (c1 - c0))
    for a in range(r0, r1, step):
        b = min(a + step, r1)
        ys = origin[1] + (np.arange(a, b) + 0.5) * res
        gx, gy = np.meshgrid(xs, ys)
        yield slice(a, b), slice(c0, c1), gx, gy


def paint_circle(grid: NDArray[np.bool_], origin: FloatArray, res: float,
                 cx: float, cy: float, radius: float) -> None:
    """Occupy the disc of ``radius`` m centred at ``(cx, cy)``."""
    for rs, cs, gx, gy in _windows(grid, origin, res, cx - radius, cx + radius,
                                   cy - radius, cy + radius):
        grid[rs, cs] |= (gx - cx) ** 2 + (gy - cy) ** 2 <= radius * radius


def paint_box(grid: NDArray[np.bool_], origin: FloatArray, res: float,
              cx: float, cy: float, width: float, height: float, angle: float = 0.0) -> None:
    """Occupy a rectangle ``width × height`` m centred at ``(cx, cy)``, rotated by ``angle``
    rad (counter-clockwise; ``width`` lies along the rotated x axis)."""
    half = 0.5 * math.hypot(width, height)
    c, s = math.cos(angle), math.sin(angle)
    for rs, cs, gx, gy in _windows(grid, origin, res, cx - half, cx + half, cy - half,
                                   cy + half):
        u = c * (gx - cx) + s * (gy - cy)
        v = -s * (gx - cx) + c * (gy - cy)
        grid[rs, cs] |= (np.abs(u) <= 0.5 * width) & (np.abs(v) <= 0.5 * height)


def paint_segment(grid: NDArray[np.bool_], origin: FloatArray, res: float,
                  a: tuple[float, float], b: tuple[float, float], thickness: float) -> None:
    """Occupy a wall from ``a`` to ``b`` of ``thickness`` m, with square caps that extend
    ``thickness/2`` past each end (so the walls of a polyline meet without gaps)."""
    length = math.hypot(b[0] - a[0], b[1] - a[1])
    angle = math.atan2(b[1] - a[1], b[0] - a[0]) if length > 0 else 0.0
    paint_box(grid, origin, res, 0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]),
              length + thickness, thickness, angle)


def paint_polygon(grid: NDArray[np.bool_], origin: FloatArray, res: float,
                  points: FloatArray) -> None:
    """Occupy a simple polygon with vertices ``points (K, 2)`` m (even–odd rule)."""
    pts = np.asarray(points, dtype=np.float64)
    n = len(pts)
    for rs, cs, gx, gy in _windows(grid, origin, res, pts[:, 0].min(), pts[:, 0].max(),
                                   pts[:, 1].min(), pts[:, 1].max()):
        inside = np.zeros(gx.shape, dtype=bool)
        for i in range(n):
            x0, y0 = pts[i]
            x1, y1 = pts[(i + 1) % n]
            if y0 == y1:
                continue
            crosses = (y0 > gy) != (y1 > gy)
            x_at = x0 + (gy - y0) * (x1 - x0) / (y1 - y0)
            inside ^= crosses & (gx < x_at)
        grid[rs, cs] |= inside

"""Pure raycasting and footprint kernels on an occupancy raster (numba).

Grid convention: ``occupancy[row, col]``; cell ``(row, col)`` covers
``x ∈ [ox + col·res, ox + (col+1)·res)``, ``y ∈ [oy + row·res, oy + (row+1)·res)``.
Outside the raster there is nothing to hit (rays) and no room to stand (footprint).

Rays are cast exactly: the returned range is where the ray enters the first occupied cell
(Amanatides–Woo cell walking). To skip open space quickly the walk is accelerated by sphere
tracing on a *clearance* field (see :func:`clearance_field`): from any point of a free cell the
ray may jump ahead by that cell's clearance without crossing an occupied cell, and it walks
cell by cell only near obstacles, so the hit is still the exact cell entry.

Developer note: these kernels are compiled with ``cache=True`` and called from kernels in
other modules (``lidar``, ``robot``, ``kernel``). Numba checks only the defining file when it
reuses a cache, so after editing this file delete ``pulslam/sims/__pycache__/*.nb[ic]``.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

OCCUPIED = np.float32(-1.0)
"""Clearance value marking an occupied cell."""

_SQRT2 = math.sqrt(2.0)


def clearance_field(occupancy: NDArray[np.bool_]) -> NDArray[np.float32]:
    """``(H, W) float32`` clearance in cells: a safe jump length from any point of each cell.

    For a free cell whose centre lies ``D`` cells from the nearest occupied cell centre, every
    point of the cell is at least ``D − √2`` cells from every point of every occupied cell
    (each point is within ``√2/2`` of its cell centre). The field stores that bound (never
    below 0, minus a small margin against float32 rounding) for free cells and
    :data:`OCCUPIED` (−1) for occupied cells.
    """
    occ = np.asarray(occupancy, dtype=bool)
    if not occ.any():
        big = float(occ.shape[0] + occ.shape[1])
        return np.full(occ.shape, big, dtype=np.float32)
    dist = ndimage.distance_transform_edt(~occ)
    safe = np.maximum(dist - _SQRT2 - 1e-3, 0.0).astype(np.float32)
    safe[occ] = OCCUPIED
    return safe


# Flags that keep inf/nan semantics (no 'nnan'/'ninf'): the kernels compare against inf.
_FAST = {"contract", "arcp", "nsz"}


@numba.njit(cache=True, inline="always", fastmath=_FAST)
def _advance(safe: NDArray[np.float32], h: int, w: int, gx: float, gy: float, dx: float,
             dy: float, t: float, col: int, row: int, max_cells: float
             ) -> tuple[float, int, int, int]:
    """One step of a ray walk: ``(t, col, row, status)``; status 0 go on, 1 hit, 2 miss.

    In open space (clearance ≥ 1 cell) the ray jumps by the clearance and lands in the cell
    under its new point; near obstacles it walks to the neighbouring cell it enters next
    (Amanatides–Woo), so a hit is always reported at the exact entry of the first occupied
    cell.
    """
    if col < 0 or row < 0 or col >= w or row >= h or t > max_cells:
        return t, col, row, 2
    s = safe[row, col]
    if s < 0.0:
        return t, col, row, 1
    if s >= 1.0:
        t += s
        return t, math.floor(gx + t * dx), math.floor(gy + t * dy), 0
    tx = (col + (1.0 if dx > 0.0 else 0.0) - gx) / dx if dx != 0.0 else math.inf
    ty = (row + (1.0 if dy > 0.0 else 0.0) - gy) / dy if dy != 0.0 else math.inf
    # t never decreases: a ray grazing a cell boundary (|dx| ~ 1e-16) can land, after a jump,
    # in a cell whose exit lies "behind" it; stepping back would re-walk the ray forever
    if tx < ty:
        return max(t, tx), col + (1 if dx > 0.0 else -1), row, 0
    return max(t, ty), col, row + (1 if dy > 0.0 else -1), 0


@numba.njit(cache=True, fastmath=_FAST)
def cast_ray(
    safe: NDArray[np.float32],
    gx: float,
    gy: float,
    dx: float,
    dy: float,
    max_cells: float,
) -> float:
    """Distance in cells from grid point ``(gx, gy)`` along unit ``(dx, dy)`` to the first
    occupied cell; ``inf`` if none within ``max_cells`` or the ray leaves the raster.

    ``gx, gy`` are grid coordinates in cells (``(x − ox)/res``). A ray starting inside an
    occupied cell returns 0.
    """
    h, w = safe.shape
    t, status = _walk(safe, h, w, gx, gy, dx, dy, max_cells)
    return t if status == 1 else math.inf


@numba.njit(cache=True, inline="always", fastmath=_FAST)
def _walk(safe: NDArray[np.float32], h: int, w: int, gx: float, gy: float, dx: float,
          dy: float, max_cells: float) -> tuple[float, int]:
    """One whole ray walk from ``(gx, gy)``: ``(t, status)`` of its last :func:`_advance`."""
    t = 0.0
    col = math.floor(gx)
    row = math.floor(gy)
    status = 0
    budget = _step_budget(h, w, max_cells)
    while status == 0 and budget > 0:
        t, col, row, status = _advance(safe, h, w, gx, gy, dx, dy, t, col, row, max_cells)
        budget -= 1
    return t, status


@numba.njit(cache=True, inline="always")
def _step_budget(h: int, w: int, max_cells: float) -> int:
    """A bound on the steps of one ray walk (every step advances t by ≥ 1 cell or moves to a
    neighbouring cell); exceeding it means a bug, and the beam is reported as no return."""
    return 4 * (h + w) + 2 * int(min(max_cells, 4.0 * (h + w))) + 16


@numba.njit(cache=True, inline="always")
def _finish(t: float, status: int, resolution: float, range_max: float) -> float:
    r = t * resolution
    return r if status == 1 and r <= range_max else math.inf


@numba.njit(cache=True, fastmath=_FAST)
def cast_rays(
    safe: NDArray[np.float32],
    origin_x: float,
    origin_y: float,
    resolution: float,
    x: float,
    y: float,
    theta: float,
    cos_beam: NDArray[np.float64],
    sin_beam: NDArray[np.float64],
    range_max: float,
    out: NDArray[np.float64],
) -> None:
    """Exact ranges (metres) of beams from pose ``(x, y, theta)`` into ``out`` (N,).

    ``cos_beam``/``sin_beam``: ``(N,)`` cosine and sine of each beam's angle in the robot
    frame. A beam with no occupied cell within ``range_max`` metres gets ``inf``.

    Beams are walked four at a time in lock-step: each walk is a chain of dependent memory
    loads, and interleaving four independent chains lets the CPU overlap them (about 2×
    faster than one beam after another).
    """
    h, w = safe.shape
    inv_res = 1.0 / resolution
    gx = (x - origin_x) * inv_res
    gy = (y - origin_y) * inv_res
    ct = math.cos(theta)
    st = math.sin(theta)
    mc = range_max * inv_res
    c0 = math.floor(gx)
    r0 = math.floor(gy)
    n = cos_beam.shape[0]
    for i in range(0, n - 3, 4):
        ax = ct * cos_beam[i] - st * sin_beam[i]
        ay = st * cos_beam[i] + ct * sin_beam[i]
        bx = ct * cos_beam[i + 1] - st * sin_beam[i + 1]
        by = st * cos_beam[i + 1] + ct * sin_beam[i + 1]
        cx = ct * cos_beam[i + 2] - st * sin_beam[i + 2]
        cy = st * cos_beam[i + 2] + ct * sin_beam[i + 2]
        ex = ct * cos_beam[i + 3] - st * sin_beam[i + 3]
        ey = st * cos_beam[i + 3] + ct * sin_beam[i + 3]
        ta = tb = tc = te = 0.0
        ca = cb = cc = ce = c0
        ra = rb = rc = re = r0
        sa = sb = sc = se = 0
        budget = _step_budget(h, w, mc)
        while (sa == 0 or sb == 0 or sc == 0 or se == 0) and budget > 0:
            budget -= 1
            if sa == 0:
                ta, ca, ra, sa = _advance(safe, h, w, gx, gy, ax, ay, ta, ca, ra, mc)
            if sb == 0:
                tb, cb, rb, sb = _advance(safe, h, w, gx, gy, bx, by, tb, cb, rb, mc)
            if sc == 0:
                tc, cc, rc, sc = _advance(safe, h, w, gx, gy, cx, cy, tc, cc, rc, mc)
            if se == 0:
                te, ce, re, se = _advance(safe, h, w, gx, gy, ex, ey, te, ce, re, mc)
        out[i] = _finish(ta, sa, resolution, range_max)
        out[i + 1] = _finish(tb, sb, resolution, range_max)
        out[i + 2] = _finish(tc, sc, resolution, range_max)
        out[i + 3] = _finish(te, se, resolution, range_max)
    for i in range(n - n % 4, n):
        dx = ct * cos_beam[i] - st * sin_beam[i]
        dy = st * cos_beam[i] + ct * sin_beam[i]
        t, status = _walk(safe, h, w, gx, gy, dx, dy, mc)
        out[i] = _finish(t, status, resolution, range_max)


@numba.njit(cache=True)
def footprint_blocked(
    safe: NDArray[np.float32],
    origin_x: float,
    origin_y: float,
    resolution: float,
    x: float,
    y: float,
    radius: float,
) -> bool:
    """Whether a disc of ``radius`` metres centred at ``(x, y)`` overlaps an occupied cell
    or leaves the raster (exact disc-versus-box test)."""
    h, w = safe.shape
    inv_res = 1.0 / resolution
    gx = (x - origin_x) * inv_res
    gy = (y - origin_y) * inv_res
    rc = radius * inv_res
    c0 = math.floor(gx - rc)
    c1 = math.floor(gx + rc)
    r0 = math.floor(gy - rc)
    r1 = math.floor(gy + rc)
    if c0 < 0 or r0 < 0 or c1 >= w or r1 >= h:
        return True
    s = safe[math.floor(gy), math.floor(gx)]
    if s >= rc:
        return False  # fast path: the clearance bound already rules out any contact
    rc2 = rc * rc
    for row in range(r0, r1 + 1):
        ny = min(max(gy, row), row + 1.0) - gy
        for col in range(c0, c1 + 1):
            if safe[row, col] < 0.0:
                nx = min(max(gx, col), col + 1.0) - gx
                if nx * nx + ny * ny < rc2:
                    return True
    return False

"""Costmaps on the SLAM occupancy grid: obstacle distances, inflation, lethal cells.

* :func:`build_costmap` turns the SLAM grid's ``(H, W) int8`` state (−1 unknown, 0 free,
  100 occupied) into a :class:`Costmap`: cells whose centre lies within the inflation radius
  (robot radius + margin) of an occupied cell are lethal (``inf``), unknown cells are lethal
  unless ``unknown_traversable``; the remaining cells cost ``1 + w·exp(−k·(d − r_infl))``
  per cell of travel, ``d`` being the distance to the nearest obstacle (the ROS inflation
  layer's exponential decay), so paths keep away from walls where they can.
* :func:`brushfire` is the distance-propagation kernel (also used by frontier detection).
* :func:`nearest_traversable`, :func:`disk_offsets` and :func:`path_hits_obstacle` are the
  small cell queries the explorers make between replans.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from pulslam.errors import InvalidArgumentError
from pulslam.types import FloatArray

IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class Costmap:
    """A traversal-cost raster aligned with the SLAM grid it was built from.

    Attributes:
        cost: ``(H, W) float64`` cost per cell of travel, ≥ 1; ``inf`` = lethal.
        obstacle_distance: ``(H, W) float64`` metres from each cell centre to the nearest
            occupied cell centre (``inf`` when the map has no obstacle).
        resolution: metres per cell.
        origin: ``(2,) float64`` world ``(x, y)`` of the lower-left corner of cell ``(0, 0)``.
    """

    cost: FloatArray
    obstacle_distance: FloatArray
    resolution: float
    origin: FloatArray

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)`` cells."""
        return (int(self.cost.shape[0]), int(self.cost.shape[1]))

    @property
    def traversable(self) -> BoolArray:
        """``(H, W) bool``: cells the robot centre may occupy."""
        return np.isfinite(self.cost)

    def world_to_cell(self, xy: FloatArray) -> IntArray:
        """``(..., 2)`` world ``(x, y)`` → ``(..., 2) int64`` ``(row, col)`` (may be outside)."""
        xy = np.asarray(xy, dtype=np.float64)
        col = np.floor((xy[..., 0] - self.origin[0]) / self.resolution).astype(np.int64)
        row = np.floor((xy[..., 1] - self.origin[1]) / self.resolution).astype(np.int64)
        return np.stack((row, col), axis=-1)

    def cell_to_world(self, rc: IntArray) -> FloatArray:
        """``(..., 2)`` ``(row, col)`` → ``(..., 2)`` world ``(x, y)`` of the cell centres."""
        rc = np.asarray(rc)
        x = self.origin[0] + (rc[..., 1] + 0.5) * self.resolution
        y = self.origin[1] + (rc[..., 0] + 0.5) * self.resolution
        return np.stack((x, y), axis=-1).astype(np.float64)

    def in_bounds(self, rc: IntArray) -> bool:
        """Whether cell ``(row, col)`` lies inside the raster."""
        h, w = self.shape
        return 0 <= int(rc[0]) < h and 0 <= int(rc[1]) < w

    def is_traversable(self, rc: IntArray) -> bool:
        """Whether cell ``(row, col)`` is inside and not lethal."""
        return self.in_bounds(rc) and bool(np.isfinite(self.cost[int(rc[0]), int(rc[1])]))


@numba.njit(cache=True)
def brushfire(sources: BoolArray, max_cells: float) -> tuple[FloatArray, IntArray]:
    """Distance (cells) from every cell to its nearest source cell, up to ``max_cells``.

    Vector propagation from all sources at once (like ROS costmap_2d's inflation): each
    cell inherits the nearest source of a neighbour and keeps the Euclidean distance to it
    (integer squared distances while propagating); cells farther than ``max_cells`` stay at
    ``inf`` with source −1. Only sources with a non-source 8-neighbour seed the propagation.
    Cost O(cells reached).

    Returns:
        ``(dist (H, W) float64, source (H, W) int64 flat index)``.
    """
    h, w = sources.shape
    n = h * w
    big = np.iinfo(np.int64).max
    d2 = np.full(n, big, dtype=np.int64)
    src = np.full(n, -1, dtype=np.int64)
    qlen = 8 * n + 1
    queue = np.empty(qlen, dtype=np.int64)
    head = 0
    tail = 0
    flat = sources.ravel()
    for i in range(n):
        if not flat[i]:
            continue
        d2[i] = 0
        src[i] = i
        r0 = i // w
        c0 = i % w
        border = False
        for dr in range(-1, 2):
            for dc in range(-1, 2):
                r = r0 + dr
                c = c0 + dc
                if 0 <= r < h and 0 <= c < w and not flat[r * w + c]:
                    border = True
        if border:
            queue[tail] = i
            tail += 1
    lim = int(math.floor(max_cells * max_cells + 1e-9))  # noqa: RUF046
    while head < tail:
        u = queue[head]
        head += 1
        su = src[u]
        sr = su // w
        sc = su % w
        ur = u // w
        uc = u % w
        for dr in range(-1, 2):
            r = ur + dr
            if r < 0 or r >= h:
                continue
            for dc in range(-1, 2):
                c = uc + dc
                if c < 0 or c >= w or (dr == 0 and dc == 0):
                    continue
                v = r * w + c
                dd = (r - sr) * (r - sr) + (c - sc) * (c - sc)
                if dd < d2[v] and dd <= lim:
                    d2[v] = dd
                    src[v] = su
                    if tail < qlen:
                        queue[tail] = v
                        tail += 1
    dist = np.empty(n)
    for i in range(n):
        dist[i] = np.inf if d2[i] == big else math.sqrt(d2[i])
    return dist.reshape(h, w), src.reshape(h, w)


def build_costmap(
    state: NDArray[np.int8],
    resolution: float,
    origin: FloatArray,
    inflation_radius: float,
    unknown_traversable: bool = False,
    cost_weight: float = 3.0,
    cost_decay: float = 5.0,
    cost_cutoff: float = 0.05,
) -> Costmap:
    """Build a :class:`Costmap` from a SLAM grid state.

    Args:
        state: ``(H, W) int8`` occupancy (−1 unknown, 0 free, 100 occupied), ``[row, col]``
            with row growing with y.
        resolution: metres per cell.
        origin: ``(2,)`` world ``(x, y)`` of the lower-left corner of cell ``(0, 0)``.
        inflation_radius: metres; cells whose centre is at most this far from an occupied
            cell centre are lethal (robot radius + safety margin).
        unknown_traversable: let plans cross unknown cells (``False``: lethal).
        cost_weight: ``w`` of the decaying cost ``w·exp(−k·(d − r_infl))`` beyond inflation.
        cost_decay: ``k`` of the decaying cost, 1/m.
        cost_cutoff: the decaying cost is computed where it exceeds this (distances are
            propagated only that far, :func:`brushfire`); beyond, cells cost exactly 1 and
            ``obstacle_distance`` is ``inf``.
    """
    if state.ndim != 2 or state.size == 0:
        raise InvalidArgumentError(f"grid state must be a non-empty 2-D array, got {state.shape}")
    if resolution <= 0 or inflation_radius < 0:
        raise InvalidArgumentError(
            f"resolution {resolution} must be > 0 and inflation radius {inflation_radius} ≥ 0"
        )
    occupied = state >= 50
    reach = inflation_radius
    if cost_weight > cost_cutoff > 0:
        reach += math.log(cost_weight / cost_cutoff) / cost_decay
    dist, _ = brushfire(occupied, reach / resolution)
    dist = dist * resolution
    cost = 1.0 + cost_weight * np.exp(-cost_decay * np.maximum(dist - inflation_radius, 0.0))
    lethal = dist <= inflation_radius + 1e-9
    if not unknown_traversable:
        lethal |= state < 0
    cost[lethal] = np.inf
    return Costmap(
        cost=cost.astype(np.float64),
        obstacle_distance=np.asarray(dist, dtype=np.float64),
        resolution=float(resolution),
        origin=np.asarray(origin, dtype=np.float64).copy(),
    )


def nearest_traversable(costmap: Costmap, xy: FloatArray, max_radius: float) -> IntArray | None:
    """The traversable cell nearest to world point ``xy`` within ``max_radius`` m, or None."""
    rc = costmap.world_to_cell(np.asarray(xy, dtype=np.float64))
    if costmap.is_traversable(rc):
        return rc
    h, w = costmap.shape
    k = int(np.ceil(max_radius / costmap.resolution))
    r0, r1 = max(int(rc[0]) - k, 0), min(int(rc[0]) + k + 1, h)
    c0, c1 = max(int(rc[1]) - k, 0), min(int(rc[1]) + k + 1, w)
    if r0 >= r1 or c0 >= c1:
        return None
    window = np.isfinite(costmap.cost[r0:r1, c0:c1])
    if not window.any():
        return None
    rr, cc = np.nonzero(window)
    rr = rr + r0
    cc = cc + c0
    d2 = (rr - rc[0]) ** 2 + (cc - rc[1]) ** 2
    i = int(np.argmin(d2))
    if d2[i] > k * k:
        return None
    return np.array([rr[i], cc[i]], dtype=np.int64)


def disk_offsets(radius_cells: float) -> IntArray:
    """``(K, 2) int64`` cell offsets ``(dr, dc)`` with ``dr² + dc² ≤ radius_cells²``."""
    k = int(np.floor(radius_cells))
    dr, dc = np.mgrid[-k : k + 1, -k : k + 1]
    inside = dr**2 + dc**2 <= radius_cells**2 + 1e-9
    return np.stack((dr[inside], dc[inside]), axis=1).astype(np.int64)


def path_hits_obstacle(
    occupied: BoolArray,
    resolution: float,
    origin: FloatArray,
    path: FloatArray,
    radius: float,
) -> bool:
    """Whether any world point of ``path`` lies within ``radius`` m of an occupied cell.

    A cheap per-step check against the newest grid (``occupied``: ``(H, W) bool``) that avoids
    rebuilding the costmap between replans; points off the grid count as free.
    """
    if len(path) == 0:
        return False
    offsets = disk_offsets(radius / resolution)
    col = np.floor((path[:, 0] - origin[0]) / resolution).astype(np.int64)
    row = np.floor((path[:, 1] - origin[1]) / resolution).astype(np.int64)
    rr = (row[:, None] + offsets[None, :, 0]).ravel()
    cc = (col[:, None] + offsets[None, :, 1]).ravel()
    h, w = occupied.shape
    ok = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
    return bool(np.any(occupied[rr[ok], cc[ok]]))

"""Viewpoints that together see a known world: the true map, lidar visibility, set cover.

The ``oracle`` reference explorer (:mod:`pulslam.explore.oracle`) knows the world. This module
holds its map-side pieces, each usable alone with plain typed arguments:

* :func:`true_map` rasterises a :class:`~pulslam.sims.World` at the planner's resolution: an
  occupancy state the costmap is built from, and per cell the number of the world's
  ground-truth free cells it holds (the weights completeness is made of).
* :func:`visibility_matrix` marks, for each candidate viewpoint, the raster cells a 360° lidar
  of a given range sees from it: rays are cast by the simulator's exact raycaster on the
  world's own raster, and a cell counts as seen when its centre lies no farther than the
  ray of its bearing reaches (plus half a cell's diagonal, as the cell holding the hit is
  observed too).
* :func:`greedy_set_cover` picks viewpoints by largest uncovered weight first (Chvátal's
  greedy rule, within ``1 + ln n`` of the smallest cover) until a share of the coverable
  weight is seen, then drops picks the others made redundant.
* :func:`lattice_candidates` thins the reachable, traversable cells to a coarse lattice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import sparse

from pulslam.errors import InvalidArgumentError
from pulslam.sims.raycast import cast_rays
from pulslam.types import FloatArray

IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class TrueMap:
    """A world rasterised at a planning resolution.

    Attributes:
        state: ``(H, W) int8`` occupancy as the SLAM grid encodes it (0 free, 100 occupied):
            a cell is occupied when the centre of any occupied world cell falls in it, so
            walls one world cell thick survive a coarser raster.
        weight: ``(H, W) int64`` number of the world's ground-truth free cells whose centres
            fall in each cell (completeness counts these).
        resolution: metres per cell.
        origin: ``(2,)`` world ``(x, y)`` of the lower-left corner of cell ``(0, 0)``.
    """

    state: NDArray[np.int8]
    weight: IntArray
    resolution: float
    origin: FloatArray

    def cell_to_world(self, rc: IntArray) -> FloatArray:
        """``(..., 2)`` ``(row, col)`` → ``(..., 2)`` world ``(x, y)`` of the cell centres."""
        rc = np.asarray(rc)
        x = self.origin[0] + (rc[..., 1] + 0.5) * self.resolution
        y = self.origin[1] + (rc[..., 0] + 0.5) * self.resolution
        return np.stack((x, y), axis=-1).astype(np.float64)


def true_map(world: Any, resolution: float) -> TrueMap:
    """Rasterise ``world`` (a :class:`~pulslam.sims.World`) at ``resolution`` metres per cell.

    The raster shares the world's origin and covers its whole extent.

    Raises:
        InvalidArgumentError: ``resolution`` is not a positive number.
    """
    if not (math.isfinite(resolution) and resolution > 0):
        raise InvalidArgumentError(f"resolution must be a positive number of metres, "
                                   f"got {resolution!r}")
    width_m, height_m = world.size
    h = max(math.ceil(height_m / resolution - 1e-9), 1)
    w = max(math.ceil(width_m / resolution - 1e-9), 1)
    origin = np.asarray(world.origin, dtype=np.float64)

    def coarse_cells(mask: NDArray[np.bool_]) -> tuple[IntArray, IntArray]:
        xy = world.cell_to_world(np.argwhere(mask))
        col = np.floor((xy[:, 0] - origin[0]) / resolution).astype(np.int64)
        row = np.floor((xy[:, 1] - origin[1]) / resolution).astype(np.int64)
        return np.clip(row, 0, h - 1), np.clip(col, 0, w - 1)

    state = np.zeros((h, w), dtype=np.int8)
    rr, cc = coarse_cells(np.asarray(world.occupancy, dtype=bool))
    state[rr, cc] = 100
    weight = np.zeros(h * w, dtype=np.int64)
    rr, cc = coarse_cells(np.asarray(world.free_mask, dtype=bool))
    np.add.at(weight, rr * w + cc, 1)
    return TrueMap(state=state, weight=weight.reshape(h, w), resolution=float(resolution),
                   origin=origin)


def lattice_candidates(traversable: NDArray[np.bool_], spacing_cells: int) -> IntArray:
    """``(K, 2) int64`` traversable cells whose row and column are multiples of the spacing.

    ``traversable``: ``(H, W) bool`` cells a viewpoint may be (costmap-traversable and
    reachable from the start); ``spacing_cells`` ≥ 1.
    """
    if spacing_cells < 1:
        raise InvalidArgumentError(f"spacing_cells must be at least 1, got {spacing_cells!r}")
    lattice = np.zeros_like(traversable, dtype=bool)
    lattice[::spacing_cells, ::spacing_cells] = True
    return np.argwhere(lattice & traversable).astype(np.int64)


def visibility_matrix(
    world: Any,
    targets: TrueMap,
    viewpoints: IntArray,
    view_range: float,
    n_rays: int = 1024,
) -> sparse.csr_matrix:
    """Which target cells each viewpoint sees: a ``(K, H·W)`` boolean CSR matrix.

    Args:
        world: the :class:`~pulslam.sims.World` rays are cast in (its own raster, exact).
        targets: the raster whose cells are judged (flat index ``row·W + col``); only cells
            with a positive ``weight`` are listed.
        viewpoints: ``(K, 2) int64`` cells of ``targets`` the lidar stands at (their centres).
        view_range: metres a ray reaches when it hits nothing.
        n_rays: rays over 360° per viewpoint (enough that neighbouring rays at
            ``view_range`` are less than a cell apart).
    """
    if not (math.isfinite(view_range) and view_range > 0):
        raise InvalidArgumentError(f"view_range must be a positive number of metres, "
                                   f"got {view_range!r}")
    res = targets.resolution
    h, w = targets.weight.shape
    k = math.ceil(view_range / res) + 1
    dr, dc = np.mgrid[-k : k + 1, -k : k + 1]
    dist = np.hypot(dr, dc).ravel() * res
    near = dist <= view_range + res
    dr, dc, dist = dr.ravel()[near], dc.ravel()[near], dist[near]
    step = 2.0 * math.pi / n_rays
    ray_of = np.rint(np.arctan2(dr, dc) / step).astype(np.int64) % n_rays
    angles = np.arange(n_rays) * step
    cos_b, sin_b = np.cos(angles), np.sin(angles)
    ranges = np.empty(n_rays)
    slack = 0.5 * math.sqrt(2.0) * res
    seen = targets.weight.ravel() > 0
    safe = world.clearance
    ox, oy = float(world.origin[0]), float(world.origin[1])
    centres = targets.cell_to_world(viewpoints)
    rows: list[IntArray] = []
    indptr = [0]
    for (r0, c0), (x, y) in zip(viewpoints, centres, strict=True):
        cast_rays(safe, ox, oy, float(world.resolution), float(x), float(y), 0.0, cos_b, sin_b,
                  view_range, ranges)
        reach = np.minimum(ranges, view_range)[ray_of]
        rr, cc = r0 + dr, c0 + dc
        ok = (dist <= reach + slack) & (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
        flat = rr[ok] * w + cc[ok]
        flat = flat[seen[flat]]
        rows.append(np.sort(flat))
        indptr.append(indptr[-1] + len(flat))
    indices = np.concatenate(rows) if rows else np.zeros(0, dtype=np.int64)
    data = np.ones(len(indices), dtype=np.float64)
    return sparse.csr_matrix((data, indices, np.asarray(indptr)), shape=(len(viewpoints), h * w))


@dataclass(frozen=True)
class Cover:
    """The result of :func:`greedy_set_cover`.

    Attributes:
        chosen: indices of the chosen rows (viewpoints), in the order they were picked.
        covered_fraction: share of the coverable weight seen by the chosen rows (and the
            initially covered targets).
        coverable_weight: weight any row sees, plus the initially covered weight.
    """

    chosen: list[int]
    covered_fraction: float
    coverable_weight: float


def greedy_set_cover(
    visibility: sparse.csr_matrix,
    weight: FloatArray,
    fraction: float = 1.0,
    covered: NDArray[np.bool_] | None = None,
    min_gain: float = 0.0,
) -> Cover:
    """Greedy weighted set cover: rows until ``fraction`` of the coverable weight is seen.

    Each round takes the row seeing the most still-uncovered weight (lowest index on ties).
    Then redundant picks are dropped: while some chosen row can go with the cover still
    reaching the goal, the one seeing the least weight no other chosen row sees goes (an
    early broad pick, say in a door, often becomes redundant once each room has its own).

    Args:
        visibility: ``(K, N)`` boolean (0/1) CSR matrix, row = what one viewpoint sees.
        weight: ``(N,)`` non-negative weight per target.
        fraction: share in (0, 1] of the coverable weight to reach.
        covered: ``(N,) bool`` targets already seen (they count as covered).
        min_gain: stop when the best row adds no more than this weight.
    """
    if not 0.0 < fraction <= 1.0:
        raise InvalidArgumentError(f"fraction must be in (0, 1], got {fraction!r}")
    weight = np.asarray(weight, dtype=np.float64).ravel()
    if visibility.shape[1] != weight.shape[0]:
        raise InvalidArgumentError(f"visibility has {visibility.shape[1]} targets but weight "
                                   f"has {weight.shape[0]}")
    done = np.zeros(weight.shape, dtype=bool) if covered is None else np.asarray(covered).copy()
    seeable = np.asarray(visibility.sum(axis=0)).ravel() > 0
    coverable = float(weight[seeable | done].sum())
    have = float(weight[done].sum())
    chosen: list[int] = []
    goal = fraction * coverable
    while have < goal - 1e-9:
        gains = visibility @ np.where(done, 0.0, weight)
        best = int(np.argmax(gains))
        if gains[best] <= min_gain:
            break
        chosen.append(best)
        cols = visibility.indices[visibility.indptr[best] : visibility.indptr[best + 1]]
        done[cols] = True
        have = float(weight[done].sum())
    base = np.zeros(weight.shape, dtype=bool) if covered is None else np.asarray(covered)
    chosen = _prune(visibility, weight, chosen, base, min(goal, have))
    seen = base.copy()
    for i in chosen:
        seen[visibility.indices[visibility.indptr[i] : visibility.indptr[i + 1]]] = True
    have = float(weight[seen].sum())
    return Cover(chosen=chosen, covered_fraction=have / coverable if coverable > 0 else 1.0,
                 coverable_weight=coverable)


def _prune(visibility: sparse.csr_matrix, weight: FloatArray, chosen: list[int],
           base: NDArray[np.bool_], goal: float) -> list[int]:
    """``chosen`` without the rows the others make redundant (see :func:`greedy_set_cover`)."""
    kept = list(chosen)
    while len(kept) > 1:
        sub = visibility[kept]
        counts = np.asarray(sub.sum(axis=0)).ravel()
        total = float(weight[base | (counts > 0)].sum())
        only = np.where((counts == 1) & ~base, weight, 0.0)
        unique = sub @ only
        j = int(np.argmin(unique))
        if total - unique[j] < goal - 1e-9:
            break
        del kept[j]
    return kept

"""Planning on the SLAM occupancy grid: costmap, 8-connected A*/Dijkstra, smoothing, pursuit.

Pieces (each usable alone, plain typed arguments):

* :func:`build_costmap` turns the SLAM grid's ``(H, W) int8`` state (−1 unknown, 0 free,
  100 occupied) into a :class:`Costmap`: cells whose centre lies within the inflation radius
  (robot radius + margin) of an occupied cell are lethal (``inf``), unknown cells are lethal
  unless ``unknown_traversable``; the remaining cells cost ``1 + w·exp(−k·(d − r_infl))``
  per cell of travel, ``d`` being the distance to the nearest obstacle (the ROS inflation
  layer's exponential decay), so paths keep away from walls where they can.
* :func:`dijkstra_field` (all cells) and :func:`astar` (one goal, octile heuristic) share one
  numba kernel. Moving from a cell to one of its 8 neighbours costs the step length (1 or √2
  cells) times the cost of the entered cell; diagonal moves may not cut the corner of a
  lethal cell. Distances are returned in metres.
* :func:`smooth_path` shortcuts an A* cell path by line of sight without entering cells
  costlier than those it replaces (so it keeps the path's clearance).
* :class:`PurePursuit` follows a world-frame path with the RL agent's limits (v ≤ 0.2 m/s,
  |ω| ≤ ``max_angular_speed``), rotating in place when the heading error is large.
* :class:`Navigator` ties them together for the explorers: plan to a goal, follow, replan at a
  fixed simulated rate (1 Hz by default) and as soon as the path crosses a lethal cell.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numba
import numpy as np
from numpy.typing import NDArray

from pulslam.errors import InvalidArgumentError
from pulslam.types import FloatArray, wrap_angle

IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

_SQRT2 = math.sqrt(2.0)
_DR = np.array([-1, -1, -1, 0, 0, 1, 1, 1], dtype=np.int64)
_DC = np.array([-1, 0, 1, -1, 1, -1, 0, 1], dtype=np.int64)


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


@numba.njit(cache=True, inline="always")
def _sift_up(keys: FloatArray, heap: IntArray, pos: IntArray, i: int) -> None:
    node = heap[i]
    key = keys[node]
    while i > 0:
        p = (i - 1) >> 1
        pn = heap[p]
        if keys[pn] <= key:
            break
        heap[i] = pn
        pos[pn] = i
        i = p
    heap[i] = node
    pos[node] = i


@numba.njit(cache=True, inline="always")
def _pop_min(keys: FloatArray, heap: IntArray, pos: IntArray, size: int) -> int:
    top = heap[0]
    size -= 1
    if size > 0:
        node = heap[size]
        key = keys[node]
        i = 0
        while True:
            c = 2 * i + 1
            if c >= size:
                break
            if c + 1 < size and keys[heap[c + 1]] < keys[heap[c]]:
                c += 1
            if keys[heap[c]] >= key:
                break
            heap[i] = heap[c]
            pos[heap[i]] = i
            i = c
        heap[i] = node
        pos[node] = i
    return top


@numba.njit(cache=True)
def _search_kernel(
    cost: FloatArray, start: int, goal: int, dr: IntArray, dc: IntArray
) -> tuple[FloatArray, IntArray]:
    """Dijkstra (``goal < 0``) or A* with the octile heuristic on 8-connected cells.

    Returns ``(dist, parent)`` over flat indices; ``dist`` in cells of cost, ``inf`` if not
    reached (for A*, only the cells settled before the goal are final). An indexed binary
    heap with decrease-key keeps memory at O(cells).
    """
    h, w = cost.shape
    n = h * w
    flat = cost.ravel()
    dist = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    pos = np.full(n, -1, dtype=np.int64)  # −1 never queued, −2 settled, ≥0 heap slot
    keys = np.empty(n, dtype=np.float64)  # priority (g + h) per cell
    heap = np.empty(n, dtype=np.int64)
    dist[start] = 0.0
    keys[start] = 0.0
    heap[0] = start
    pos[start] = 0
    size = 1
    gr = goal // w if goal >= 0 else 0
    gc = goal % w if goal >= 0 else 0
    sqrt2 = math.sqrt(2.0)
    while size > 0:
        u = _pop_min(keys, heap, pos, size)
        size -= 1
        pos[u] = -2
        if u == goal:
            break
        ur = u // w
        uc = u % w
        du = dist[u]
        for k in range(8):
            r = ur + dr[k]
            c = uc + dc[k]
            if r < 0 or r >= h or c < 0 or c >= w:
                continue
            v = r * w + c
            if pos[v] == -2:
                continue
            cv = flat[v]
            if cv == np.inf:
                continue
            if dr[k] != 0 and dc[k] != 0:
                if flat[ur * w + c] == np.inf or flat[r * w + uc] == np.inf:
                    continue
                nd = du + sqrt2 * cv
            else:
                nd = du + cv
            if nd < dist[v]:
                dist[v] = nd
                parent[v] = u
                hv = 0.0
                if goal >= 0:
                    ar = abs(r - gr)
                    ac = abs(c - gc)
                    hv = max(ar, ac) + (sqrt2 - 1.0) * min(ar, ac)
                keys[v] = nd + hv
                if pos[v] < 0:
                    heap[size] = v
                    pos[v] = size
                    size += 1
                _sift_up(keys, heap, pos, pos[v])
    return dist, parent


@numba.njit(cache=True)
def _dijkstra_buckets(cost: FloatArray, start: int, dr: IntArray, dc: IntArray
                      ) -> tuple[FloatArray, IntArray]:
    """Exact single-source Dijkstra on 8-connected cells with unit-width buckets.

    Every edge costs at least 1 (step ≥ 1 cell, cell cost ≥ 1), so all cells whose tentative
    distance falls in ``[k, k+1)`` are final when bucket ``k`` is reached (Dinitz's bucket
    rule) and may be settled in any order: O(1) per operation instead of a heap's O(log n).
    Same edge rule as :func:`_search_kernel`.
    """
    h, w = cost.shape
    n = h * w
    flat = cost.ravel()
    max_cost = 1.0
    for i in range(n):
        if flat[i] != np.inf and flat[i] > max_cost:
            max_cost = flat[i]
    nb = int(math.sqrt(2.0) * max_cost) + 3
    dist = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    settled = np.zeros(n, dtype=np.bool_)
    bhead = np.full(nb, -1, dtype=np.int64)
    cap = 8 * n + 1
    ent_node = np.empty(cap, dtype=np.int32)
    ent_next = np.empty(cap, dtype=np.int32)
    used = 0
    dist[start] = 0.0
    ent_node[0] = start
    ent_next[0] = -1
    bhead[0] = 0
    used = 1
    pending = 1
    cur = 0
    sqrt2 = math.sqrt(2.0)
    while pending > 0:
        slot = cur % nb
        e = bhead[slot]
        bhead[slot] = -1
        while e != -1:
            u = ent_node[e]
            e = ent_next[e]
            pending -= 1
            if settled[u]:
                continue
            settled[u] = True
            ur = u // w
            uc = u % w
            du = dist[u]
            for k in range(8):
                r = ur + dr[k]
                c = uc + dc[k]
                if r < 0 or r >= h or c < 0 or c >= w:
                    continue
                v = r * w + c
                if settled[v]:
                    continue
                cv = flat[v]
                if cv == np.inf:
                    continue
                if dr[k] != 0 and dc[k] != 0:
                    if flat[ur * w + c] == np.inf or flat[r * w + uc] == np.inf:
                        continue
                    nd = du + sqrt2 * cv
                else:
                    nd = du + cv
                if nd < dist[v]:
                    dist[v] = nd
                    parent[v] = u
                    b = int(nd) % nb
                    ent_node[used] = v
                    ent_next[used] = bhead[b]
                    bhead[b] = used
                    used += 1
                    pending += 1
        cur += 1
    return dist, parent


def _check_cell(costmap: Costmap, rc: IntArray, what: str) -> int:
    h, w = costmap.shape
    r, c = int(rc[0]), int(rc[1])
    if not (0 <= r < h and 0 <= c < w):
        raise InvalidArgumentError(f"{what} cell {(r, c)} is outside the map (shape {(h, w)})")
    if not np.isfinite(costmap.cost[r, c]):
        raise InvalidArgumentError(
            f"{what} cell {(r, c)} is inside an obstacle or its inflation (not traversable)"
        )
    return r * w + c


@dataclass(frozen=True)
class DistanceField:
    """Result of a Dijkstra search from one cell over a :class:`Costmap`.

    Attributes:
        distance: ``(H, W) float64`` cost-weighted path length in metres (``inf`` unreachable).
        parent: ``(H*W,) int64`` flat index of each cell's predecessor (−1 for none).
        start: ``(row, col)`` of the start cell.
    """

    distance: FloatArray
    parent: IntArray
    start: tuple[int, int]

    def path_to(self, rc: IntArray) -> IntArray | None:
        """``(K, 2) int64`` cells from the start to ``rc``, or ``None`` when unreachable."""
        h, w = self.distance.shape
        r, c = int(rc[0]), int(rc[1])
        if not (0 <= r < h and 0 <= c < w) or not np.isfinite(self.distance[r, c]):
            return None
        return _walk_parents(self.parent, r * w + c, w)


def _walk_parents(parent: IntArray, end: int, width: int) -> IntArray:
    out = [end]
    node = end
    while parent[node] >= 0:
        node = int(parent[node])
        out.append(node)
    flat = np.array(out[::-1], dtype=np.int64)
    return np.stack((flat // width, flat % width), axis=1)


def dijkstra_field(costmap: Costmap, start: IntArray) -> DistanceField:
    """Cost-weighted distances (metres) from ``start`` ``(row, col)`` to every cell.

    Raises:
        InvalidArgumentError: the start cell is outside the map or not traversable.
    """
    s = _check_cell(costmap, start, "start")
    dist, parent = _dijkstra_buckets(costmap.cost, s, _DR, _DC)
    return DistanceField(
        distance=dist.reshape(costmap.shape) * costmap.resolution,
        parent=parent,
        start=(int(start[0]), int(start[1])),
    )


def astar(costmap: Costmap, start: IntArray, goal: IntArray) -> IntArray | None:
    """Cheapest 8-connected path from ``start`` to ``goal`` (``(row, col)`` cells).

    Returns:
        ``(K, 2) int64`` cells including both ends, or ``None`` when the goal is unreachable.

    Raises:
        InvalidArgumentError: start or goal outside the map, in an obstacle or its inflation.
    """
    s = _check_cell(costmap, start, "start")
    g = _check_cell(costmap, goal, "goal")
    dist, parent = _search_kernel(costmap.cost, s, g, _DR, _DC)
    if not np.isfinite(dist[g]):
        return None
    return _walk_parents(parent, g, costmap.shape[1])


def path_cost(costmap: Costmap, cells: IntArray) -> float:
    """Cost (in cells, as the search counts it) of a cell path: Σ step · cost(entered cell)."""
    cells = np.asarray(cells, dtype=np.int64)
    if len(cells) < 2:
        return 0.0
    steps = np.abs(np.diff(cells, axis=0))
    if np.any(steps.max(axis=1) != 1):
        raise InvalidArgumentError("path cells must be 8-connected neighbours")
    lengths = np.where(steps.sum(axis=1) == 2, _SQRT2, 1.0)
    return float(np.sum(lengths * costmap.cost[cells[1:, 0], cells[1:, 1]]))


def line_cells(a: IntArray, b: IntArray) -> IntArray:
    """``(K, 2) int64`` cells of a supercover-ish line from cell ``a`` to ``b`` (both included).

    Samples the segment between cell centres every 0.25 cell and keeps each visited cell
    once, in order; enough for a conservative line-of-sight test.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    n = max(int(np.ceil(np.max(np.abs(b - a)) * 4.0)), 1)
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    pts = np.floor(a + 0.5 + t * (b - a)).astype(np.int64)
    keep = np.ones(len(pts), dtype=bool)
    keep[1:] = np.any(pts[1:] != pts[:-1], axis=1)
    return pts[keep]


@numba.njit(cache=True)
def _shortcut_kernel(cost: FloatArray, cells: IntArray, max_cells: float) -> IntArray:
    """Indices of the way points kept by line-of-sight shortcutting (see smooth_path)."""
    n = cells.shape[0]
    keep = np.empty(n, dtype=np.int64)
    keep[0] = 0
    nk = 1
    i = 0
    while i < n - 1:
        best = i + 1
        j = min(n - 1, i + int(max_cells * 1.5) + 1)
        while j > i + 1:
            dr = cells[j, 0] - cells[i, 0]
            dc = cells[j, 1] - cells[i, 1]
            if math.sqrt(dr * dr + dc * dc) <= max_cells:
                allowed = 0.0
                for m in range(i, j + 1):
                    cm = cost[cells[m, 0], cells[m, 1]]
                    if cm > allowed:
                        allowed = cm
                steps = max(abs(dr), abs(dc)) * 4
                ok = True
                for s in range(steps + 1):
                    t = s / steps
                    r = int(math.floor(cells[i, 0] + 0.5 + t * dr))  # noqa: RUF046
                    c = int(math.floor(cells[i, 1] + 0.5 + t * dc))  # noqa: RUF046
                    cv = cost[r, c]
                    if cv == np.inf or cv > allowed + 1e-9:
                        ok = False
                        break
                if ok:
                    best = j
                    break
            j -= 1
        keep[nk] = best
        nk += 1
        i = best
    return keep[:nk]


def smooth_path(costmap: Costmap, cells: IntArray, max_segment: float = 2.0) -> FloatArray:
    """Shortcut a cell path by line of sight; return ``(M, 2)`` world-frame way points.

    From each way point, jump to the farthest later path cell whose straight segment stays on
    traversable cells none costlier than the costliest path cell it skips (so shortcuts never
    trade clearance for length), and no longer than ``max_segment`` metres.
    """
    cells = np.ascontiguousarray(cells, dtype=np.int64)
    if len(cells) <= 2:
        return costmap.cell_to_world(cells)
    keep = _shortcut_kernel(costmap.cost, cells, max_segment / costmap.resolution)
    return costmap.cell_to_world(cells[keep])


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


@dataclass
class PurePursuit:
    """Pure-pursuit path follower for a unicycle with the RL agent's speed limits.

    The robot steers towards the path point ``lookahead`` metres ahead of its projection on
    the path with curvature ``κ = 2 sin α / ℓ`` (α: bearing of that point, ℓ: its distance);
    when ``|α| > rotate_threshold`` it turns in place instead. ``v ≤ max_linear_speed``,
    ``|ω| ≤ max_angular_speed``; when ω would exceed its limit, v is reduced to keep κ.

    Attributes:
        max_linear_speed: m/s.
        max_angular_speed: rad/s.
        lookahead: metres.
        goal_tolerance: metres; the goal counts as reached within this distance.
        rotate_threshold: rad of heading error above which the robot turns in place.
        heading_gain: ω = gain·α while turning in place (clipped).
    """

    max_linear_speed: float = 0.2
    max_angular_speed: float = 1.0
    lookahead: float = 0.35
    goal_tolerance: float = 0.1
    rotate_threshold: float = 0.8
    heading_gain: float = 2.0
    _path: FloatArray = field(default_factory=lambda: np.zeros((0, 2)), repr=False)
    _progress: int = field(default=0, repr=False)

    def set_path(self, path: FloatArray) -> None:
        """Follow ``path``: ``(M, 2) float64`` world-frame way points, the last one the goal."""
        path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
        if len(path) == 0:
            raise InvalidArgumentError("cannot follow an empty path")
        self._path = _densify(path, 0.05)
        self._progress = 0

    def clear(self) -> None:
        """Forget the path (``command`` then returns ``None``)."""
        self._path = np.zeros((0, 2))
        self._progress = 0

    @property
    def path(self) -> FloatArray:
        """``(M, 2)`` the (densified) path being followed."""
        return self._path

    @property
    def progress_index(self) -> int:
        """Index in :attr:`path` of the robot's latest projection on it."""
        return self._progress

    def remaining_length(self, pose: FloatArray) -> float:
        """Metres left along the path from the robot's projection to the goal."""
        if len(self._path) == 0:
            return 0.0
        tail = self._path[self._progress :]
        seg = np.linalg.norm(np.diff(tail, axis=0), axis=1).sum() if len(tail) > 1 else 0.0
        return float(np.hypot(*(tail[0] - pose[:2])) + seg)

    def command(self, pose: FloatArray) -> tuple[float, float] | None:
        """``(v, ω)`` towards the path, or ``None`` when the goal is within tolerance."""
        if len(self._path) == 0:
            return None
        goal = self._path[-1]
        if np.hypot(*(goal - pose[:2])) <= self.goal_tolerance:
            return None
        # Advance the projection monotonically over a short window ahead.
        window = self._path[self._progress : self._progress + 40]
        d = np.hypot(window[:, 0] - pose[0], window[:, 1] - pose[1])
        self._progress += int(np.argmin(d))
        rest = self._path[self._progress :]
        dist_from_robot = np.hypot(rest[:, 0] - pose[0], rest[:, 1] - pose[1])
        ahead = np.nonzero(dist_from_robot >= self.lookahead)[0]
        target = rest[ahead[0]] if len(ahead) else goal
        dx, dy = target[0] - pose[0], target[1] - pose[1]
        ell = max(float(np.hypot(dx, dy)), 1e-6)
        alpha = float(wrap_angle(math.atan2(dy, dx) - pose[2]))
        if abs(alpha) > self.rotate_threshold:
            omega = float(np.clip(self.heading_gain * alpha, -self.max_angular_speed,
                                  self.max_angular_speed))
            return 0.0, omega
        kappa = 2.0 * math.sin(alpha) / ell
        v = self.max_linear_speed
        to_goal = float(np.hypot(*(goal - pose[:2])))
        v = min(v, max(0.05, 1.5 * to_goal))
        omega = v * kappa
        if abs(omega) > self.max_angular_speed:
            v = self.max_angular_speed / abs(kappa)
            omega = math.copysign(self.max_angular_speed, omega)
        return float(v), float(omega)


def _densify(path: FloatArray, step: float) -> FloatArray:
    out = [path[0]]
    for a, b in itertools.pairwise(path):
        n = max(int(np.ceil(np.hypot(*(b - a)) / step)), 1)
        t = np.linspace(0.0, 1.0, n + 1)[1:, None]
        out.extend(a + t * (b - a))
    return np.asarray(out, dtype=np.float64)


def path_blocked(costmap: Costmap, path: FloatArray, start_index: int = 0) -> bool:
    """Whether any way point of world path ``path[start_index:]`` is off-map or lethal."""
    pts = path[start_index:]
    if len(pts) == 0:
        return False
    rc = costmap.world_to_cell(pts)
    h, w = costmap.shape
    inside = (rc[:, 0] >= 0) & (rc[:, 0] < h) & (rc[:, 1] >= 0) & (rc[:, 1] < w)
    if not inside.all():
        return True
    return bool(np.any(~np.isfinite(costmap.cost[rc[:, 0], rc[:, 1]])))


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


def scan_blocks_forward(
    ranges: FloatArray, angles: FloatArray, robot_radius: float, clearance: float
) -> bool:
    """Whether a lidar return lies in the robot's swept corridor just ahead.

    ``ranges``/``angles``: ``(N,)`` robot-frame polar returns (metres, radians). A return at
    ``(r cos φ, r sin φ)`` blocks when it is ahead (``x > 0``), within the robot's width
    (``|y| < radius``) and closer than ``radius + clearance`` along x.
    """
    ok = np.isfinite(ranges)
    x = ranges[ok] * np.cos(angles[ok])
    y = ranges[ok] * np.sin(angles[ok])
    return bool(np.any((x > 0) & (np.abs(y) < robot_radius) & (x < robot_radius + clearance)))

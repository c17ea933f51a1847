"""Graph search on a :class:`~pulslam.explore.costmap.Costmap`: 8-connected Dijkstra and A*.

:func:`dijkstra_field` (all cells) and :func:`astar` (one goal, octile heuristic) share one
numba kernel. Moving from a cell to one of its 8 neighbours costs the step length (1 or √2
cells) times the cost of the entered cell; diagonal moves may not cut the corner of a lethal
cell. Distances are returned in metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from pulslam.errors import InvalidArgumentError
from pulslam.explore.costmap import Costmap, IntArray
from pulslam.types import FloatArray

_SQRT2 = math.sqrt(2.0)
_DR = np.array([-1, -1, -1, 0, 0, 1, 1, 1], dtype=np.int64)
_DC = np.array([-1, 0, 1, -1, 1, -1, 0, 1], dtype=np.int64)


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


@numba.njit(cache=True, inline="always")
def _step(flat: FloatArray, h: int, w: int, ur: int, uc: int, dr: int, dc: int
          ) -> tuple[int, float]:
    """The move from cell ``(ur, uc)`` by ``(dr, dc)``: ``(flat index, cost)`` of the entered
    cell, the cost being its cell cost times the step length (1 or √2); ``inf`` when there is
    no such move (off the map, a lethal cell, or a diagonal cutting a lethal corner)."""
    r = ur + dr
    c = uc + dc
    if r < 0 or r >= h or c < 0 or c >= w:
        return -1, np.inf
    v = r * w + c
    cv = flat[v]
    if cv == np.inf:
        return v, np.inf
    if dr != 0 and dc != 0:
        if flat[ur * w + c] == np.inf or flat[r * w + uc] == np.inf:
            return v, np.inf
        return v, math.sqrt(2.0) * cv
    return v, cv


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
            v, step = _step(flat, h, w, ur, uc, dr[k], dc[k])
            if step == np.inf or pos[v] == -2:
                continue
            nd = du + step
            if nd < dist[v]:
                dist[v] = nd
                parent[v] = u
                hv = 0.0
                if goal >= 0:
                    ar = abs(ur + dr[k] - gr)
                    ac = abs(uc + dc[k] - gc)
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
                v, step = _step(flat, h, w, ur, uc, dr[k], dc[k])
                if step == np.inf or settled[v]:
                    continue
                nd = du + step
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

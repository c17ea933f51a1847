"""Frontier exploration: wavefront frontier detection + explore_lite's goal cost.

Detection (Keidar & Kaminka 2014, WFD; frontier definition of Yamauchi 1997 as explore_lite
implements it): a breadth-first wavefront spreads from the robot's cell over known-free
cells (8-connected); every unknown cell with a 4-neighbour reached by the wavefront is a
frontier cell; frontier cells are grouped into 8-connected clusters (a second, inner BFS
started at each newly met frontier cell). Only the known free space connected to the robot
is ever scanned, as in WFD.

Goal choice (explore_lite ``frontier_search.cpp``): each cluster of at least
``min_frontier_size`` metres (cells × resolution) gets the cost
``potential_scale · distance · resolution − gain_scale · size · resolution``, with
``potential_scale`` 3.0 (explore_lite's shipped ``explore.launch``; its README's default
1e-3 lets the size term dominate and the robot ping-pong between the two largest frontiers,
see ``docs/exploration.md``) and ``gain_scale`` 1.0. Unlike
explore_lite's straight-line ``min_distance``, ``distance`` here is the path distance (metres,
Dijkstra over the inflated costmap) from the robot to the frontier's goal cell: the reachable
costmap cell closest to the cluster (within ``goal_search_radius``; among near-ties, the one
nearest along paths). The cheapest cluster is the goal. A goal the robot does not get
closer to (path distance to it, or to where it was at the last progress: a frontier
receding down a corridor moves its goal ahead of the robot) for ``progress_timeout`` = 30 s
is blacklisted, as is a goal reached while its frontier remains; frontiers with no
reachable goal cell are skipped (listed in ``unreachable``). Exploration is finished when no
reachable, non-blacklisted frontier is left. Plans are refreshed at 1 Hz of simulated time
and when the path becomes blocked (see :class:`pulslam.explore.base.GoalExplorer`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from pulslam.explore.base import GoalExplorer, PlanContext, as_explore_config, register_explorer
from pulslam.explore.config import FrontierConfig, PlannerConfig
from pulslam.explore.costmap import brushfire
from pulslam.types import FloatArray

IntArray = NDArray[np.int64]

# Neighbour offsets (row, col) of the 8- and the 4-neighbourhood; the kernels read them as
# compile-time constants.
_DR8 = np.array([-1, -1, -1, 0, 0, 1, 1, 1], dtype=np.int64)
_DC8 = np.array([-1, 0, 1, -1, 1, -1, 0, 1], dtype=np.int64)
_DR4 = np.array([-1, 1, 0, 0], dtype=np.int64)
_DC4 = np.array([0, 0, -1, 1], dtype=np.int64)


@numba.njit(cache=True, inline="always")
def _neighbour(u: int, dr: int, dc: int, h: int, w: int) -> int:
    """Flat index of the cell ``(dr, dc)`` away from flat cell ``u``, or −1 off the grid."""
    r = u // w + dr
    c = u % w + dc
    if r < 0 or r >= h or c < 0 or c >= w:
        return -1
    return r * w + c


@numba.njit(cache=True)
def _touches(mark: IntArray, g: int, h: int, w: int) -> bool:
    """Whether flat cell ``g`` has a 4-neighbour marked in ``mark``."""
    for m in range(4):
        v = _neighbour(g, _DR4[m], _DC4[m], h, w)
        if v >= 0 and mark[v] != 0:
            return True
    return False


@numba.njit(cache=True)
def _flood(flat: NDArray[np.int8], seed: int, kind: int, mark: IntArray, value: int,
           touch: IntArray, need_touch: bool, queue: IntArray, h: int, w: int) -> int:
    """8-connected BFS from ``seed`` over unmarked cells of state ``kind`` (and, with
    ``need_touch``, 4-adjacent to a cell marked in ``touch``), marking them ``value``;
    returns how many were reached (``queue[:n]`` in BFS order)."""
    mark[seed] = value
    queue[0] = seed
    head = 0
    tail = 1
    while head < tail:
        u = queue[head]
        head += 1
        for k in range(8):
            v = _neighbour(u, _DR8[k], _DC8[k], h, w)
            if v < 0 or flat[v] != kind or mark[v] != 0:
                continue
            if need_touch and not _touches(touch, v, h, w):
                continue
            mark[v] = value
            queue[tail] = v
            tail += 1
    return tail


@numba.njit(cache=True)
def _wfd_kernel(state: NDArray[np.int8], start: int) -> IntArray:
    """Wavefront frontier detection; returns ``(H*W,) int64`` cluster labels (0 = none).

    1. Map wavefront: BFS over free cells (state 0), 8-connected, from ``start``.
    2. In wavefront order, every unknown cell (−1) 4-adjacent to a reached free cell is a
       frontier cell; each one not yet labelled seeds an inner BFS over 8-connected frontier
       cells, giving one label per cluster (labels numbered in wavefront order).
    """
    h, w = state.shape
    n = h * w
    flat = state.ravel()
    reached = np.zeros(n, dtype=np.int64)
    labels = np.zeros(n, dtype=np.int64)
    if flat[start] != 0:
        return labels
    queue = np.empty(n, dtype=np.int64)
    tail = _flood(flat, start, 0, reached, 1, reached, False, queue, h, w)
    fqueue = np.empty(n, dtype=np.int64)
    next_label = 1
    for qi in range(tail):
        u = queue[qi]
        for k in range(4):
            v = _neighbour(u, _DR4[k], _DC4[k], h, w)
            if v >= 0 and flat[v] == -1 and labels[v] == 0:
                _flood(flat, v, -1, labels, next_label, reached, True, fqueue, h, w)
                next_label += 1
    return labels


@dataclass(frozen=True)
class Frontier:
    """One cluster of frontier cells.

    Attributes:
        cells: ``(K, 2) int64`` ``(row, col)`` of the cluster's cells (in the grid detection
            ran on).
        centroid: ``(2,) float64`` world ``(x, y)`` mean of the cell centres.
        size: number of cells.
    """

    cells: IntArray
    centroid: FloatArray
    size: int


def detect_frontiers(
    state: NDArray[np.int8],
    start: IntArray,
    resolution: float,
    origin: FloatArray,
    min_size_cells: int = 1,
) -> list[Frontier]:
    """Frontier clusters reachable through known free space from cell ``start``.

    Args:
        state: ``(H, W) int8`` occupancy (−1 unknown, 0 free, 100 occupied).
        start: ``(row, col)`` where the wavefront starts; when it is not free the nearest
            free cell within 10 cells is used (none → no frontier).
        resolution: metres per cell.
        origin: world ``(x, y)`` of cell (0, 0)'s lower-left corner.
        min_size_cells: clusters with fewer cells are dropped.

    Returns:
        Clusters in wavefront order. The grid is padded by one unknown cell first, so free
        cells on the grid's border border unknown space (the grid only covers what scans
        reached so far).
    """
    padded = np.pad(np.asarray(state, dtype=np.int8), 1, constant_values=-1)
    h, w = padded.shape
    r, c = int(start[0]) + 1, int(start[1]) + 1
    seed = _nearest_free(padded, r, c, 10)
    if seed is None:
        return []
    labels = _wfd_kernel(padded, seed[0] * w + seed[1]).reshape(h, w)
    return _clusters(labels, resolution, np.asarray(origin, dtype=np.float64), min_size_cells)


def _nearest_free(state: NDArray[np.int8], r: int, c: int, k: int) -> tuple[int, int] | None:
    h, w = state.shape
    if 0 <= r < h and 0 <= c < w and state[r, c] == 0:
        return r, c
    r0, r1, c0, c1 = max(r - k, 0), min(r + k + 1, h), max(c - k, 0), min(c + k + 1, w)
    if r0 >= r1 or c0 >= c1:
        return None
    rr, cc = np.nonzero(state[r0:r1, c0:c1] == 0)
    if len(rr) == 0:
        return None
    i = int(np.argmin((rr + r0 - r) ** 2 + (cc + c0 - c) ** 2))
    return int(rr[i] + r0), int(cc[i] + c0)


def _clusters(
    labels_padded: IntArray, resolution: float, origin: FloatArray, min_size: int
) -> list[Frontier]:
    labels = labels_padded[1:-1, 1:-1].copy()
    n = int(labels_padded.max())
    if n == 0:
        return []
    # Frontier cells of the padding ring lie just outside the grid (free space reaching the
    # grid's edge, e.g. rays ending at their maximum range on the last cell): each is moved
    # onto the edge cell next to it, so that frontier is kept rather than dropped.
    for edge, ring in ((labels[0, :], labels_padded[0, 1:-1]),
                       (labels[-1, :], labels_padded[-1, 1:-1]),
                       (labels[:, 0], labels_padded[1:-1, 0]),
                       (labels[:, -1], labels_padded[1:-1, -1])):
        np.copyto(edge, ring, where=(ring > 0) & (edge == 0))
    flat = labels.ravel()
    nz = np.flatnonzero(flat)
    order = nz[np.argsort(flat[nz], kind="stable")]
    sorted_labels = flat[order]
    starts = np.searchsorted(sorted_labels, np.arange(1, n + 2))
    out: list[Frontier] = []
    w = labels.shape[1]
    for lab in range(1, n + 1):
        idx = order[starts[lab - 1] : starts[lab]]
        if len(idx) < max(min_size, 1):
            continue
        cells = np.stack((idx // w, idx % w), axis=1).astype(np.int64)
        xy = origin + (cells[:, ::-1] + 0.5) * resolution
        out.append(Frontier(cells=cells, centroid=xy.mean(axis=0), size=len(idx)))
    return out


def frontier_mask_reference(state: NDArray[np.int8], start: IntArray) -> NDArray[np.bool_]:
    """Frontier cells by whole-image operations (for checking the WFD kernel).

    Free cells 8-connected to ``start`` (``scipy.ndimage.label``), then unknown cells with a
    4-neighbour among them, on the grid padded by one unknown cell; frontier cells of the
    padding are moved onto the edge cells next to them (as :func:`detect_frontiers` does).
    """
    padded = np.pad(np.asarray(state), 1, constant_values=-1)
    free = padded == 0
    lab, _ = ndimage.label(free, structure=np.ones((3, 3), dtype=int))
    r, c = int(start[0]) + 1, int(start[1]) + 1
    if not free[r, c]:
        return np.zeros(state.shape, dtype=bool)
    reached = lab == lab[r, c]
    cross = ndimage.generate_binary_structure(2, 1)
    near = ndimage.binary_dilation(reached, structure=cross) & (padded == -1)
    mask = near[1:-1, 1:-1].copy()
    mask[0, :] |= near[0, 1:-1]
    mask[-1, :] |= near[-1, 1:-1]
    mask[:, 0] |= near[1:-1, 0]
    mask[:, -1] |= near[1:-1, -1]
    return mask


def frontier_goals(
    frontiers: list[Frontier],
    distance: FloatArray,
    traversable: NDArray[np.bool_],
    resolution: float,
    search_radius: float,
    slack: float = 0.1,
) -> list[tuple[Frontier, IntArray, float]]:
    """For each frontier, a reachable goal cell next to it and its path distance.

    The goal is the reachable traversable cell closest to the cluster (within
    ``search_radius``); among cells at most ``slack`` metres farther from the cluster than
    that, the one nearest along paths from the robot. Being next to the frontier lets the
    robot see past walls' edges it would otherwise stop short of.

    Args:
        frontiers: clusters from :func:`detect_frontiers` (cells in the same grid).
        distance: ``(H, W)`` path distance from the robot in metres (``inf`` unreachable).
        traversable: ``(H, W) bool`` costmap cells the robot may occupy.
        resolution: metres per cell.
        search_radius: metres around the cluster's cells.
        slack: metres of extra distance from the cluster tolerated to shorten the path.

    Returns:
        ``(frontier, goal_cell, path_distance_m)`` for the frontiers that have one, in the
        order of ``frontiers``.
    """
    if not frontiers:
        return []
    h, w = distance.shape
    label = np.zeros((h, w), dtype=np.int64)
    for i, f in enumerate(frontiers, start=1):
        label[f.cells[:, 0], f.cells[:, 1]] = i
    edt, src = brushfire(label > 0, search_radius / resolution)
    edt = edt * resolution
    near = (edt <= search_radius) & traversable & np.isfinite(distance)
    rr, cc = np.nonzero(near)
    out: list[tuple[Frontier, IntArray, float]] = []
    if len(rr) == 0:
        return out
    owner = label.ravel()[src[rr, cc]]
    e = edt[rr, cc]
    d = distance[rr, cc]
    best_e = np.full(len(frontiers) + 1, np.inf)
    np.minimum.at(best_e, owner, e)
    ok = e <= best_e[owner] + slack + 1e-9
    rr, cc, owner, d = rr[ok], cc[ok], owner[ok], d[ok]
    order = np.lexsort((d, owner))
    owner_sorted = owner[order]
    first = np.ones(len(order), dtype=bool)
    first[1:] = owner_sorted[1:] != owner_sorted[:-1]
    for j in order[first]:
        f = frontiers[int(owner[j]) - 1]
        out.append((f, np.array([rr[j], cc[j]], dtype=np.int64), float(d[j])))
    return out


def frontier_cost(
    distance: float, size_cells: int, resolution: float, potential_scale: float,
    gain_scale: float,
) -> float:
    """explore_lite's ``frontierCost`` with path distance (metres) instead of straight-line."""
    return potential_scale * distance * resolution - gain_scale * size_cells * resolution


class FrontierExplorer(GoalExplorer):
    """Frontier exploration (WFD detection, explore_lite goal cost, blacklisting).

    Args:
        config: frontier settings (defaults: explore_lite's).
        planner: costmap / A* / follower settings.
    """

    def __init__(
        self, config: FrontierConfig | None = None, planner: PlannerConfig | None = None
    ) -> None:
        self.frontier_config = config or FrontierConfig()
        cfg = self.frontier_config
        super().__init__(
            planner or PlannerConfig(),
            progress_timeout=cfg.progress_timeout,
            progress_epsilon=cfg.progress_epsilon,
            blacklist_radius=cfg.blacklist_radius,
            same_goal_radius=cfg.same_goal_radius,
        )
        self.frontiers: list[Frontier] = []
        self.unreachable: list[FloatArray] = []

    def on_reset(self, run: Any) -> None:
        """Forget the frontiers of the previous episode."""
        self.frontiers = []
        self.unreachable = []

    @classmethod
    def from_config(cls, config: Any = None, seed: int | None = None) -> FrontierExplorer:
        """Build from a :class:`PulslamConfig`, :class:`ExploreConfig` or ``None``."""
        ec = as_explore_config(config)
        return cls(ec.frontier, ec.planner)

    def choose_goals(self, ctx: PlanContext) -> list[tuple[IntArray, float]]:
        """Frontier goal cells, cheapest first, with their path distances (metres)."""
        cfg = self.frontier_config
        res = ctx.costmap.resolution
        min_cells = int(np.ceil(cfg.min_frontier_size / res - 1e-9))
        self.frontiers = detect_frontiers(
            ctx.state, ctx.robot_cell, res, ctx.costmap.origin, min_cells
        )
        goals = frontier_goals(
            self.frontiers, ctx.field.distance, ctx.costmap.traversable, res,
            cfg.goal_search_radius,
        )
        # Frontiers with no reachable goal cell (e.g. seen through a gap the inflated robot
        # cannot pass) are skipped at this decision and recorded.
        reachable = {id(f) for f, _, _ in goals}
        self.unreachable = [f.centroid for f in self.frontiers if id(f) not in reachable]
        scored = [
            (frontier_cost(d, f.size, res, cfg.potential_scale, cfg.gain_scale), i, cell, d)
            for i, (f, cell, d) in enumerate(goals)
        ]
        scored.sort(key=lambda t: (t[0], t[1]))
        return [(cell, d) for _, _, cell, d in scored]


@register_explorer("frontier")
def make_frontier_explorer(
    config: Any = None, seed: int | None = None, **_: Any
) -> FrontierExplorer:
    """Registry factory of ``frontier``."""
    return FrontierExplorer.from_config(config, seed)

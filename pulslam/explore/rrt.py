"""RRT exploration after Umari & Mukhopadhyay (IROS 2017), the ROS ``rrt_exploration`` package.

Pipeline, as in the package (detectors → filter → assigner), on the SLAM map:

* **Detectors.** A *local* RRT rooted at the robot (growth step ``eta`` = 1 m) and a *global*
  RRT rooted at the start (``Geta`` = 15 m) grow at ``rate`` = 100 iterations per simulated
  second each, sampling uniformly over the current grid's bounds (the grid grows, so the
  bounds are re-read). A sample is steered from its nearest node by at most ``eta``; the edge
  is walked on the grid: an occupied cell discards it (obstacles win, as in the package's
  ``ObstacleFree``); an unknown cell (or leaving the grid) makes it a frontier detection;
  otherwise the new node joins the tree. The local tree is reset to the robot's position
  after each of its detections; the global one never is (capped at ``max_global_nodes``).
* **Filter** (1 Hz): the previous centroids and the new detections are clustered by mean
  shift (flat kernel, bandwidth 0.3 m); a centroid is dropped when it lies in the costmap's
  lethal inflation, when its information gain (unknown area within ``info_radius`` = 1 m)
  is below ``info_threshold``, or when no reachable costmap cell lies within
  ``goal_search_radius`` of it.
* **Assigner**: revenue = ``info_multiplier`` (3) · information gain − distance (Euclidean
  from the robot, as the package computes it); information gain is multiplied by
  ``hysteresis_gain`` (2) for centroids within ``hysteresis_radius`` (3 m) of the robot and,
  while the robot is busy with a target, of that target (the package's busy-robot rule). The
  robot is sent (A* path, pure pursuit) to the reachable cell nearest the best centroid;
  goals are blacklisted after 30 s without progress (see :class:`GoalExplorer`).
* **End**: when no centroid survives the filter for ``finish_after`` seconds.

Documented deviations from the package: (1) a detection is placed where the edge first
enters unknown space, not at the steered end point, which with ``Geta`` = 15 m could lie far
outside the building; (2) information gain counts only unknown cells in line of sight from
the point (rays stopped by occupied cells), so unknown space behind known walls (outside the
building, inside furniture) does not keep points alive forever; the package instead relies on
a user-drawn exploration rectangle.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from pulslam.explore.base import GoalExplorer, PlanContext, as_explore_config, register_explorer
from pulslam.explore.config import PlannerConfig, RRTConfig
from pulslam.explore.costmap import disk_offsets
from pulslam.types import FloatArray

IntArray = NDArray[np.int64]


@numba.njit(cache=True)
def _edge_status(
    x0: float, y0: float, x1: float, y1: float, state: NDArray[np.int8], res: float,
    ox: float, oy: float,
) -> tuple[int, float, float]:
    """Walk the segment every 0.25 cell: ``(0, ·)`` obstacle, ``(−1, x, y)`` first unknown
    point, ``(1, ·)`` all free. Leaving the grid counts as unknown."""
    h, w = state.shape
    length = math.hypot(x1 - x0, y1 - y0)
    n = max(int(math.ceil(length / (0.25 * res))), 1)  # noqa: RUF046 (numba typing)
    unknown = False
    ux = 0.0
    uy = 0.0
    for i in range(n + 1):
        t = i / n
        x = x0 + t * (x1 - x0)
        y = y0 + t * (y1 - y0)
        c = int(math.floor((x - ox) / res))  # noqa: RUF046 (numba typing)
        r = int(math.floor((y - oy) / res))  # noqa: RUF046 (numba typing)
        if r < 0 or r >= h or c < 0 or c >= w:
            unknown = True
            ux, uy = x, y
            break
        v = state[r, c]
        if v >= 50:
            return 0, 0.0, 0.0
        if v < 0:
            unknown = True
            ux, uy = x, y
            break
    if unknown:
        return -1, ux, uy
    return 1, 0.0, 0.0


@numba.njit(cache=True)
def _grow_tree(
    nodes: FloatArray,
    n: int,
    samples: FloatArray,
    eta: float,
    state: NDArray[np.int8],
    res: float,
    ox: float,
    oy: float,
    reset_on_frontier: bool,
    root_x: float,
    root_y: float,
    detections: FloatArray,
) -> tuple[int, int]:
    """Grow an RRT by one iteration per sample; returns ``(nodes used, detections)``.

    ``nodes``: ``(cap, 2)`` world positions, the first ``n`` in use. ``detections``:
    ``(len(samples), 2)`` output buffer of frontier points.
    """
    cap = nodes.shape[0]
    nd = 0
    for k in range(samples.shape[0]):
        sx = samples[k, 0]
        sy = samples[k, 1]
        best = 0
        bd = np.inf
        for i in range(n):
            dx = nodes[i, 0] - sx
            dy = nodes[i, 1] - sy
            d = dx * dx + dy * dy
            if d < bd:
                bd = d
                best = i
        nx = nodes[best, 0]
        ny = nodes[best, 1]
        d = math.sqrt(bd)
        if d > eta:
            qx = nx + eta * (sx - nx) / d
            qy = ny + eta * (sy - ny) / d
        else:
            qx = sx
            qy = sy
        status, fx, fy = _edge_status(nx, ny, qx, qy, state, res, ox, oy)
        if status == -1:
            detections[nd, 0] = fx
            detections[nd, 1] = fy
            nd += 1
            if reset_on_frontier:
                nodes[0, 0] = root_x
                nodes[0, 1] = root_y
                n = 1
        elif status == 1 and n < cap:
            nodes[n, 0] = qx
            nodes[n, 1] = qy
            n += 1
    return n, nd


@numba.njit(cache=True)
def _visible_unknown(
    state: NDArray[np.int8], rows: IntArray, cols: IntArray, offsets: IntArray
) -> IntArray:
    """Unknown cells within the disk ``offsets`` of each ``(row, col)`` seen from its centre.

    A cell counts when the straight line from the centre to it crosses no occupied cell;
    cells outside the grid count as unknown only when in line of sight too.
    """
    h, w = state.shape
    out = np.zeros(rows.shape[0], dtype=np.int64)
    for p in range(rows.shape[0]):
        r0 = rows[p]
        c0 = cols[p]
        count = 0
        for k in range(offsets.shape[0]):
            dr = offsets[k, 0]
            dc = offsets[k, 1]
            r = r0 + dr
            c = c0 + dc
            if 0 <= r < h and 0 <= c < w and state[r, c] != -1:
                continue
            steps = max(abs(dr), abs(dc)) * 2
            visible = True
            for s in range(1, steps):
                t = s / steps
                rr = int(math.floor(r0 + 0.5 + t * dr))  # noqa: RUF046 (numba typing)
                cc = int(math.floor(c0 + 0.5 + t * dc))  # noqa: RUF046 (numba typing)
                if 0 <= rr < h and 0 <= cc < w and state[rr, cc] >= 50:
                    visible = False
                    break
            if visible:
                count += 1
        out[p] = count
    return out


def information_gain(
    state: NDArray[np.int8], resolution: float, origin: FloatArray, points: FloatArray,
    radius: float,
) -> FloatArray:
    """``(P,)`` m² of unknown cells within ``radius`` of each world point, in line of sight."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) == 0:
        return np.zeros(0)
    cols = np.floor((pts[:, 0] - origin[0]) / resolution).astype(np.int64)
    rows = np.floor((pts[:, 1] - origin[1]) / resolution).astype(np.int64)
    offsets = disk_offsets(radius / resolution)
    return _visible_unknown(state, rows, cols, offsets) * resolution**2


@numba.njit(cache=True)
def _mean_shift_kernel(
    pts: FloatArray, weights: FloatArray, bandwidth: float, max_iter: int
) -> tuple[FloatArray, FloatArray]:
    """Weighted flat-kernel mean shift from every point; returns ``(modes, support)``."""
    n = pts.shape[0]
    modes = pts.copy()
    support = np.zeros(n)
    b2 = bandwidth * bandwidth
    tol = 1e-3 * bandwidth
    for i in range(n):
        mx = modes[i, 0]
        my = modes[i, 1]
        for _ in range(max_iter):
            sx = 0.0
            sy = 0.0
            sw = 0.0
            for j in range(n):
                dx = pts[j, 0] - mx
                dy = pts[j, 1] - my
                if dx * dx + dy * dy <= b2:
                    sx += weights[j] * pts[j, 0]
                    sy += weights[j] * pts[j, 1]
                    sw += weights[j]
            if sw == 0.0:
                break
            nx = sx / sw
            ny = sy / sw
            moved = math.hypot(nx - mx, ny - my)
            mx = nx
            my = ny
            if moved < tol:
                break
        modes[i, 0] = mx
        modes[i, 1] = my
        sw = 0.0
        for j in range(n):
            dx = pts[j, 0] - mx
            dy = pts[j, 1] - my
            if dx * dx + dy * dy <= b2:
                sw += weights[j]
        support[i] = sw
    return modes, support


def mean_shift(
    points: FloatArray, bandwidth: float, max_iter: int = 50, snap: float = 0.0
) -> FloatArray:
    """Flat-kernel mean shift; ``(C, 2)`` cluster centres (modes merged within bandwidth).

    Every (distinct) point seeds a mode that moves to the weighted mean of the points within
    ``bandwidth`` until it moves less than 1e-3·bandwidth; modes closer than ``bandwidth``
    to a better-supported mode are merged (as scikit-learn's ``MeanShift`` does). With
    ``snap`` > 0 the points are first rounded to a ``snap``-metre lattice and duplicates
    become weights (a point moves by at most ``snap``/√2; RRT detections repeat a lot).
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) == 0:
        return np.zeros((0, 2))
    if snap > 0:
        keys = np.round(pts / snap).astype(np.int64)
        uniq, counts = np.unique(keys, axis=0, return_counts=True)
        pts = uniq.astype(np.float64) * snap
        weights = counts.astype(np.float64)
    else:
        weights = np.ones(len(pts))
    modes, support = _mean_shift_kernel(np.ascontiguousarray(pts), weights, bandwidth, max_iter)
    order = np.lexsort((modes[:, 1], modes[:, 0], -support))
    kept: list[FloatArray] = []
    for i in order:
        m = modes[i]
        if not kept or np.min(np.hypot(*(np.asarray(kept) - m).T)) >= bandwidth:
            kept.append(m)
    return np.asarray(kept, dtype=np.float64).reshape(-1, 2)


class RRTExplorer(GoalExplorer):
    """Multiple-RRT exploration (local + global detector, filter, revenue assigner).

    Args:
        config: RRT settings (defaults: rrt_exploration's).
        planner: costmap / A* / follower settings.
        seed: seed of the sampling generator (``numpy.random.default_rng``).
    """

    def __init__(
        self,
        config: RRTConfig | None = None,
        planner: PlannerConfig | None = None,
        seed: int | None = None,
    ) -> None:
        self.rrt_config = config or RRTConfig()
        cfg = self.rrt_config
        super().__init__(
            planner or PlannerConfig(),
            progress_timeout=cfg.progress_timeout,
            blacklist_radius=cfg.blacklist_radius,
        )
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        self._init_trees(np.zeros(2))

    def _init_trees(self, xy: FloatArray) -> None:
        cap = self.rrt_config.max_global_nodes
        self.global_nodes = np.zeros((cap, 2))
        self.global_nodes[0] = xy
        self.n_global = 1
        self.local_nodes = np.zeros((cap, 2))
        self.local_nodes[0] = xy
        self.n_local = 1
        self.detections: list[FloatArray] = []
        self.centroids = np.zeros((0, 2))
        self._empty_since: float | None = None
        self.target: FloatArray | None = None
        self._candidates: list[tuple[IntArray, FloatArray]] = []
        self._grown_until = 0.0
        self._iter_debt = 0.0

    def on_reset(self, run: Any) -> None:
        """Reseed the sampler (same seed → same episode) and root both trees at the start."""
        self.rng = np.random.default_rng(self.seed)
        self._init_trees(np.asarray(run.estimate.pose[:2], dtype=np.float64))
        self._grown_until = float(run.time)

    def on_step(self, run: Any) -> None:
        """Grow both trees by ``rate`` iterations per simulated second elapsed."""
        t = float(run.time)
        self._iter_debt += (t - self._grown_until) * self.rrt_config.rate
        self._grown_until = t
        k = int(self._iter_debt)
        if k <= 0:
            return
        self._iter_debt -= k
        grid = run.grid
        self.grow(grid.state(), float(grid.resolution), np.asarray(grid.origin),
                  np.asarray(run.estimate.pose, dtype=np.float64), k)

    def grow(
        self, state: NDArray[np.int8], res: float, origin: FloatArray, pose: FloatArray, k: int
    ) -> None:
        """``k`` iterations of each tree on a grid state; detections are queued."""
        ox, oy = float(origin[0]), float(origin[1])
        h, w = state.shape
        lo = np.array([ox, oy])
        span = np.array([w * res, h * res])
        cfg = self.rrt_config
        for is_local in (True, False):
            samples = lo + self.rng.random((k, 2)) * span
            buf = np.zeros((k, 2))
            if is_local:
                self.n_local, nd = _grow_tree(
                    self.local_nodes, self.n_local, samples, cfg.eta, state, res, ox, oy,
                    True, pose[0], pose[1], buf,
                )
            else:
                self.n_global, nd = _grow_tree(
                    self.global_nodes, self.n_global, samples, cfg.global_eta, state, res,
                    ox, oy, False, 0.0, 0.0, buf,
                )
            self.detections.extend(buf[:nd])

    def _filter(self, ctx: PlanContext) -> tuple[FloatArray, FloatArray, list[IntArray]]:
        cfg = self.rrt_config
        cm = ctx.costmap
        pts = np.vstack([self.centroids, *self.detections]) if self.detections else self.centroids
        self.detections = []
        cents = mean_shift(pts, cfg.bandwidth, snap=0.5 * cm.resolution)
        if len(cents) == 0:
            self.centroids = cents
            return cents, np.zeros(0), []
        rc = cm.world_to_cell(cents)
        h, w = cm.shape
        inside = (rc[:, 0] >= 0) & (rc[:, 0] < h) & (rc[:, 1] >= 0) & (rc[:, 1] < w)
        keep = np.ones(len(cents), dtype=bool)
        infl = self.inflation_radius
        for i in np.nonzero(inside)[0]:
            if cm.obstacle_distance[rc[i, 0], rc[i, 1]] <= infl:
                keep[i] = False
        gain = information_gain(ctx.state, cm.resolution, cm.origin, cents, cfg.info_radius)
        keep &= gain >= cfg.info_threshold
        goals: list[IntArray] = []
        dist = ctx.field.distance
        k = int(np.ceil(cfg.goal_search_radius / cm.resolution))
        for i in np.nonzero(keep)[0]:
            r, c = int(rc[i, 0]), int(rc[i, 1])
            r0, r1 = max(r - k, 0), min(r + k + 1, h)
            c0, c1 = max(c - k, 0), min(c + k + 1, w)
            goal = None
            if r0 < r1 and c0 < c1:
                win = np.isfinite(dist[r0:r1, c0:c1])
                rr, cc = np.nonzero(win)
                if len(rr):
                    d2 = (rr + r0 - r) ** 2 + (cc + c0 - c) ** 2
                    j = int(np.argmin(d2))
                    if d2[j] <= k * k:
                        goal = np.array([rr[j] + r0, cc[j] + c0], dtype=np.int64)
            if goal is None:
                keep[i] = False
            else:
                goals.append(goal)
        self.centroids = cents[keep]
        return self.centroids, gain[keep], goals

    def choose_goals(self, ctx: PlanContext) -> list[tuple[IntArray, float]]:
        """Filter the detections, then rank the centroids by revenue (best first).

        As the package's assigner: gain × ``hysteresis_gain`` for centroids within
        ``hysteresis_radius`` of the robot, and, while the robot is busy with a target, for
        centroids within ``hysteresis_radius`` of that target (so it does not flip between
        far targets of similar revenue).
        """
        cfg = self.rrt_config
        cents, gain, goals = self._filter(ctx)
        self._candidates = [(goals[i], cents[i]) for i in range(len(cents))]
        if len(cents) == 0:
            return []
        d = np.hypot(cents[:, 0] - ctx.pose[0], cents[:, 1] - ctx.pose[1])
        boost = d <= cfg.hysteresis_radius
        if self.goal is not None and self.target is not None:
            near_target = np.hypot(*(cents - self.target).T) < cfg.hysteresis_radius
            boost |= near_target
        g = np.where(boost, gain * cfg.hysteresis_gain, gain)
        revenue = cfg.info_multiplier * g - d
        order = np.argsort(-revenue, kind="stable")
        return [
            (goals[i], float(ctx.field.distance[goals[i][0], goals[i][1]])) for i in order
        ]

    def finished_when_empty(self, ctx: PlanContext) -> bool:
        """Finish only after ``finish_after`` s with no surviving point."""
        if self._empty_since is None:
            self._empty_since = ctx.time
        return ctx.time - self._empty_since >= self.rrt_config.finish_after

    def on_goal_found(self, ctx: PlanContext) -> None:
        """A goal survived: restart the finish timer and remember the assigned centroid."""
        self._empty_since = None
        if self.goal is not None:
            for cell, centroid in self._candidates:
                if np.allclose(ctx.costmap.cell_to_world(cell), self.goal):
                    self.target = centroid.copy()
                    break


@register_explorer("rrt")
def make_rrt_explorer(config: Any = None, seed: int | None = None, **_: Any) -> RRTExplorer:
    """Registry factory of ``rrt``."""
    ec = as_explore_config(config)
    return RRTExplorer(ec.rrt, ec.planner, seed=seed)

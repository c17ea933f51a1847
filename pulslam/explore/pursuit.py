"""Following a plan: line-of-sight smoothing, pure pursuit, the forward-blocked check.

* :func:`smooth_path` shortcuts an A* cell path by line of sight without entering cells
  costlier than those it replaces (so it keeps the path's clearance).
* :class:`PurePursuit` follows a world-frame path with the RL agent's limits (v ≤ 0.2 m/s,
  |ω| ≤ ``max_angular_speed``), rotating in place when the heading error is large.
* :func:`scan_blocks_forward` tells the explorers to stop when a return is just ahead.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numba
import numpy as np

from pulslam.errors import InvalidArgumentError
from pulslam.explore.config import PlannerConfig
from pulslam.explore.costmap import Costmap, IntArray
from pulslam.types import FloatArray, wrap_angle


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

    max_linear_speed: float
    max_angular_speed: float
    lookahead: float
    goal_tolerance: float
    rotate_threshold: float
    heading_gain: float = 2.0
    _path: FloatArray = field(default_factory=lambda: np.zeros((0, 2)), repr=False)
    _progress: int = field(default=0, repr=False)

    @classmethod
    def from_config(cls, planner: PlannerConfig) -> PurePursuit:
        """The follower of the planner settings (speed limits, look-ahead, tolerances)."""
        return cls(
            max_linear_speed=planner.max_linear_speed,
            max_angular_speed=planner.max_angular_speed,
            lookahead=planner.lookahead,
            goal_tolerance=planner.goal_tolerance,
            rotate_threshold=planner.rotate_threshold,
        )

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

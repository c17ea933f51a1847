"""Where the nearest reachable unexplored space lies, seen from the SLAM estimate alone.

:class:`FrontierGuide` runs the frontier explorer's goal machinery (WFD frontier detection on
the SLAM grid, explore_lite's goal cost, Dijkstra over the inflated costmap, blacklisting of
goals that make no progress) beside a learned agent, without driving the robot: it only says
*where* the shortest collision-free path to the chosen frontier goes. A map-aware
observation (``env.observation = "frontier"``) gives the policy that direction; LSD's
``reference = "frontier"`` judges progress against it and ends the episode as
``"explored"`` when no reachable frontier is left.

It reads only what a real robot has — the SLAM grid and pose estimate, never the world's
ground truth — so the same guide works in the simulator, on logs and over ROS.

Per step (:meth:`FrontierGuide.update`):

- ``bearing``: angle (rad, robot frame, counter-clockwise positive, in (−π, π]) from the
  estimated heading to the path point ``lookahead`` metres ahead of the robot's projection
  on the path;
- ``distance``: metres left along the path to the goal;
- ``goal_id``: increments whenever the guide switches to another goal;
- ``finished``: no reachable frontier is left (the frontier explorer would stop).

Unlike the frontier explorer, the guide never drops a goal for lack of progress (the
driver's failure must not read as "explored"); LSD's frontier reference judges progress.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pulslam.types import wrap_angle


@dataclass(frozen=True)
class GuideState:
    """What :class:`FrontierGuide` says about one step (see the module notes)."""

    bearing: float
    distance: float
    has_goal: bool
    finished: bool
    goal_id: int


def coarse_state(state: NDArray[np.int8], factor: int) -> NDArray[np.int8]:
    """``state`` (−1 unknown, 0 free, 100 occupied) pooled over ``factor × factor`` blocks:
    occupied if any cell is, else free if any cell is, else unknown (the raster is padded
    with unknown cells to a multiple of ``factor``)."""
    if factor == 1:
        return state
    h, w = state.shape
    ph, pw = -h % factor, -w % factor
    padded = np.pad(state, ((0, ph), (0, pw)), constant_values=-1)
    # One strided view per offset inside a block: elementwise ORs over factor² views are
    # an order of magnitude faster than numpy's reduction over the block axes.
    free = np.zeros((padded.shape[0] // factor, padded.shape[1] // factor), dtype=bool)
    occupied = np.zeros_like(free)
    for dr in range(factor):
        for dc in range(factor):
            view = padded[dr::factor, dc::factor]
            free |= view == 0
            occupied |= view >= 50
    out = np.full(free.shape, -1, dtype=np.int8)
    out[free] = 0
    out[occupied] = 100
    return out


def known_window(state: NDArray[np.int8], margin: int) -> tuple[int, int, int, int]:
    """``(r0, r1, c0, c1)``: the bounding box of the known cells, grown by ``margin`` cells
    and clipped to the raster (the whole raster when nothing is known)."""
    known = state >= 0
    rows = np.flatnonzero(known.any(axis=1))
    cols = np.flatnonzero(known.any(axis=0))
    h, w = state.shape
    if len(rows) == 0:
        return 0, h, 0, w
    return (max(int(rows[0]) - margin, 0), min(int(rows[-1]) + margin + 1, h),
            max(int(cols[0]) - margin, 0), min(int(cols[-1]) + margin + 1, w))


class FrontierGuide:
    """The frontier explorer's goal choice, as guidance for another driver.

    Decisions (every ``replan_period`` of the planner config, and at once when the goal is
    reached or no path is known) run the frontier explorer's :meth:`decide_on` on the SLAM
    grid cropped to its known part and pooled ``pool`` × ``pool`` (coarser cells make the
    costmap and Dijkstra ``pool²`` times cheaper; a 0.7 m door stays several cells wide).

    Args:
        explore_config: the ``explore`` section of the config (frontier goal cost, planner
            inflation, replanning period, blacklisting); the same settings the frontier
            explorer uses.
        lookahead: metres along the path to the point whose bearing is reported.
        pool: grid cells pooled into one planning cell.
    """

    def __init__(self, explore_config: Any, lookahead: float = 0.6, pool: int = 2) -> None:
        from pulslam.explore.frontier import FrontierExplorer

        self._explorer = FrontierExplorer.from_config(explore_config)
        # The frontier explorer drops a goal it has not got closer to for progress_timeout
        # seconds, because its own path follower may fail. Here another driver moves the
        # robot: a driver that stops making progress would otherwise have every frontier
        # dropped in turn, until the guide reports "no frontier left" on a map that is far
        # from complete. The guide keeps its goal; LSD's frontier reference judges the lack
        # of progress instead. (A goal reached and still proposed is dropped, as before: it
        # cannot be explored from there.)
        self._explorer.progress_timeout = math.inf
        self.lookahead = float(lookahead)
        self.pool = int(pool)
        self.replan_period = float(self._explorer.planner.replan_period)
        self._tolerance = float(self._explorer.planner.goal_tolerance)
        self._clear()

    def _clear(self) -> None:
        self._goal: np.ndarray | None = None
        self._path = np.zeros((0, 2))
        self._progress = 0
        self._next_plan = -np.inf
        self._goal_id = 0
        self.finished = False
        self.state = GuideState(0.0, 0.0, False, False, 0)

    def reset(self, run: Any) -> GuideState:
        """Forget goals and blacklist; take the first decision on ``run``'s reset map."""
        self._explorer.reset(run)
        self._clear()
        return self.update(run)

    def _decide(self, grid: Any, pose: np.ndarray, t: float) -> None:
        from pulslam.errors import InvalidArgumentError

        state = grid.state()
        margin = 2 * self.pool
        r0, r1, c0, c1 = known_window(state, margin)
        res = float(grid.resolution)
        origin = np.asarray(grid.origin, dtype=np.float64) + np.array([c0, r0]) * res
        planning = coarse_state(state[r0:r1, c0:c1], self.pool)
        try:
            outcome = self._explorer.decide_on(planning, res * self.pool, origin, pose, t)
        except InvalidArgumentError:  # no traversable cell near the estimate
            outcome = "stuck"
        self._next_plan = t + self.replan_period
        if outcome == "finished":
            self.finished = True
        elif outcome == "ok":
            goal = np.asarray(self._explorer.goal, dtype=np.float64)
            if self._goal is None or float(np.hypot(*(goal - self._goal))) > 1e-9:
                self._goal_id += 1
            self._goal = goal
            self._path = np.asarray(self._explorer.follower.path, dtype=np.float64)
            self._progress = 0
        # "wait" / "stuck": keep following the last path, if any

    def update(self, run: Any) -> GuideState:
        """Advance the guide to ``run``'s latest step (deciding again when due)."""
        pose = np.asarray(run.estimate.pose, dtype=np.float64)
        t = float(run.time)
        if not self.finished:
            reached = self._goal is not None and float(
                np.hypot(*(self._goal - pose[:2]))) <= self._tolerance
            if reached or len(self._path) == 0 or t >= self._next_plan:
                self._decide(run.grid, pose, t)
        path = self._path
        if self.finished or self._goal is None or len(path) == 0:
            self.state = GuideState(0.0, 0.0, False, self.finished, self._goal_id)
            return self.state
        window = path[self._progress : self._progress + 40]
        d = np.hypot(window[:, 0] - pose[0], window[:, 1] - pose[1])
        self._progress += int(np.argmin(d))
        rest = path[self._progress :]
        steps = np.hypot(np.diff(rest[:, 0]), np.diff(rest[:, 1]))
        along = np.concatenate(([0.0], np.cumsum(steps)))
        ahead = np.nonzero(along >= self.lookahead)[0]
        target = rest[ahead[0]] if len(ahead) else rest[-1]
        bearing = float(wrap_angle(math.atan2(target[1] - pose[1], target[0] - pose[0]) - pose[2]))
        distance = float(np.hypot(*(rest[0] - pose[:2]))) + float(along[-1])
        self.state = GuideState(bearing, distance, True, False, self._goal_id)
        return self.state

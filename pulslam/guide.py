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
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from pulslam.types import wrap_angle


@dataclass(frozen=True)
class GuideState:
    """What :class:`FrontierGuide` says about one step (see the module notes)."""

    bearing: float
    distance: float
    has_goal: bool
    finished: bool
    goal_id: int


class FrontierGuide:
    """The frontier explorer's goal choice, as guidance for another driver.

    Args:
        explore_config: the ``explore`` section of the config (frontier goal cost, planner
            inflation, replanning period, blacklisting); the same settings the frontier
            explorer uses.
        lookahead: metres along the path to the point whose bearing is reported.
    """

    def __init__(self, explore_config: Any, lookahead: float = 0.6) -> None:
        from pulslam.explore.frontier import FrontierExplorer

        self._explorer = FrontierExplorer.from_config(explore_config)
        self.lookahead = float(lookahead)
        self._goal: np.ndarray | None = None
        self._goal_id = 0
        self.finished = False
        self.state = GuideState(0.0, 0.0, False, False, 0)

    def reset(self, run: Any) -> GuideState:
        """Forget goals and blacklist; take the first decision on ``run``'s reset map."""
        self._explorer.reset(run)
        self._goal = None
        self._goal_id = 0
        self.finished = False
        return self.update(run)

    def update(self, run: Any) -> GuideState:
        """Advance the explorer's goal bookkeeping to ``run``'s latest step."""
        if not self.finished and self._explorer.command(run) is None:
            reason = getattr(self._explorer, "termination_reason", None)
            # "stuck" (no traversable cell near the estimate for a long time) is not "done":
            # the map may still hold frontiers, the robot is just wedged somewhere.
            self.finished = reason == "finished"
        goal = self._explorer.goal
        moved = self._goal is None or float(np.hypot(*(goal - self._goal))) > 1e-9 \
            if goal is not None else False
        if goal is not None and moved:
            self._goal_id += 1
        self._goal = None if goal is None else np.array(goal, dtype=np.float64)
        pose = np.asarray(run.estimate.pose, dtype=np.float64)
        follower = self._explorer.follower
        path = follower.path
        if self.finished or goal is None or len(path) == 0:
            self.state = GuideState(0.0, 0.0, False, self.finished, self._goal_id)
            return self.state
        rest = path[follower.progress_index :]
        steps = np.hypot(np.diff(rest[:, 0]), np.diff(rest[:, 1])) if len(rest) > 1 else np.zeros(0)
        to_first = float(np.hypot(*(rest[0] - pose[:2])))
        along = np.concatenate(([0.0], np.cumsum(steps)))
        ahead = np.nonzero(along >= self.lookahead)[0]
        target = rest[ahead[0]] if len(ahead) else rest[-1]
        bearing = float(wrap_angle(math.atan2(target[1] - pose[1], target[0] - pose[0]) - pose[2]))
        self.state = GuideState(bearing, to_first + float(along[-1]), True, False, self._goal_id)
        return self.state

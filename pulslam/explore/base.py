"""The ``Explorer`` protocol, the explorer registry and the goal-seeking base class.

An explorer drives an :class:`pulslam.run.ExplorationRun` one step at a time:
``reset(run)`` once per episode, then ``command(run) -> (v, ω)`` every step, or ``None``
when the method declares exploration finished. An explorer may set the attribute
``termination_reason`` (a short string) before returning ``None``; the episode loop
(:func:`pulslam.explore.runner.run_episode`) reports it, ``"finished"`` when absent.

Explorers act only on what the robot knows: ``run.grid`` (the SLAM map), ``run.estimate``
(the SLAM pose) and the latest lidar scan; never the true pose or the world raster. The one
exception is ``oracle`` (:mod:`pulslam.explore.oracle`), a true-map reference that bounds
the others, not a method.

Names are registered with :func:`register_explorer` (duplicates refused) and built with
:func:`make_explorer`; ``frontier``, ``rrt`` and ``oracle`` live in this package, ``policy`` (the
RL agent) in :mod:`pulslam.explore.policy`.
"""

from __future__ import annotations

import importlib
import importlib.util
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from pulslam.errors import (
    InvalidArgumentError,
    UnknownNameError,
)
from pulslam.explore.config import ExploreConfig, PlannerConfig
from pulslam.explore.costmap import (
    Costmap,
    build_costmap,
    nearest_traversable,
    path_hits_obstacle,
)
from pulslam.explore.pursuit import PurePursuit, scan_blocks_forward, smooth_path
from pulslam.explore.search import DistanceField, dijkstra_field
from pulslam.types import FloatArray

IntArray = NDArray[np.int64]


@runtime_checkable
class Explorer(Protocol):
    """An exploration method stepping an ``ExplorationRun`` with velocity commands."""

    def reset(self, run: Any) -> None:
        """Prepare for a new episode on ``run`` (already reset)."""
        ...

    def command(self, run: Any) -> tuple[float, float] | None:
        """``(v [m/s], ω [rad/s])`` for the next step, or ``None`` when finished."""
        ...


ExplorerFactory = Callable[..., Explorer]

# Registry of explorer factories, filled by ``@register_explorer`` when the modules that
# define them are imported; a constant mapping of names to factories, not run state.
_EXPLORERS: dict[str, ExplorerFactory] = {}

# Built-in names and the module registering each (imported on first use, so building a
# frontier explorer does not import torch for the policy).
_BUILTIN_MODULES = {
    "frontier": "pulslam.explore.frontier",
    "rrt": "pulslam.explore.rrt",
    "policy": "pulslam.explore.policy",
    "oracle": "pulslam.explore.oracle",
}


def register_explorer(name: str) -> Callable[[ExplorerFactory], ExplorerFactory]:
    """Decorator registering ``factory(config=None, seed=None, **kwargs)`` as ``name``.

    Raises:
        DuplicateNameError: ``name`` is already registered.
    """
    from pulslam.plugins import registering

    return registering(_EXPLORERS, name, "explorer")  # type: ignore[no-any-return]


def _import_builtin(module: str) -> None:
    if importlib.util.find_spec(module) is not None:
        importlib.import_module(module)


def _ensure_builtin() -> None:
    for module in _BUILTIN_MODULES.values():
        _import_builtin(module)


def explorer_names() -> list[str]:
    """Built-in and registered explorer names and installed plugins' names, sorted."""
    from pulslam.plugins import plugin_names

    _ensure_builtin()
    return sorted(set(_EXPLORERS) | set(plugin_names("explorers")))


def make_explorer(
    name: str, config: Any = None, seed: int | None = None, **kwargs: Any
) -> Explorer:
    """Build the explorer registered as ``name``.

    ``name`` is looked up among the built-in and ``@register_explorer`` names, then among the
    installed plugins (entry-point group ``pulslam.explorers``, :mod:`pulslam.plugins`).

    Args:
        name: ``frontier``, ``rrt``, ``policy``, another registered name or a plugin's name.
        config: a :class:`pulslam.config.PulslamConfig`, an :class:`ExploreConfig` or
            ``None`` (defaults); handed to the factory as given.
        seed: seed of the explorer's own random generator (RRT sampling).
        **kwargs: passed to the factory.

    Raises:
        UnknownNameError: ``name`` is not registered (the message lists the known names).
        PluginError: the plugin declaring ``name`` cannot be imported.
    """
    if name not in _EXPLORERS and name in _BUILTIN_MODULES:
        _import_builtin(_BUILTIN_MODULES[name])
    factory = _EXPLORERS.get(name) or _plugin_explorer(name)
    if factory is None:
        from pulslam.plugins import known_names_message

        _ensure_builtin()
        raise UnknownNameError(f"unknown exploration method {name!r}; "
                               f"{known_names_message('explorers', list(_EXPLORERS))}")
    return factory(config=config, seed=seed, **kwargs)


def _plugin_explorer(name: str) -> ExplorerFactory | None:
    from pulslam.plugins import plugin_factory

    return plugin_factory(  # type: ignore[no-any-return]
        _EXPLORERS, "explorers", name, "factory(config=None, seed=None, **kwargs)")


def as_explore_config(config: Any) -> ExploreConfig:
    """The :class:`ExploreConfig` inside ``config`` (a root config, itself, or defaults)."""
    if config is None:
        return ExploreConfig()
    if isinstance(config, ExploreConfig):
        return config
    explore = getattr(config, "explore", None)
    if isinstance(explore, ExploreConfig):
        return explore
    raise InvalidArgumentError(
        f"explorer config must be a PulslamConfig, an ExploreConfig or None, got "
        f"{type(config).__name__}"
    )


def latest_scan(run: Any) -> Any:
    """The newest lidar :class:`pulslam.types.Scan` the run holds, or ``None``."""
    report = getattr(run, "last", None)
    return getattr(report, "scan", None)


@dataclass(frozen=True)
class PlanContext:
    """What a goal-seeking explorer knows at a decision.

    Attributes:
        state: ``(H, W) int8`` SLAM grid state (−1 unknown, 0 free, 100 occupied).
        costmap: the inflated costmap built from ``state``.
        field: path distances from ``robot_cell`` over ``costmap``.
        robot_cell: ``(2,) int64`` traversable cell the plans start from (the robot's cell,
            or the nearest traversable one when the estimate lies in the inflation).
        pose: ``(3,)`` SLAM pose estimate ``(x, y, θ)``.
        time: simulated seconds since the episode began.
    """

    state: NDArray[np.int8]
    costmap: Costmap
    field: DistanceField
    robot_cell: IntArray
    pose: FloatArray
    time: float


class GoalExplorer:
    """Shared machinery of the frontier and RRT explorers: pick a goal, plan, follow.

    At every decision (each ``replan_period`` of simulated time, when the goal is reached,
    when the path ahead comes within the inflation radius of a newly mapped obstacle, or
    when the lidar sees an obstacle in the robot's corridor) the explorer builds the costmap
    from the SLAM grid, runs Dijkstra from the robot, asks :meth:`choose_goals` for goal
    cells (best first), and follows the smoothed path to the first goal that is not
    blacklisted. Goals are blacklisted (within ``blacklist_radius``) when the path distance
    to them has not shrunk by ``progress_epsilon`` for ``progress_timeout`` seconds
    (explore_lite's rule), when they are reached and proposed again, or when the robot has
    not moved ``stall_distance`` for ``stall_timeout`` s while following them (a guard against
    goals that alternate, or a lidar veto on a path the map allows). No goal left →
    ``command`` returns ``None`` with ``termination_reason = "finished"``.

    Subclasses implement :meth:`choose_goals` and may override :meth:`on_reset` and
    :meth:`on_step` (called every step, e.g. to grow RRTs).
    """

    def __init__(
        self,
        planner: PlannerConfig,
        progress_timeout: float = 30.0,
        progress_epsilon: float = 0.05,
        blacklist_radius: float = 0.25,
        same_goal_radius: float = 0.5,
    ) -> None:
        self.planner = planner
        self.progress_timeout = float(progress_timeout)
        self.progress_epsilon = float(progress_epsilon)
        self.blacklist_radius = float(blacklist_radius)
        self.same_goal_radius = float(same_goal_radius)
        self.follower = PurePursuit.from_config(planner)
        self._clear()

    # ------------------------------------------------------------------ episode state
    def _clear(self) -> None:
        self.termination_reason: str | None = None
        self.blacklist: list[FloatArray] = []
        self.goal: FloatArray | None = None
        self.path: FloatArray | None = None
        self.decisions = 0
        self.planning_seconds: list[float] = []
        self._reached: list[FloatArray] = []
        self._best_distance = np.inf
        self._last_progress = 0.0
        self._next_plan = -np.inf
        self._stuck_since: float | None = None
        self._anchor: FloatArray | None = None
        self._anchor_time = 0.0
        self.stalls = 0

    def reset(self, run: Any) -> None:
        """Forget goals, blacklist and plans; start a new episode on ``run``."""
        self._clear()
        self.on_reset(run)

    def on_reset(self, run: Any) -> None:
        """Hook for subclasses (called by :meth:`reset`)."""

    def on_step(self, run: Any) -> None:
        """Hook for subclasses, called at the start of every :meth:`command`."""

    def choose_goals(self, ctx: PlanContext) -> list[tuple[IntArray, float]]:
        """Candidate goal cells ``(cell, path_distance_m)``, best first (to override)."""
        raise NotImplementedError

    def control_pose(self, run: Any) -> FloatArray:
        """``(3,)`` pose the explorer plans and steers from: the SLAM estimate."""
        return np.asarray(run.estimate.pose, dtype=np.float64)

    def finished_when_empty(self, ctx: PlanContext) -> bool:
        """Whether no usable goal means the end (``True``) or waiting for more (``False``)."""
        return True

    def on_goal_found(self, ctx: PlanContext) -> None:
        """Hook called when a decision found a goal to follow."""

    @property
    def inflation_radius(self) -> float:
        """Metres: robot radius + margin; cells this close to obstacles are lethal."""
        return self.planner.robot_radius + self.planner.inflation_margin

    # ------------------------------------------------------------------------- helpers
    def is_blacklisted(self, xy: FloatArray) -> bool:
        """Whether world point ``xy`` lies within ``blacklist_radius`` of a blacklisted goal."""
        return any(np.hypot(*(xy - b)) <= self.blacklist_radius for b in self.blacklist)

    def _near(self, xy: FloatArray, points: list[FloatArray], radius: float) -> bool:
        return any(np.hypot(*(xy - p)) <= radius for p in points)

    # -------------------------------------------------------------------------- control
    def command(self, run: Any) -> tuple[float, float] | None:
        """Next ``(v, ω)`` towards the current goal, or ``None`` when exploration is over."""
        self.on_step(run)
        pose = self.control_pose(run)
        t = float(run.time)
        replan = t >= self._next_plan
        if self._stalled(pose, t):
            replan = True
        if not replan and self.path is not None and self._path_blocked(run, pose):
            replan = True
        if replan:
            outcome = self._decide(run, pose, t)
            if outcome != "ok" and not (outcome == "wait" and self.path is not None):
                return self._handle(outcome, t)
            if outcome == "wait":
                # No target survived this decision: keep following the last one (as the
                # package keeps executing its move_base goal).
                self._next_plan = t + self.planner.replan_period
        if self.path is None:
            return (0.0, 0.0)  # waiting for goals (RRT) until the next decision
        cmd = self.follower.command(pose)
        if cmd is None:
            # Goal reached: remember it, the robot is available, choose the next goal now.
            if self.goal is not None:
                self._reached.append(self.goal.copy())
            self.goal = None
            self.path = None
            self.follower.clear()
            outcome = self._decide(run, pose, t)
            if outcome != "ok":
                return self._handle(outcome, t)
            cmd = self.follower.command(pose)
            if cmd is None:
                return (0.0, 0.0)
        v, omega = cmd
        scan = latest_scan(run)
        if v > 0 and scan is not None and scan_blocks_forward(
            np.asarray(scan.ranges), np.asarray(scan.angles), self.planner.robot_radius,
            self.planner.scan_stop_distance + v * 0.2,
        ):
            # The lidar sees something in the way: stop, turn towards the path, replan soon.
            self._next_plan = min(self._next_plan, t + 0.2)
            v = 0.0
        return float(v), float(omega)

    def _stalled(self, pose: FloatArray, t: float) -> bool:
        """Whether the robot, while having a goal, has not moved ``stall_distance`` for
        ``stall_timeout`` s (e.g. goals alternating, or the lidar vetoing a path the map
        allows); then the current goal is blacklisted."""
        if self._anchor is None or self.path is None or (
            np.hypot(*(pose[:2] - self._anchor)) > self.planner.stall_distance
        ):
            self._anchor = pose[:2].copy()
            self._anchor_time = t
            return False
        if t - self._anchor_time < self.planner.stall_timeout:
            return False
        if self.goal is not None:
            self.blacklist.append(self.goal.copy())
        self._drop_goal()
        self.stalls += 1
        self._anchor = pose[:2].copy()
        self._anchor_time = t
        return True

    def _drop_goal(self) -> None:
        self.goal = None
        self.path = None
        self.follower.clear()

    def _handle(self, outcome: str, t: float) -> tuple[float, float] | None:
        if outcome == "finished":
            self.termination_reason = "finished"
            return None
        if outcome == "wait":
            self._next_plan = t + self.planner.replan_period
            return (0.0, 0.0)
        # "stuck": no traversable cell near the estimate; turn in place to gather scans.
        if self._stuck_since is None:
            self._stuck_since = t
        if t - self._stuck_since > self.progress_timeout:
            self.termination_reason = "stuck"
            return None
        self._next_plan = t + self.planner.replan_period
        return (0.0, self.planner.max_angular_speed)

    def _path_blocked(self, run: Any, pose: FloatArray) -> bool:
        path = self.follower.path
        if len(path) == 0:
            return True
        ahead = path[self.follower.progress_index :]
        ahead = ahead[np.hypot(ahead[:, 0] - pose[0], ahead[:, 1] - pose[1]) > 0.25][:60]
        grid = run.grid
        return path_hits_obstacle(
            grid.occupied_mask(), grid.resolution, np.asarray(grid.origin), ahead,
            self.inflation_radius - 0.5 * grid.resolution,
        )

    def _decide(self, run: Any, pose: FloatArray, t: float) -> str:
        import time as _time

        t0 = _time.perf_counter()
        try:
            return self._decide_inner(run, pose, t)
        finally:
            self.planning_seconds.append(_time.perf_counter() - t0)
            self.decisions += 1

    def _decide_inner(self, run: Any, pose: FloatArray, t: float) -> str:
        grid = run.grid
        return self.decide_on(grid.state(), grid.resolution, np.asarray(grid.origin), pose, t)

    def decide_on(
        self, state: NDArray[np.int8], resolution: float, origin: FloatArray, pose: FloatArray,
        t: float,
    ) -> str:
        """One decision on a grid state: ``"ok"`` (a path to follow), ``"finished"``,
        ``"wait"`` (no goal yet) or ``"stuck"`` (no traversable cell near ``pose``)."""
        p = self.planner
        costmap = build_costmap(
            state, resolution, origin, self.inflation_radius,
            unknown_traversable=p.unknown_traversable, cost_weight=p.cost_weight,
            cost_decay=p.cost_decay,
        )
        start = nearest_traversable(costmap, pose[:2], self.planner.start_escape_radius)
        if start is None:
            if self.decisions == 0:
                raise InvalidArgumentError(
                    f"no reachable free space around the start pose ({pose[0]:.3f}, "
                    f"{pose[1]:.3f}): no traversable cell within "
                    f"{self.planner.start_escape_radius} m after inflating obstacles by "
                    f"{self.inflation_radius:.3f} m"
                )
            return "stuck"
        self._stuck_since = None
        field = dijkstra_field(costmap, start)
        ctx = PlanContext(state, costmap, field, start, pose, t)
        for cell, dist in self.choose_goals(ctx):
            xy = costmap.cell_to_world(cell)
            if self.is_blacklisted(xy):
                continue
            if dist <= self.planner.goal_tolerance or self._near(
                xy, self._reached, self.same_goal_radius * 0.5
            ):
                # Reached already and still proposed: it cannot be explored from there.
                self.blacklist.append(xy)
                continue
            if self.goal is not None and np.hypot(*(xy - self.goal)) <= self.same_goal_radius:
                if dist < self._best_distance - self.progress_epsilon:
                    self._best_distance = dist
                    self._last_progress = t
                elif t - self._last_progress > self.progress_timeout:
                    self.blacklist.append(xy)
                    self.blacklist.append(self.goal.copy())
                    self._drop_goal()
                    continue
            else:
                self._best_distance = dist
                self._last_progress = t
            cells = field.path_to(cell)
            if cells is None:
                continue
            path = smooth_path(costmap, cells)
            self.goal = xy
            self.path = path
            self.follower.set_path(path)
            self._next_plan = t + self.planner.replan_period
            self.on_goal_found(ctx)
            return "ok"
        if self.finished_when_empty(ctx):
            self.goal = None
            self.path = None
            self.follower.clear()
            return "finished"
        return "wait"

"""``oracle``: a reference that knows the true map, the lower bound every table is held to.

Not an explorer a user would run on a robot: it reads the world raster (``run.world``), which
no real method can. It answers "how fast could this robot, with these speed limits, this
planner and this lidar, map the world if it knew where to look?", so each method's time and
path can be stated as a multiple of that limit (the evaluation's efficiency columns).

At reset (:func:`pulslam.explore.viewpoints` for the pieces):

1. the world is rasterised at the SLAM grid's resolution (:func:`true_map`) and the same
   inflated costmap the frontier explorer plans on is built from it;
2. candidate viewpoints are the reachable, traversable cells on a ``lattice_spacing`` lattice;
   each sees what a 360° lidar of ``view_range`` sees from there (the simulator's raycaster on
   the world's own raster);
3. greedy set cover picks viewpoints until ``cover_fraction`` of the coverable free weight is
   seen (what the first scan mapped counts as seen);
4. the tour through them is nearest neighbour + 2-opt over path distances (Dijkstra on the
   costmap), starting at the robot (:mod:`pulslam.explore.tour`).

While driving, it follows the tour with the frontier explorer's machinery
(:class:`~pulslam.explore.base.GoalExplorer`: the same costmap, Dijkstra paths, smoothing,
pure pursuit, speed limits and lidar stop) on the true map, steering from the true pose
(a plan in the true map's frame followed from a drifting estimate would graze door frames).
SLAM runs as for every method, and completeness is measured on the SLAM map. A viewpoint
whose visible cells the SLAM map has already observed (all but ``min_gain_area`` m²) is
skipped. The episode ends (``"finished"``) when the SLAM map's completeness reaches
``stop_completeness``, or when the tour is done and a fresh cover of what is still unobserved
(at most ``max_replans`` times) finds nothing worth a visit.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pulslam.errors import InvalidArgumentError
from pulslam.explore.base import GoalExplorer, PlanContext, as_explore_config, register_explorer
from pulslam.explore.config import PlannerConfig
from pulslam.explore.costmap import Costmap, IntArray, build_costmap, nearest_traversable
from pulslam.explore.search import dijkstra_field
from pulslam.explore.tour import short_tour
from pulslam.explore.viewpoints import (
    TrueMap,
    greedy_set_cover,
    lattice_candidates,
    true_map,
    visibility_matrix,
)
from pulslam.types import FloatArray


class OracleExplorer(GoalExplorer):
    """Viewpoint tour on the true map (reference lower bound; see the module docstring).

    Args:
        planner: costmap / path following settings (the frontier explorer's).
        view_range: metres the lidar is assumed to see (the simulated lidar's 3.5 m).
        lattice_spacing: metres between candidate viewpoints.
        cover_fraction: share of the coverable free area the planned viewpoints must see.
        stop_completeness: SLAM map completeness at which the episode ends.
        min_gain_area: m² of still-unobserved free area below which a viewpoint is skipped.
        max_replans: covers of the unobserved remainder after the first tour.
        n_rays: rays per viewpoint in the visibility model.
    """

    def __init__(
        self,
        planner: PlannerConfig | None = None,
        view_range: float = 3.5,
        lattice_spacing: float = 0.25,
        cover_fraction: float = 0.998,
        stop_completeness: float = 0.995,
        min_gain_area: float = 0.05,
        max_replans: int = 3,
        n_rays: int = 1024,
    ) -> None:
        super().__init__(planner or PlannerConfig())
        for name, value in (("view_range", view_range), ("lattice_spacing", lattice_spacing),
                            ("min_gain_area", min_gain_area + 1.0)):
            if not (np.isfinite(value) and value > 0):
                raise InvalidArgumentError(f"{name} must be a positive number, got {value!r}")
        for name, value in (("cover_fraction", cover_fraction),
                            ("stop_completeness", stop_completeness)):
            if not 0.0 < value <= 1.0:
                raise InvalidArgumentError(f"{name} must be in (0, 1], got {value!r}")
        self.view_range = float(view_range)
        self.lattice_spacing = float(lattice_spacing)
        self.cover_fraction = float(cover_fraction)
        self.stop_completeness = float(stop_completeness)
        self.min_gain_area = float(min_gain_area)
        self.max_replans = int(max_replans)
        self.n_rays = int(n_rays)
        self.map: TrueMap | None = None
        self.candidates: IntArray = np.zeros((0, 2), dtype=np.int64)
        self.tour: list[int] = []
        self.planned: list[int] = []
        self.replans = 0
        self._run: Any = None

    @classmethod
    def from_config(cls, config: Any = None, seed: int | None = None) -> OracleExplorer:
        """Build from a :class:`PulslamConfig`, :class:`ExploreConfig` or ``None`` (the
        planner settings are the frontier explorer's)."""
        return cls(as_explore_config(config).planner)

    # ------------------------------------------------------------------------ planning
    def _costmap(self, m: TrueMap) -> Costmap:
        p = self.planner
        return build_costmap(m.state, m.resolution, m.origin, self.inflation_radius,
                             unknown_traversable=p.unknown_traversable,
                             cost_weight=p.cost_weight, cost_decay=p.cost_decay)

    def on_reset(self, run: Any) -> None:
        """Rasterise the true map, compute every candidate's visibility, plan the tour."""
        self._run = run
        world = run.world
        m = true_map(world, float(run.grid.resolution))
        self.map = m
        costmap = self._costmap(m)
        pose = self.control_pose(run)
        start = nearest_traversable(costmap, pose[:2], self.planner.start_escape_radius)
        if start is None:
            raise InvalidArgumentError(
                f"no traversable cell within {self.planner.start_escape_radius} m of the "
                f"start pose ({pose[0]:.3f}, {pose[1]:.3f}) in world {world.name!r}")
        field = dijkstra_field(costmap, start)
        spacing = max(round(self.lattice_spacing / m.resolution), 1)
        self.candidates = lattice_candidates(np.isfinite(field.distance), spacing)
        self._costmap_cache = costmap
        self._visibility = visibility_matrix(world, m, self.candidates, self.view_range,
                                             self.n_rays)
        self._weight = m.weight.ravel().astype(np.float64)
        self._centres = m.cell_to_world(np.argwhere(np.ones(m.weight.shape, dtype=bool)))
        self._min_gain = self.min_gain_area / float(world.resolution) ** 2
        self.replans = 0
        self.tour = self._plan(start, field.distance)
        self.planned = list(self.tour)

    def _observed(self) -> np.ndarray:
        """``(H·W,) bool`` cells of the true-map raster whose centre the SLAM map observed."""
        grid = self._run.grid
        observed = grid.observed_mask()
        rc = grid.world_to_cell(self._centres)
        h, w = observed.shape
        inside = (rc[:, 0] >= 0) & (rc[:, 0] < h) & (rc[:, 1] >= 0) & (rc[:, 1] < w)
        out = np.zeros(len(rc), dtype=bool)
        out[inside] = observed[rc[inside, 0], rc[inside, 1]]
        return out

    def _plan(self, start: IntArray, start_distance: FloatArray) -> list[int]:
        """Cover what the SLAM map has not observed; order it as a short tour from ``start``."""
        cover = greedy_set_cover(self._visibility, self._weight, self.cover_fraction,
                                 covered=self._observed(), min_gain=self._min_gain)
        chosen = cover.chosen
        if not chosen:
            return []
        cells = self.candidates[chosen]
        n = len(chosen) + 1
        dist = np.empty((n, n))
        dist[0, 1:] = start_distance[cells[:, 0], cells[:, 1]]
        dist[0, 0] = 0.0
        for i, cell in enumerate(cells, start=1):
            d = dijkstra_field(self._costmap_cache, cell).distance
            dist[i, 0] = d[int(start[0]), int(start[1])]
            dist[i, 1:] = d[cells[:, 0], cells[:, 1]]
        order = short_tour(dist, 0)
        return [chosen[i - 1] for i in order[1:]]

    # ------------------------------------------------------------------------- driving
    def on_step(self, run: Any) -> None:
        """Keep the run for the completeness and observed-cell checks of the decisions."""
        self._run = run

    def control_pose(self, run: Any) -> FloatArray:
        """The true pose: plans are made on the true map, so they are followed in its frame
        (steering the SLAM estimate through a true-map plan would add its drift to every
        door passage)."""
        return np.asarray(run.true_pose, dtype=np.float64)

    def _decide_inner(self, run: Any, pose: FloatArray, t: float) -> str:
        m = self.map
        if m is None:
            raise InvalidArgumentError("OracleExplorer.command() called before reset()")
        return self.decide_on(m.state, m.resolution, m.origin, pose, t)

    def _path_blocked(self, run: Any, pose: FloatArray) -> bool:
        # Plans are made on the true map, which never changes; the lidar stop still guards.
        return False

    def choose_goals(self, ctx: PlanContext) -> list[tuple[IntArray, float]]:
        """The remaining tour, skipping viewpoints with nothing left to see; ``[]`` once the
        SLAM map is complete enough (the episode then ends)."""
        if self._run.completeness() >= self.stop_completeness:
            return []
        unseen = np.where(self._observed(), 0.0, self._weight)
        self.tour = self._worth_visiting(self.tour, unseen)
        while not self.tour and self.replans < self.max_replans:
            self.replans += 1
            self.tour = self._worth_visiting(
                self._plan(ctx.robot_cell, ctx.field.distance), unseen)
            if not self.tour:
                break
        goals = []
        for i in self.tour:
            cell = self.candidates[i]
            d = float(ctx.field.distance[cell[0], cell[1]])
            if np.isfinite(d):
                goals.append((cell, d))
        return goals

    def _worth_visiting(self, tour: list[int], unseen: FloatArray) -> list[int]:
        """The viewpoints of ``tour`` that still see more than ``min_gain_area`` of unseen
        free area and were not reached or blacklisted already."""
        if not tour or self.map is None:
            return []
        gains = self._visibility[tour] @ unseen
        done = self._reached + self.blacklist
        radius = self.same_goal_radius * 0.5
        keep = []
        for i, gain in zip(tour, gains, strict=True):
            xy = self.map.cell_to_world(self.candidates[i])
            if gain > self._min_gain and not self._near(xy, done, radius):
                keep.append(i)
        return keep


@register_explorer("oracle")
def make_oracle_explorer(config: Any = None, seed: int | None = None, **_: Any) -> OracleExplorer:
    """Registry factory of ``oracle`` (deterministic: ``seed`` is unused)."""
    return OracleExplorer.from_config(config, seed)

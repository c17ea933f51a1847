"""One robot exploring one world: simulator + SLAM backend + map + metrics.

:class:`ExplorationRun` is the harness every method is measured by: the gymnasium environment
and the frontier / RRT baselines all step the same object by ``(v, ω)``.

Per step (:class:`StepReport`):

- ``coverage`` ``c_t = min(known_area / world.free_area, 1)``: the SLAM grid's known area
  (free *and* occupied cells observed at least once) over the world's ground-truth free area,
  clipped to 1 (walls seen count as known, so the ratio can pass 1 before the room is done).
- ``delta_area`` ``Δc_t`` (m²) = known area after the step − known area before it, from the SLAM
  grid. It is ≥ 0 except after a backend rebuilds its map (loop closure), when it may dip.
- ``distance`` ``d_t`` (m) = ``‖xy(estimate_t) − xy(estimate_{t−1})‖``, the distance moved
  according to the SLAM estimate (a loop-closure correction of the current pose counts).
- ``d_opt`` ``f(Σ)``: the backend's D-optimality of the current pose covariance.

Over the episode (:meth:`ExplorationRun.metrics`): simulated time, true path length,
completeness (share of the world's free cells the SLAM map knows), ``c_t``,
collisions, steps and the absolute trajectory error of the backend's (smoothed) trajectory.
"""

from __future__ import annotations

import inspect
import math
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pulslam.config import PulslamConfig
from pulslam.errors import InvalidArgumentError
from pulslam.slam.base import Estimate, SlamBackend, make_backend
from pulslam.types import FloatArray, Pose, Scan

if TYPE_CHECKING:
    from pulslam.sims import Simulator, World
    from pulslam.slam.grid import OccupancyGrid


@dataclass(frozen=True)
class StepReport:
    """What one step (or the reset) of an :class:`ExplorationRun` produced.

    Attributes:
        coverage: ``c_t`` in [0, 1], SLAM known area / world free area, clipped.
        delta_area: ``Δc_t``, m² of map area added by this step (0 at reset).
        distance: ``d_t``, m moved according to the SLAM estimate (0 at reset).
        estimate: the backend's :class:`~pulslam.slam.base.Estimate` after this step.
        d_opt: ``f(Σ)``, D-optimality of the estimate's covariance.
        collided: the simulator reported a collision during this step.
        true_pose: ``(3,) float64`` ground-truth pose after the step, world frame.
        time: simulated time after the step, s.
        scan: the scan taken at the end of the step.
        step: number of steps since reset (0 for the reset report).
    """

    coverage: float
    delta_area: float
    distance: float
    estimate: Estimate
    d_opt: float
    collided: bool
    true_pose: Pose
    time: float
    scan: Scan
    step: int


@dataclass(frozen=True)
class EpisodeMetrics:
    """Episode summary of an :class:`ExplorationRun`.

    Attributes:
        time_s: simulated time since reset, s.
        path_m: length of the true path, m.
        completeness: share of the world's ground-truth free cells the SLAM map knows
            (:meth:`ExplorationRun.completeness` with ``config.metrics.completeness``).
        coverage: final ``c_t``.
        collisions: steps on which the simulator reported a collision.
        steps: steps since reset.
        ate_rmse: RMSE (m) of the position error of the backend's ``trajectory()`` against the
            true poses at the same updates (no alignment: the SLAM frame is anchored at the
            true start pose).
        completeness_free: share of the world's free cells the SLAM map marks free (the
            stricter measure, ``completeness("free")``).
    """

    time_s: float
    path_m: float
    completeness: float
    coverage: float
    collisions: int
    steps: int
    ate_rmse: float
    completeness_free: float


def check_seed(seed: object, what: str = "seed") -> None:
    """Raise :class:`InvalidArgumentError` unless ``seed`` is ``None`` or an integer ≥ 0."""
    if seed is None:
        return
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InvalidArgumentError(f"{what} must be an integer >= 0 or None, got {seed!r}")


def _as_pose(value: object, what: str) -> FloatArray:
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidArgumentError(
            f"{what} {value!r} must be three finite numbers (x, y, theta)"
        ) from None


def _check_command(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise InvalidArgumentError(f"{name} must be a finite number, got {value!r}")
    return value


class _PoseLog:
    """Append-only ``(K, 3)`` pose log with amortised O(1) appends."""

    def __init__(self) -> None:
        self._rows = np.zeros((1024, 3), dtype=np.float64)
        self._n = 0

    def clear(self) -> None:
        self._n = 0

    def append(self, pose: FloatArray) -> None:
        if self._n == self._rows.shape[0]:
            grown = np.zeros((2 * self._n, 3), dtype=np.float64)
            grown[: self._n] = self._rows
            self._rows = grown
        self._rows[self._n] = pose[:3]
        self._n += 1

    def array(self) -> FloatArray:
        return self._rows[: self._n].copy()


class ExplorationRun:
    """Simulator + SLAM backend + map + metrics for one robot in one world.

    Args:
        world: a :class:`~pulslam.sims.World`, or a built-in name / file path for
            :func:`pulslam.sims.load_world`.
        backend: a registered backend name (``gtsam``, ``odometry``, ``oracle``) or an object
            following the :class:`~pulslam.slam.base.SlamBackend` protocol.
        config: the root configuration (``sim`` and ``slam`` sections are used);
            ``None`` = paper defaults.
        seed: seed of the simulator's noise for the first :meth:`reset` without a seed.
        start: start pose ``(x, y, θ)``; ``None`` lets the simulator choose from the world's
            start poses.

    The run must be :meth:`reset` before :meth:`step`.
    """

    def __init__(
        self,
        world: World | str | os.PathLike[str],
        backend: str | SlamBackend = "gtsam",
        config: PulslamConfig | None = None,
        seed: int | None = None,
        start: Pose | None = None,
    ) -> None:
        from pulslam.sims import Simulator, World, load_world

        if config is not None and not isinstance(config, PulslamConfig):
            raise InvalidArgumentError(f"config must be a PulslamConfig or None, got "
                                       f"{type(config).__name__}")
        if not isinstance(world, str | os.PathLike | World):
            raise InvalidArgumentError(f"world must be a World, a built-in world name or a "
                                       f"file path, got {world!r}")
        check_seed(seed)
        self.config = PulslamConfig() if config is None else config
        self.world: World = (
            load_world(os.fspath(world)) if isinstance(world, str | os.PathLike) else world
        )
        self.sim: Simulator = Simulator(self.world, self.config.sim, seed=seed)
        if isinstance(backend, str):
            self.backend: SlamBackend = make_backend(backend, self.config.slam)
            self.backend_name = backend
        else:
            missing = [m for m in ("reset", "update", "trajectory", "d_optimality")
                       if not callable(getattr(backend, m, None))]
            if missing:
                raise InvalidArgumentError(
                    f"backend must be a backend name or a SlamBackend object; "
                    f"{type(backend).__name__} lacks {', '.join(missing)}"
                )
            self.backend = backend
            self.backend_name = type(backend).__name__
        self.dt: float = float(self.sim.dt)
        # Backends built on GridBackend map the first scan at reset; the protocol's minimal
        # reset(pose) does not, and then the first step's Δc_t includes that scan.
        self._reset_takes_scan = "scan" in inspect.signature(self.backend.reset).parameters
        self._start = None if start is None else _as_pose(start, "start pose")
        self._free_area = float(self.world.free_area)
        if not self._free_area > 0:
            raise InvalidArgumentError(
                f"world {self.world.name!r} has no free area; cannot compute coverage"
            )
        rows, cols = np.nonzero(self.world.free_mask)
        self._free_centres = self.world.cell_to_world(np.stack((rows, cols), axis=-1))
        self._true = _PoseLog()
        self._est = _PoseLog()
        self._last: StepReport | None = None
        self._known = 0.0
        self._path = 0.0
        self._collisions = 0

    # ----------------------------------------------------------------------------- episode
    def reset(self, seed: int | None = None, start: Pose | None = None) -> StepReport:
        """Start a new episode; the first scan is mapped at the (known) start pose.

        Args:
            seed: reseed the simulator's noise (``None`` continues its generator; the very
                first reset uses the constructor's seed).
            start: start pose; ``None`` = the constructor's ``start`` or the simulator's choice.
        """
        check_seed(seed)
        pose = self._start if start is None else _as_pose(start, "start pose")
        s = self.sim.reset(pose=pose, seed=seed)
        true_pose = np.asarray(s.true_pose, dtype=np.float64)
        if self._reset_takes_scan:
            est = self.backend.reset(true_pose, scan=s.scan)  # type: ignore[call-arg]
        else:
            est = self.backend.reset(true_pose)
        self._true.clear()
        self._est.clear()
        self._true.append(true_pose)
        self._est.append(est.pose)
        self._known = float(self.backend.grid.known_area)
        self._path = 0.0
        self._collisions = 0
        report = StepReport(
            coverage=min(self._known / self._free_area, 1.0),
            delta_area=0.0,
            distance=0.0,
            estimate=est,
            d_opt=float(self.backend.d_optimality()),
            collided=bool(s.collided),
            true_pose=true_pose,
            time=float(s.time),
            scan=s.scan,
            step=0,
        )
        self._last = report
        return report

    def step(self, v: float, omega: float) -> StepReport:
        """Drive with linear speed ``v`` (m/s) and turn rate ``omega`` (rad/s) for one ``dt``."""
        last = self._last
        if last is None:
            raise InvalidArgumentError("ExplorationRun.step() called before reset()")
        v = _check_command("v", v)
        omega = _check_command("omega", omega)
        s = self.sim.step(v, omega)
        true_pose = np.asarray(s.true_pose, dtype=np.float64)
        est = self.backend.update(s.scan, s.odometry, true_pose)
        known = float(self.backend.grid.known_area)
        delta = known - self._known
        self._known = known
        p0, p1 = last.estimate.pose, est.pose
        distance = math.hypot(float(p1[0] - p0[0]), float(p1[1] - p0[1]))
        t0 = last.true_pose
        self._path += math.hypot(float(true_pose[0] - t0[0]), float(true_pose[1] - t0[1]))
        collided = bool(s.collided)
        self._collisions += collided
        self._true.append(true_pose)
        self._est.append(est.pose)
        report = StepReport(
            coverage=min(known / self._free_area, 1.0),
            delta_area=delta,
            distance=distance,
            estimate=est,
            d_opt=float(self.backend.d_optimality()),
            collided=collided,
            true_pose=true_pose,
            time=float(s.time),
            scan=s.scan,
            step=last.step + 1,
        )
        self._last = report
        return report

    # ---------------------------------------------------------------------------- accessors
    def _report(self) -> StepReport:
        if self._last is None:
            raise InvalidArgumentError("ExplorationRun has no state before reset()")
        return self._last

    @property
    def last(self) -> StepReport:
        """The latest :class:`StepReport` (from :meth:`reset` or :meth:`step`)."""
        return self._report()

    @property
    def grid(self) -> OccupancyGrid:
        """The SLAM backend's occupancy grid."""
        return self.backend.grid

    @property
    def estimate(self) -> Estimate:
        """The latest estimate."""
        return self._report().estimate

    @property
    def time(self) -> float:
        """Simulated time since reset, s."""
        return self._report().time

    @property
    def true_pose(self) -> Pose:
        """Ground-truth pose ``(3,)`` after the latest step."""
        return self._report().true_pose

    @property
    def steps(self) -> int:
        """Steps since reset."""
        return self._report().step

    @property
    def coverage(self) -> float:
        """Latest ``c_t``."""
        return self._report().coverage

    @property
    def true_path(self) -> FloatArray:
        """``(K, 3)`` true poses at reset and after every step (K = steps + 1)."""
        return self._true.array()

    @property
    def estimated_path(self) -> FloatArray:
        """``(K, 3)`` online estimates at reset and after every step, as reported then."""
        return self._est.array()

    @property
    def path_length(self) -> float:
        """Length of the true path so far, m."""
        return self._path

    @property
    def collisions(self) -> int:
        """Steps with a collision since reset."""
        return self._collisions

    # ------------------------------------------------------------------------------ metrics
    def completeness(self, mode: str | None = None) -> float:
        """Map completeness: share of the world's ground-truth free cells the SLAM map knows.

        Args:
            mode: ``"observed"`` — the cell containing the free cell's centre has been
                observed (free or occupied); ``"free"`` — it is marked free. ``None`` uses
                ``config.metrics.completeness`` (default ``"observed"``). ``"free"`` is capped
                below 1 even for a perfect map because 5 cm cells straddling a wall face are
                occupied (see ``docs/paper-choices.md``).
        """
        mode = self.config.metrics.completeness if mode is None else mode
        grid = self.backend.grid
        if mode == "observed":
            known = grid.observed_mask()
        elif mode == "free":
            known = grid.free_mask()
        else:
            raise InvalidArgumentError(
                f"completeness mode {mode!r} is not one of 'observed', 'free'"
            )
        rc = grid.world_to_cell(self._free_centres)
        h, w = known.shape
        inside = (rc[:, 0] >= 0) & (rc[:, 0] < h) & (rc[:, 1] >= 0) & (rc[:, 1] < w)
        hits = known[rc[inside, 0], rc[inside, 1]]
        return float(np.count_nonzero(hits)) / float(self._free_centres.shape[0])

    def ate_rmse(self) -> float:
        """RMSE (m) of ``backend.trajectory()`` positions against the true poses per update."""
        traj = np.asarray(self.backend.trajectory(), dtype=np.float64)
        truth = self._true.array()
        n = min(traj.shape[0], truth.shape[0])
        if n == 0:
            return 0.0
        err = traj[-n:, :2] - truth[-n:, :2]
        return float(np.sqrt(np.mean(np.sum(err * err, axis=1))))

    def metrics(self) -> EpisodeMetrics:
        """The episode summary so far."""
        last = self._report()
        return EpisodeMetrics(
            time_s=last.time,
            path_m=self._path,
            completeness=self.completeness(),
            completeness_free=self.completeness("free"),
            coverage=last.coverage,
            collisions=self._collisions,
            steps=last.step,
            ate_rmse=self.ate_rmse(),
        )

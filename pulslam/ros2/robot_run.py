"""The robot-side counterpart of :class:`pulslam.run.ExplorationRun` (no ``rclpy`` here).

On a robot there is no simulator and no ground truth: :class:`RobotRun` holds the SLAM
backend fed with the robot's scans and odometry, and gives an explorer what it reads from a
run — ``last`` (scan, estimate, ``Δc_t``, step), ``grid``, ``estimate``, ``time``, ``dt``,
``backend``, ``config`` and ``world``. ``world`` is a :class:`Site`: the few numbers about
the place that the policy's coverage ``c_t`` and LSD's ``ε`` need (free area, ``A_env``,
``T_max``), given as parameters or taken from a world file when the floor plan is known.
Completeness against a floor plan is only available with one; otherwise the node reports
the known area.

:class:`OdometryBuffer` pairs each scan with the odometry at the scan's time stamp
(SE(2) interpolation between the two messages around it).
"""

from __future__ import annotations

import inspect
import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pulslam.config import PulslamConfig
from pulslam.errors import DataFormatError, InvalidArgumentError
from pulslam.interop.rosbag import interpolate_poses, motion_model_covariance
from pulslam.slam.base import Estimate, SlamBackend, covariance_is_valid
from pulslam.types import FloatArray, Odometry, Pose, Scan, between, compose


@dataclass(frozen=True)
class Site:
    """What an explorer needs to know about the place being explored.

    Attributes:
        name: a label (the world's name in simulation).
        free_area: expected free area, m² — the denominator of the coverage ``c_t``.
        area_env: ``A_env`` of LSD's ``ε = β·A_env/T_max``, m².
        t_max: ``T_max`` of LSD's ``ε``, s.
    """

    name: str
    free_area: float
    area_env: float
    t_max: float

    def __post_init__(self) -> None:
        for name in ("free_area", "area_env", "t_max"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InvalidArgumentError(f"site {name} must be a positive number, got "
                                           f"{value!r}")

    def is_free_pose(self, x: float, y: float, radius: float | None = None) -> bool:
        """Always ``True``: without a floor plan there is no clearance check (the agent's
        ``env.collision_clearance`` rule needs the true pose, which a robot does not have)."""
        return True

    @classmethod
    def from_world(cls, world: Any) -> Site:
        """The site of a :class:`pulslam.sims.World` (its free area, ``A_env``, ``T_max``)."""
        return cls(str(world.name), float(world.free_area), float(world.area_env),
                   float(world.t_max))


@dataclass(frozen=True)
class RobotStep:
    """One step of a :class:`RobotRun` (the fields explorers read from a ``StepReport``).

    Attributes:
        coverage: ``c_t`` = known area / ``site.free_area``, clipped to 1.
        delta_area: ``Δc_t``, m² of map area added by this step.
        distance: m moved according to the SLAM estimate.
        estimate: the backend's estimate.
        d_opt: D-optimality of the estimate's covariance.
        time: seconds since the first scan.
        scan: the scan on the simulator's lidar layout (what explorers read).
        step: steps since the start.
        odom_pose: ``(3,)`` odometry pose at the scan's stamp, odom frame.
        stamp: the scan's header stamp, s.
        collided: always ``False`` (a robot does not report collisions here).
        true_pose: ``(3,)`` NaN: a robot has no ground truth.
    """

    coverage: float
    delta_area: float
    distance: float
    estimate: Estimate
    d_opt: float
    time: float
    scan: Scan
    step: int
    odom_pose: Pose
    stamp: float
    collided: bool = False
    true_pose: Pose = field(default_factory=lambda: np.full(3, np.nan))


class OdometryBuffer:
    """Recent odometry messages, for the pose at a scan's stamp.

    Args:
        max_dt: largest gap (s) between a scan stamp and the odometry used for it.
        keep: messages kept.
    """

    def __init__(self, max_dt: float = 0.1, keep: int = 400) -> None:
        self.max_dt = float(max_dt)
        self._stamps: deque[float] = deque(maxlen=keep)
        self._poses: deque[Pose] = deque(maxlen=keep)
        self._twist_cov: deque[FloatArray] = deque(maxlen=keep)

    def __len__(self) -> int:
        return len(self._stamps)

    @property
    def latest_stamp(self) -> float | None:
        """Stamp of the newest message, or ``None``."""
        return self._stamps[-1] if self._stamps else None

    def add(self, stamp: float, pose: Pose, twist_cov: FloatArray) -> None:
        """Append a message.

        Raises:
            DataFormatError: ``stamp`` is not later than the newest message's (odometry
                going backwards in time); the message is dropped.
        """
        last = self.latest_stamp
        if last is not None and not stamp > last:
            raise DataFormatError(
                f"Odometry at t={stamp:.3f} s is not later than the previous one "
                f"(t={last:.3f} s): odometry went backwards in time; message dropped"
            )
        self._stamps.append(float(stamp))
        self._poses.append(np.asarray(pose, dtype=np.float64))
        self._twist_cov.append(np.asarray(twist_cov, dtype=np.float64))

    def pose_at(self, t: float) -> Pose | None:
        """Odometry pose at time ``t``, or ``None`` while no message at or after ``t`` has
        arrived yet (and the newest is more than ``max_dt`` older than ``t``).

        Raises:
            DataFormatError: ``t`` lies more than ``max_dt`` before the oldest message kept.
        """
        if not self._stamps:
            return None
        stamps = np.fromiter(self._stamps, dtype=np.float64)
        if t > stamps[-1]:
            return self._poses[-1].copy() if t - stamps[-1] <= self.max_dt else None
        if t < stamps[0] - self.max_dt:
            raise DataFormatError(f"scan at t={t:.3f} s is older than the odometry kept "
                                  f"(from t={stamps[0]:.3f} s)")
        pose, a, b, _ = interpolate_poses(stamps, np.stack(tuple(self._poses)), t)
        if min(abs(t - stamps[a]), abs(stamps[b] - t)) > self.max_dt:
            return None
        return pose

    def twist_covariance(self) -> FloatArray:
        """``(3, 3)`` twist covariance of the newest message (zeros when none)."""
        return self._twist_cov[-1].copy() if self._twist_cov else np.zeros((3, 3))


class RobotRun:
    """SLAM on a robot's scans and odometry, shaped like an ``ExplorationRun`` for explorers.

    Args:
        backend: a built SLAM backend (``make_backend(name, config.slam)``).
        site: the place's numbers for ``c_t`` and LSD.
        config: the root config (``sim.lidar`` = the observation's scan layout,
            ``sim.robot.odometry`` = the motion model used when ``/odom`` has no covariance).
        dt: the control period, s (one step per period).
    """

    def __init__(self, backend: SlamBackend, site: Site, config: PulslamConfig,
                 dt: float) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise InvalidArgumentError(f"control period dt must be > 0 s, got {dt!r}")
        self.backend = backend
        self.world = site
        self.config = config
        self.dt = float(dt)
        self._reset_takes_scan = "scan" in inspect.signature(backend.reset).parameters
        self._last: RobotStep | None = None
        self._t0 = 0.0
        self._known = 0.0

    @property
    def started(self) -> bool:
        """Whether the first scan has been mapped."""
        return self._last is not None

    @property
    def last(self) -> RobotStep:
        """The latest step."""
        if self._last is None:
            raise InvalidArgumentError("RobotRun has no step before its first scan")
        return self._last

    @property
    def grid(self) -> Any:
        """The SLAM backend's occupancy grid."""
        return self.backend.grid

    @property
    def estimate(self) -> Estimate:
        """The latest SLAM estimate (map frame)."""
        return self.last.estimate

    @property
    def time(self) -> float:
        """Seconds since the first scan."""
        return self.last.time

    @property
    def steps(self) -> int:
        """Steps since the first scan."""
        return self.last.step

    @property
    def coverage(self) -> float:
        """Latest ``c_t``."""
        return self.last.coverage

    @property
    def known_area(self) -> float:
        """Area the SLAM map knows (free or occupied), m²."""
        return float(self.backend.grid.known_area)

    def _report(self, est: Estimate, scan: Scan, odom_pose: Pose, stamp: float,
                step: int, distance: float) -> RobotStep:
        known = self.known_area
        delta = 0.0 if self._last is None else known - self._known
        self._known = known
        return RobotStep(
            coverage=min(known / self.world.free_area, 1.0), delta_area=delta,
            distance=distance, estimate=est, d_opt=float(self.backend.d_optimality()),
            time=stamp - self._t0, scan=scan, step=step,
            odom_pose=np.asarray(odom_pose, dtype=np.float64).copy(), stamp=stamp,
        )

    def start(self, sensor_scan: Scan, scan: Scan, odom_pose: Pose) -> RobotStep:
        """Map the first scan; the map frame is anchored at the odometry pose of that scan
        (so ``map → odom`` starts as the identity)."""
        pose = np.asarray(odom_pose, dtype=np.float64)
        if self._reset_takes_scan:
            est = self.backend.reset(pose, scan=sensor_scan)  # type: ignore[call-arg]
        else:
            est = self.backend.reset(pose)
        self._t0 = float(sensor_scan.time)
        self._last = None
        self._last = self._report(est, scan, pose, float(sensor_scan.time), 0, 0.0)
        return self._last

    def update(self, sensor_scan: Scan, scan: Scan, odom_pose: Pose,
               odom_covariance: FloatArray | None = None) -> RobotStep:
        """One step: the motion since the last step from odometry, then SLAM on the scan.

        Args:
            sensor_scan: the scan as measured (SLAM uses it).
            scan: the same scan on the simulator's layout (explorers read it).
            odom_pose: ``(3,)`` odometry pose at the scan's stamp.
            odom_covariance: ``(3, 3)`` covariance of the motion; ``None`` or not positive
                definite → the α₁…α₄ model of ``config.sim.robot.odometry``.
        """
        last = self.last
        delta = between(last.odom_pose, np.asarray(odom_pose, dtype=np.float64))
        cov = None if odom_covariance is None else np.asarray(odom_covariance, np.float64)
        if cov is None or not covariance_is_valid(cov):
            cov = motion_model_covariance(delta, self.config.sim.robot.odometry)
        est = self.backend.update(sensor_scan, Odometry(delta, cov, float(sensor_scan.time)))
        p0, p1 = last.estimate.pose, est.pose
        distance = math.hypot(float(p1[0] - p0[0]), float(p1[1] - p0[1]))
        self._last = self._report(est, scan, odom_pose, float(sensor_scan.time),
                                  last.step + 1, distance)
        return self._last

    def map_to_odom(self) -> Pose:
        """``(3,)`` transform ``map → odom``: SLAM pose ⊕ odometry pose⁻¹."""
        last = self.last
        return compose(last.estimate.pose, between(last.odom_pose, np.zeros(3)))


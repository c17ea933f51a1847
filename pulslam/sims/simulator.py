"""The :class:`Simulator`: a robot with a lidar driving in a :class:`~pulslam.sims.World`."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pulslam.errors import InvalidArgumentError
from pulslam.sims import kernel as K
from pulslam.sims.config import LidarConfig, RobotConfig, SimConfig
from pulslam.sims.lidar import Lidar, simulate_scan
from pulslam.sims.robot import DiffDriveRobot
from pulslam.sims.world import World
from pulslam.types import Odometry, Pose, Scan, wrap_angle


@dataclass(frozen=True)
class SimStep:
    """What one simulator step produced.

    Attributes:
        scan: the lidar scan taken at the end of the step (robot frame).
        odometry: the noisy wheel-odometry motion during the step (robot frame at its start),
            with the motion model's first-order covariance.
        collided: whether the robot touched an obstacle and stopped during the step.
        true_pose: ``(3,) float64`` ground-truth pose ``(x, y, θ)`` at the end, world frame.
        time: simulated time at the end of the step, s.
    """

    scan: Scan
    odometry: Odometry
    collided: bool
    true_pose: Pose
    time: float


class Simulator:
    """A TurtleBot3-Burger-like robot with an LDS-01-like lidar in a world.

    Args:
        world: the world to drive in.
        config: simulator settings (defaults: :class:`~pulslam.sims.config.SimConfig`).
        seed: seed of the random generator (noise, faults); ``reset(seed=…)`` reseeds.
        robot, lidar: optional sections replacing ``config.robot`` / ``config.lidar``.

    Every step advances simulated time by ``config.dt``; the same seed and the same commands
    give bit-identical scans, odometry and poses.
    """

    def __init__(self, world: World, config: SimConfig | None = None, seed: int | None = None,
                 *, robot: RobotConfig | None = None, lidar: LidarConfig | None = None) -> None:
        cfg = config or SimConfig()
        if robot is not None or lidar is not None:
            cfg = cfg.model_copy(update={"robot": robot or cfg.robot,
                                         "lidar": lidar or cfg.lidar})
        self.config = cfg
        self.world = world
        self.dt = float(cfg.dt)
        self.robot = DiffDriveRobot.from_config(cfg.robot)
        self.lidar = Lidar.from_config(cfg.lidar)
        self._safe = world.clearance
        self._origin = np.asarray(world.origin, dtype=np.float64)
        self._res = float(world.resolution)
        self._rng = np.random.default_rng(seed)
        self._pose = np.array(world.start_poses[0], dtype=np.float64)
        self._steps = 0
        self._zero_cov = np.eye(3) * cfg.robot.odometry.min_variance
        self._params = self._kernel_params()
        # normals are drawn NORMAL_BLOCK steps at a time: one generator call per block
        self._normals = np.zeros((self.NORMAL_BLOCK, 3 + self.lidar.n_beams))
        self._next_row = self.NORMAL_BLOCK

    NORMAL_BLOCK = 32
    """Steps' worth of standard normal draws fetched from the generator at once."""

    def _kernel_params(self) -> np.ndarray:
        p = np.zeros(K.N_PARAMS)
        r, lid = self.robot, self.lidar
        p[K.P_ORIGIN_X], p[K.P_ORIGIN_Y] = self._origin
        p[K.P_RES], p[K.P_DT] = self._res, self.dt
        p[K.P_RADIUS], p[K.P_TOL] = r.radius, r.collision_tolerance
        p[K.P_A1], p[K.P_A2], p[K.P_A3], p[K.P_A4] = r.alphas
        p[K.P_MINVAR] = r.min_variance
        p[K.P_RMIN], p[K.P_RMAX] = lid.range_min, lid.range_max
        (p[K.P_KIND], p[K.P_NEAR_SIGMA], p[K.P_NEAR_RANGE], p[K.P_FRACTION],
         p[K.P_SIGMA]) = lid.noise_params()
        p[K.P_BELOW] = lid.below_min
        return p

    def _normal_row(self) -> int:
        if self._next_row == self.NORMAL_BLOCK:
            self._rng.standard_normal(out=self._normals)
            self._next_row = 0
        row = self._next_row
        self._next_row += 1
        return row

    @property
    def pose(self) -> Pose:
        """``(3,) float64`` current true pose ``(x, y, θ)``, world frame (a copy)."""
        return self._pose.copy()

    @property
    def time(self) -> float:
        """Simulated time since the last reset, s."""
        return self._steps * self.dt

    def _check_pose(self, pose: Pose | None, what: str) -> np.ndarray:
        p = np.asarray(pose, dtype=np.float64).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise InvalidArgumentError(f"{what} {np.asarray(pose).tolist()!r} must be three "
                                       "finite numbers (x, y, theta)")
        if not self.world.is_free_pose(p[0], p[1], self.robot.radius):
            raise InvalidArgumentError(
                f"{what} ({p[0]:g}, {p[1]:g}, {p[2]:g}) puts the robot (radius "
                f"{self.robot.radius} m) inside an obstacle or off the map of world "
                f"{self.world.name!r}; choose a pose in free space"
            )
        return np.array([p[0], p[1], wrap_angle(p[2])], dtype=np.float64)

    def reset(self, pose: Pose | None = None, seed: int | None = None) -> SimStep:
        """Place the robot at ``pose`` (default: the world's first start pose).

        Returns the scan at the start with zero odometry. ``seed`` reseeds the generator.
        """
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        self._next_row = self.NORMAL_BLOCK  # never reuse draws across a reset
        start = self.world.start_poses[0] if pose is None else pose
        self._pose = self._check_pose(start, "start pose")
        self._steps = 0
        self.robot.reset()
        self.lidar.reset()
        odom = Odometry(np.zeros(3), self._zero_cov.copy(), 0.0)
        return self._observe(odom, False)

    def kidnap(self, pose: Pose) -> None:
        """Teleport the robot to ``pose`` (a fault: odometry does not see the jump)."""
        self._pose = self._check_pose(pose, "kidnap pose")

    def step(self, v: float, omega: float) -> SimStep:
        """Drive ``dt`` s with linear speed ``v`` (m/s) and turn rate ``omega`` (rad/s).

        Commands beyond the robot's limits are clipped. Raises
        :class:`~pulslam.errors.InvalidArgumentError` for NaN or infinite commands.
        """
        v = float(v)
        omega = float(omega)
        if not (math.isfinite(v) and math.isfinite(omega)):
            raise InvalidArgumentError(f"velocity command (v={v!r}, omega={omega!r}) must be "
                                       "finite numbers (m/s, rad/s)")
        robot = self.robot
        v, omega = robot.clip(v, omega)
        keep, slipping = robot.slip_state(self._rng)
        row = self._normal_row()
        lidar = self.lidar
        ranges = np.empty(lidar.n_beams)
        delta = np.empty(3)
        cov = np.empty((3, 3))
        pose = self._pose.copy()
        collided = K.sim_step(self._safe, self._params, pose, v, omega, keep, slipping,
                              self._normals, row, lidar.cos_beam, lidar.sin_beam, ranges,
                              delta, cov)
        self._pose = pose
        self._steps += 1
        t = self._steps * self.dt
        if lidar.has_faults:
            ranges = lidar.apply_faults(ranges, self._rng)
        scan = Scan(ranges, lidar.angles, t, lidar.range_min, lidar.range_max)
        return SimStep(scan, Odometry(delta, cov, t), bool(collided), pose.copy(), t)

    def _observe(self, odom: Odometry, collided: bool) -> SimStep:
        t = self._steps * self.dt
        lidar = self.lidar
        row = self._normal_row()
        ranges = np.empty(lidar.n_beams)
        p = self._params
        simulate_scan(self._safe, p[K.P_ORIGIN_X], p[K.P_ORIGIN_Y], self._res,
                      self._pose[0], self._pose[1], self._pose[2], lidar.cos_beam, lidar.sin_beam,
                      lidar.range_min, lidar.range_max, lidar.kind, p[K.P_NEAR_SIGMA],
                      p[K.P_NEAR_RANGE], p[K.P_FRACTION], p[K.P_SIGMA],
                      self._normals[row, 3:], lidar.below_min, ranges)
        ranges = lidar.apply_faults(ranges, self._rng)
        scan = Scan(ranges, lidar.angles, t, lidar.range_min, lidar.range_max)
        return SimStep(scan, odom, collided, self._pose.copy(), t)

"""TurtleBot3-Burger-like differential drive: exact unicycle motion, collision, wheel odometry.

* Motion: the unicycle ``ẋ = v cos θ, ẏ = v sin θ, θ̇ = ω`` integrated exactly over a step
  (a circular arc, or a straight line when ω = 0).
* Collision: the circular footprint is checked against the raster along the arc at sub-steps
  no longer than half the radius; on contact the robot stops at the last contact-free point
  (found by bisection to ``collision_tolerance``) and the step reports ``collided``.
* Odometry: the α1…α4 odometry motion model (Probabilistic Robotics, table 5.6) applied to the
  motion the wheels measured, with its first-order covariance for the SLAM front end.
* Slip bursts (a fault): the robot moves only part of the commanded motion while the encoders
  report all of it.

Poses are ``(x, y, θ)`` in the world frame; odometry deltas are in the robot frame at the
start of the step.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from pulslam.sims.config import OdometryNoiseConfig, RobotConfig, SlipConfig
from pulslam.sims.raycast import footprint_blocked
from pulslam.types import FloatArray

_TWO_PI = 2.0 * math.pi


@numba.njit(cache=True)
def _wrap(a: float) -> float:
    """Wrap to (−π, π]."""
    return math.pi - ((math.pi - a) % _TWO_PI)


@numba.njit(cache=True)
def arc_pose(x: float, y: float, theta: float, v: float, omega: float,
             t: float) -> tuple[float, float, float]:
    """Exact unicycle pose after ``t`` s at constant ``v`` (m/s) and ``omega`` (rad/s)."""
    if abs(omega) < 1e-12:
        return x + v * t * math.cos(theta), y + v * t * math.sin(theta), theta
    th1 = theta + omega * t
    k = v / omega
    return (x + k * (math.sin(th1) - math.sin(theta)),
            y - k * (math.cos(th1) - math.cos(theta)),
            _wrap(th1))


@numba.njit(cache=True)
def move(safe: NDArray[np.float32], origin_x: float, origin_y: float, resolution: float,
         x: float, y: float, theta: float, v: float, omega: float, dt: float,
         radius: float, tolerance: float) -> tuple[float, float, float, bool]:
    """Drive ``dt`` s along the unicycle arc, stopping at the first contact.

    Returns ``(x, y, theta, collided)``: the end pose, or on contact the last contact-free
    pose along the arc (within ``tolerance`` m of the contact point).
    """
    length = abs(v) * dt
    n = max(1, math.ceil(length / (0.5 * radius)))
    s_free = 0.0
    s_hit = -1.0
    for i in range(1, n + 1):
        s = i / n
        px, py, _ = arc_pose(x, y, theta, v, omega, s * dt)
        if footprint_blocked(safe, origin_x, origin_y, resolution, px, py, radius):
            s_hit = s
            break
        s_free = s
    if s_hit < 0.0:
        ex, ey, eth = arc_pose(x, y, theta, v, omega, dt)
        return ex, ey, eth, False
    while (s_hit - s_free) * length > tolerance:
        mid = 0.5 * (s_free + s_hit)
        px, py, _ = arc_pose(x, y, theta, v, omega, mid * dt)
        if footprint_blocked(safe, origin_x, origin_y, resolution, px, py, radius):
            s_hit = mid
        else:
            s_free = mid
    ex, ey, eth = arc_pose(x, y, theta, v, omega, s_free * dt)
    return ex, ey, eth, True


@numba.njit(cache=True)
def _decompose(dx: float, dy: float, dth: float) -> tuple[float, float, float]:
    """``(rot1, trans, rot2)`` of a robot-frame motion; backward motion has ``trans < 0``."""
    trans = math.hypot(dx, dy)
    if trans < 1e-9:
        return 0.0, 0.0, dth
    rot1 = math.atan2(dy, dx)
    if abs(rot1) > 0.5 * math.pi:  # driving backwards: turn less, translate negatively
        rot1 = _wrap(rot1 - math.pi)
        trans = -trans
    return rot1, trans, _wrap(dth - rot1)


@numba.njit(cache=True)
def odometry_sample(dx: float, dy: float, dth: float, a1: float, a2: float, a3: float,
                    a4: float, n0: float, n1: float, n2: float, min_variance: float,
                    delta: NDArray[np.float64], cov: NDArray[np.float64]) -> None:
    """Noisy odometry of the true robot-frame motion ``(dx, dy, dth)``.

    ``n0, n1, n2`` are standard normal draws. Writes the measured ``delta (3,)`` and its
    first-order covariance ``cov (3, 3)`` (order x, y, θ; variances evaluated at the measured
    motion, as the SLAM side would; ``min_variance`` added to the diagonal).
    """
    r1, t, r2 = _decompose(dx, dy, dth)
    v1 = a1 * r1 * r1 + a2 * t * t
    vt = a3 * t * t + a4 * (r1 * r1 + r2 * r2)
    v2 = a1 * r2 * r2 + a2 * t * t
    r1 += math.sqrt(v1) * n0
    t += math.sqrt(vt) * n1
    r2 += math.sqrt(v2) * n2
    c, s = math.cos(r1), math.sin(r1)
    delta[0] = t * c
    delta[1] = t * s
    delta[2] = _wrap(r1 + r2)
    # first-order propagation through (r1, t, r2) -> (t cos r1, t sin r1, r1 + r2)
    m1 = a1 * r1 * r1 + a2 * t * t
    mt = a3 * t * t + a4 * (r1 * r1 + r2 * r2)
    m2 = a1 * r2 * r2 + a2 * t * t
    j00, j01 = -t * s, c
    j10, j11 = t * c, s
    cov[0, 0] = j00 * j00 * m1 + j01 * j01 * mt + min_variance
    cov[0, 1] = j00 * j10 * m1 + j01 * j11 * mt
    cov[0, 2] = j00 * m1
    cov[1, 1] = j10 * j10 * m1 + j11 * j11 * mt + min_variance
    cov[1, 2] = j10 * m1
    cov[2, 2] = m1 + m2 + min_variance
    cov[1, 0] = cov[0, 1]
    cov[2, 0] = cov[0, 2]
    cov[2, 1] = cov[1, 2]


@numba.njit(cache=True)
def relative_motion(x0: float, y0: float, th0: float, x1: float, y1: float,
                    th1: float) -> tuple[float, float, float]:
    """Pose 1 in the frame of pose 0: ``(dx, dy, dθ)``."""
    c, s = math.cos(th0), math.sin(th0)
    ddx, ddy = x1 - x0, y1 - y0
    return c * ddx + s * ddy, -s * ddx + c * ddy, _wrap(th1 - th0)


class DiffDriveRobot:
    """The robot's parameters and its slip-burst state; :meth:`step` moves it one step.

    Args:
        radius: footprint radius, m.
        max_linear_speed, max_angular_speed: command limits (m/s, rad/s); commands are clipped.
        collision_tolerance: precision of the stopping point on contact, m.
        odometry: α1…α4 noise of the wheel odometry.
        slip: wheel-slip bursts (off when ``slip.probability == 0``).
    """

    def __init__(self, radius: float = 0.105, max_linear_speed: float = 0.22,
                 max_angular_speed: float = 2.84, collision_tolerance: float = 1e-3,
                 odometry: OdometryNoiseConfig | None = None,
                 slip: SlipConfig | None = None) -> None:
        self.radius = float(radius)
        self.max_linear_speed = float(max_linear_speed)
        self.max_angular_speed = float(max_angular_speed)
        self.collision_tolerance = float(collision_tolerance)
        odo = odometry or OdometryNoiseConfig()
        self.alphas = (odo.alpha1, odo.alpha2, odo.alpha3, odo.alpha4)
        self.min_variance = odo.min_variance
        self.slip = slip or SlipConfig()
        self.slip_left = 0

    @classmethod
    def from_config(cls, config: RobotConfig) -> DiffDriveRobot:
        """Build from a :class:`~pulslam.sims.config.RobotConfig`."""
        return cls(config.radius, config.max_linear_speed, config.max_angular_speed,
                   config.collision_tolerance, config.odometry, config.slip)

    def reset(self) -> None:
        """Clear the fault state (no slip burst in progress)."""
        self.slip_left = 0

    def clip(self, v: float, omega: float) -> tuple[float, float]:
        """Commands clipped to the robot's speed limits."""
        v = min(max(v, -self.max_linear_speed), self.max_linear_speed)
        omega = min(max(omega, -self.max_angular_speed), self.max_angular_speed)
        return v, omega

    def slip_state(self, rng: np.random.Generator) -> tuple[float, bool]:
        """Advance the slip-burst state by one step: ``(keep, slipping)``.

        ``keep`` is the fraction of the commanded motion the robot really makes.
        """
        if self.slip.probability <= 0.0:
            return 1.0, False
        if self.slip_left == 0 and rng.random() < self.slip.probability:
            self.slip_left = self.slip.steps
        if self.slip_left == 0:
            return 1.0, False
        self.slip_left -= 1
        return 1.0 - self.slip.factor, True

    def step(self, safe: NDArray[np.float32], origin: FloatArray, resolution: float,
             pose: FloatArray, v: float, omega: float, dt: float,
             rng: np.random.Generator) -> tuple[FloatArray, bool, FloatArray, FloatArray]:
        """Move one step from ``pose`` with commands ``(v, omega)`` (clipped).

        Returns ``(new_pose (3,), collided, odometry delta (3,), odometry covariance (3, 3))``.
        """
        v, omega = self.clip(v, omega)
        keep, slipping = self.slip_state(rng)
        x0, y0, th0 = float(pose[0]), float(pose[1]), float(pose[2])
        x1, y1, th1, collided = move(safe, float(origin[0]), float(origin[1]), resolution,
                                     x0, y0, th0, v * keep, omega * keep, dt, self.radius,
                                     self.collision_tolerance)
        if slipping and not collided:
            # the encoders count the full commanded motion of the spinning wheels
            ex, ey, eth = arc_pose(0.0, 0.0, 0.0, v, omega, dt)
        else:
            ex, ey, eth = relative_motion(x0, y0, th0, x1, y1, th1)
        n = rng.standard_normal(3)
        delta = np.empty(3)
        cov = np.empty((3, 3))
        a1, a2, a3, a4 = self.alphas
        odometry_sample(ex, ey, eth, a1, a2, a3, a4, n[0], n[1], n[2], self.min_variance,
                        delta, cov)
        return np.array([x1, y1, th1]), bool(collided), delta, cov

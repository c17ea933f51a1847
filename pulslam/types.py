"""Data types shared by the simulator and the SLAM stack.

Conventions: SI units (metres, seconds, radians); poses are ``(x, y, theta)`` in the world
frame with ``theta`` wrapped to (−π, π]; relative motions are expressed in the frame of the
earlier pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
"""A float64 numpy array; its shape and frame are given where it is used."""

Pose = FloatArray
"""A planar pose ``(3,) float64``: ``x`` [m], ``y`` [m], ``theta`` [rad] in the world frame."""


def wrap_angle(theta: float | FloatArray) -> float | FloatArray:
    """Wrap an angle (or array of angles) to (−π, π]."""
    wrapped = np.pi - np.mod(np.pi - np.asarray(theta, dtype=np.float64), 2.0 * np.pi)
    return float(wrapped) if np.ndim(wrapped) == 0 else wrapped


def compose(a: Pose, b: Pose) -> Pose:
    """SE(2) composition ``a ⊕ b``: ``b`` expressed in ``a``'s frame, result in ``a``'s parent."""
    c, s = np.cos(a[2]), np.sin(a[2])
    return np.array(
        [a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], wrap_angle(a[2] + b[2])],
        dtype=np.float64,
    )


def inverse_pose(pose: Pose) -> Pose:
    """SE(2) inverse ``pose⁻¹`` of ``(x, y, θ)``."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    x, y = float(pose[0]), float(pose[1])
    return np.array([-c * x - s * y, s * x - c * y, wrap_angle(-float(pose[2]))])


def between(a: Pose, b: Pose) -> Pose:
    """SE(2) relative pose ``a⁻¹ ⊕ b``: ``b`` expressed in the frame of ``a``."""
    c, s = np.cos(a[2]), np.sin(a[2])
    dx, dy = b[0] - a[0], b[1] - a[1]
    return np.array(
        [c * dx + s * dy, -s * dx + c * dy, wrap_angle(b[2] - a[2])], dtype=np.float64
    )


@dataclass(frozen=True)
class Scan:
    """One planar laser scan.

    Attributes:
        ranges: ``(N,) float64`` metres along each beam; ``inf`` = no return (ROS convention),
            ``nan`` = invalid reading.
        angles: ``(N,) float64`` radians of each beam relative to the robot's heading
            (counter-clockwise positive), in the robot frame.
        time: time stamp in seconds (simulated or log time).
        range_min: smallest valid range of the sensor, metres.
        range_max: largest valid range of the sensor, metres.
    """

    ranges: FloatArray
    angles: FloatArray
    time: float = 0.0
    range_min: float = 0.12
    range_max: float = 3.5

    def points(self) -> FloatArray:
        """``(M, 2) float64`` robot-frame end points of the finite, in-range returns."""
        r = self.ranges
        ok = np.isfinite(r) & (r >= self.range_min) & (r <= self.range_max)
        return np.column_stack((r[ok] * np.cos(self.angles[ok]), r[ok] * np.sin(self.angles[ok])))


@dataclass(frozen=True)
class Odometry:
    """A relative SE(2) motion measured by wheel odometry.

    Attributes:
        delta: ``(3,) float64`` motion ``(dx, dy, dtheta)`` since the previous measurement,
            expressed in the robot frame at the previous time.
        covariance: ``(3, 3) float64`` covariance of ``delta`` (order x, y, theta).
        time: time stamp in seconds of the end of the motion.
    """

    delta: FloatArray
    covariance: FloatArray = field(default_factory=lambda: np.diag([1e-4, 1e-4, 1e-4]))
    time: float = 0.0

"""ROS bags of a 2D lidar robot: message types, data classes and the odometry helpers shared
by reading and writing (see :mod:`pulslam.interop.rosbag`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from pulslam.types import FloatArray, Odometry, Pose, Scan, between, compose, wrap_angle

if TYPE_CHECKING:
    from pulslam.sims.config import OdometryNoiseConfig


LASER_SCAN = "sensor_msgs/msg/LaserScan"
ODOMETRY = "nav_msgs/msg/Odometry"
BagFormat = Literal["ros2", "ros2-mcap", "ros1"]
BAG_FORMATS: tuple[str, ...] = ("ros2", "ros2-mcap", "ros1")

# (row, col) of x, y, yaw in a ROS 6×6 row-major covariance (x y z roll pitch yaw).
_COV6_INDEX = (0, 1, 5)


# --------------------------------------------------------------------------- data


@dataclass(frozen=True)
class OdometryMessage:
    """The planar content of a stream of ``nav_msgs/Odometry`` messages.

    Attributes:
        stamps: ``(M,) float64`` header time stamps, seconds, strictly increasing.
        poses: ``(M, 3) float64`` poses ``(x, y, yaw)`` in the message's ``frame_id``.
        step_covariances: ``(M, 3, 3) float64`` covariance of the motion since the previous
            message (``twist.covariance`` x, y, yaw block × Δt²; row 0 uses Δt of row 1).
    """

    stamps: FloatArray
    poses: FloatArray
    step_covariances: FloatArray


@dataclass(frozen=True)
class BagEpisode:
    """Scans paired with odometry, as SLAM consumes them.

    Attributes:
        scans: one :class:`Scan` per LaserScan message, in time order.
        odometry: one :class:`Odometry` per scan: the motion since the previous scan
            (zero for the first), robot frame of the previous scan.
        stamps: ``(K,) float64`` scan time stamps, s.
        odom_poses: ``(K, 3) float64`` odometry pose interpolated at each scan, odom frame.
        truth: ``(K, 3) float64`` ground-truth pose at each scan (from the ground-truth topic,
            interpolated), or ``None`` when the bag has none.
        topics: ``{topic: message type}`` of every topic in the bag.
    """

    scans: list[Scan]
    odometry: list[Odometry]
    stamps: FloatArray
    odom_poses: FloatArray
    truth: FloatArray | None
    topics: dict[str, str]

    def __len__(self) -> int:
        return len(self.scans)


# --------------------------------------------------------------------------- helpers


def _stamp(msg: Any) -> float:
    """Header stamp of a message in seconds."""
    return float(msg.header.stamp.sec) + 1e-9 * float(msg.header.stamp.nanosec)


def _split_ns(ns: int) -> tuple[int, int]:
    return ns // 1_000_000_000, ns % 1_000_000_000


def _seconds_to_ns(t: float) -> int:
    return round(t * 1e9)


def _cov6_to_planar(cov: Any) -> FloatArray:
    c = np.asarray(cov, dtype=np.float64).reshape(6, 6)
    return c[np.ix_(_COV6_INDEX, _COV6_INDEX)].copy()


def _planar_to_cov6(cov3: FloatArray) -> FloatArray:
    c = np.zeros((6, 6), dtype=np.float64)
    c[np.ix_(_COV6_INDEX, _COV6_INDEX)] = cov3
    return c.reshape(36)


def motion_model_covariance(delta: Pose, noise: OdometryNoiseConfig) -> FloatArray:
    """``(3, 3)`` first-order covariance of a motion ``delta`` under the α₁…α₄ model.

    The motion is decomposed into ``rot1, trans, rot2`` (backwards motion as a negative
    ``trans``); their variances follow :class:`~pulslam.sims.config.OdometryNoiseConfig`
    and are mapped to ``(dx, dy, dθ)`` by the Jacobian of the composition. ``min_variance``
    is added to the diagonal.
    """
    dx, dy, dth = (float(v) for v in delta)
    trans = math.hypot(dx, dy)
    rot1 = math.atan2(dy, dx) if trans > 1e-9 else 0.0
    if math.cos(rot1) < 0.0:  # driving backwards
        trans, rot1 = -trans, float(wrap_angle(rot1 - math.pi))
    rot2 = float(wrap_angle(dth - rot1))
    var = np.array([
        noise.alpha1 * rot1**2 + noise.alpha2 * trans**2,
        noise.alpha3 * trans**2 + noise.alpha4 * (rot1**2 + rot2**2),
        noise.alpha1 * rot2**2 + noise.alpha2 * trans**2,
    ])
    c, s = math.cos(rot1), math.sin(rot1)
    jac = np.array([[-trans * s, c, 0.0], [trans * c, s, 0.0], [1.0, 0.0, 1.0]])
    cov = jac @ np.diag(var) @ jac.T + noise.min_variance * np.eye(3)
    return 0.5 * (cov + cov.T)


def interpolate_poses(
    stamps: FloatArray, poses: FloatArray, t: float
) -> tuple[Pose, int, int, float]:
    """Pose at time ``t`` from a stamped pose stream.

    Returns ``(pose, a, b, s)``: the SE(2) interpolation ``poses[a] ⊕ (s · poses[a]⁻¹ ⊕
    poses[b])`` between the rows around ``t`` (``a == b`` for an exact stamp or outside the
    stream, where the nearest row is used).
    """
    n = stamps.shape[0]
    b = int(np.searchsorted(stamps, t, side="left"))
    if b < n and stamps[b] == t:
        return poses[b].copy(), b, b, 0.0
    if b == 0:
        return poses[0].copy(), 0, 0, 0.0
    if b == n:
        return poses[n - 1].copy(), n - 1, n - 1, 0.0
    a = b - 1
    s = (t - stamps[a]) / (stamps[b] - stamps[a])
    rel = between(poses[a], poses[b])
    return compose(poses[a], s * rel), a, b, float(s)

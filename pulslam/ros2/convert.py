"""ROS messages ↔ pulslam types, in plain NumPy (no ``rclpy`` import here).

The functions read and fill message objects by attribute, so they work on ``rclpy``
messages, on ``rosbags`` messages and on any object with the same fields.

Scans (``sensor_msgs/LaserScan``):

* :func:`scan_from_message` keeps the sensor's own beams for SLAM: beam ``i`` at
  ``angle_min + i·angle_increment``; a finite reading above ``range_max`` and ``±inf``
  become ``inf`` (no return, REP 117); NaN stays an invalid reading.
* :func:`resample_scan` maps any beam count, field of view and range limits onto the
  simulator's lidar layout (``config.sim.lidar``: ``n_beams`` beams over 360° from
  ``angle_min``), which is what the observation ``ŝ_t`` of a policy and the explorers' scan
  checks were built for. Each output beam takes the shortest valid return among the input
  beams binned to it, else the nearest input beam within half a beam spacing. NaN, ``inf``,
  readings beyond the output ``range_max`` and beams the sensor does not cover become
  ``inf`` — the simulator's "nothing within range" (``ŝ = 1``); a return closer than the
  output ``range_min`` becomes the simulator's ``below_min`` value.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pulslam.errors import DataFormatError
from pulslam.types import FloatArray, Pose, Scan, wrap_angle

# (row, col) of x, y, yaw in a ROS 6×6 row-major covariance (x y z roll pitch yaw).
COV6_INDEX = (0, 1, 5)

__all__ = [
    "COV6_INDEX",
    "covariance_to_ros",
    "grid_to_map_fields",
    "map_completeness",
    "odometry_from_message",
    "quaternion_to_yaw",
    "resample_scan",
    "scan_from_message",
    "seconds_to_stamp",
    "stamp_seconds",
    "yaw_to_quaternion",
]


def yaw_to_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """``(qx, qy, qz, qw)`` of a rotation by ``yaw`` radians about z."""
    half = 0.5 * float(yaw)
    return 0.0, 0.0, math.sin(half), math.cos(half)


def quaternion_to_yaw(qx: float, qy: float, qz: float, qw: float) -> float:
    """Yaw in (−π, π] of a quaternion (ZYX Euler yaw; works for slightly tilted ones)."""
    return float(wrap_angle(math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))))


def stamp_seconds(stamp: Any) -> float:
    """``builtin_interfaces/Time`` → seconds."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def seconds_to_stamp(t: float) -> tuple[int, int]:
    """Seconds → ``(sec, nanosec)`` of a ``builtin_interfaces/Time`` (t ≥ 0)."""
    ns = round(float(t) * 1e9)
    return ns // 1_000_000_000, ns % 1_000_000_000


def scan_from_message(msg: Any) -> Scan:
    """A ``LaserScan`` as a :class:`~pulslam.types.Scan` with the sensor's own beams.

    Raises:
        DataFormatError: no beams, a non-finite or zero ``angle_increment``, range limits that
            are not ``0 ≤ range_min < range_max``, or no reading that is a number (all NaN).
    """
    ranges = np.asarray(msg.ranges, dtype=np.float64).copy()
    n = int(ranges.shape[0]) if ranges.ndim == 1 else 0
    stamp = stamp_seconds(msg.header.stamp)
    where = f"LaserScan at t={stamp:.3f} s (frame {msg.header.frame_id!r})"
    if n == 0:
        raise DataFormatError(f"{where}: has 0 beams; a scan needs at least one range")
    inc, amin = float(msg.angle_increment), float(msg.angle_min)
    if not (math.isfinite(inc) and inc != 0.0 and math.isfinite(amin)):
        raise DataFormatError(f"{where}: angle_min {amin!r} / angle_increment {inc!r} must be "
                              "finite, with a non-zero increment")
    rmin, rmax = float(msg.range_min), float(msg.range_max)
    if not (math.isfinite(rmin) and math.isfinite(rmax) and 0.0 <= rmin < rmax):
        raise DataFormatError(f"{where}: range_min {rmin!r} / range_max {rmax!r} must satisfy "
                              "0 <= range_min < range_max")
    if np.all(np.isnan(ranges)):
        raise DataFormatError(f"{where}: all {n} ranges are NaN (no valid reading)")
    with np.errstate(invalid="ignore"):
        ranges[np.isinf(ranges) | (ranges > rmax)] = np.inf
    angles = amin + np.arange(n, dtype=np.float64) * inc
    return Scan(ranges, angles, stamp, rmin, rmax)


def resample_scan(
    scan: Scan,
    n_beams: int,
    angle_min: float,
    range_min: float,
    range_max: float,
    below_min: float = math.nan,
) -> Scan:
    """``scan`` on the simulator's lidar layout (see the module notes).

    Args:
        scan: a scan with any beams (``angles`` in the robot frame, radians).
        n_beams: output beams over 360°, beam ``i`` at ``angle_min + 2π·i/n_beams``.
        angle_min: angle of output beam 0, rad.
        range_min, range_max: output range limits, m.
        below_min: value of a return closer than ``range_min`` (the simulator's default NaN).

    Returns:
        ``(n_beams,)`` ranges, ``inf`` = nothing within ``range_max``; time stamp kept.
    """
    step = 2.0 * math.pi / n_beams
    out_angles = angle_min + step * np.arange(n_beams, dtype=np.float64)
    r = np.asarray(scan.ranges, dtype=np.float64)
    a = np.asarray(scan.angles, dtype=np.float64)
    valid = np.isfinite(r) & (r <= range_max)
    # Each valid return is binned to its nearest output beam; the shortest one wins.
    idx = np.rint(np.mod(a - angle_min, 2.0 * math.pi) / step).astype(np.int64) % n_beams
    binned = np.full(n_beams, np.inf)
    np.minimum.at(binned, idx[valid], r[valid])
    # Output beams between sparser input beams take the nearest input beam within its spacing.
    if a.size > 1:
        spacing = abs(float(np.median(np.diff(a))))
        order = np.argsort(np.mod(a, 2.0 * math.pi))
        sorted_a = np.mod(a[order], 2.0 * math.pi)
        targets = np.mod(out_angles, 2.0 * math.pi)
        pos = np.searchsorted(sorted_a, targets) % a.size
        best = np.full(n_beams, np.inf)
        for cand in (pos, (pos - 1) % a.size):
            src = order[cand]
            gap = np.abs(wrap_angle(targets - sorted_a[cand]))
            ok = valid[src] & (gap <= 0.5 * max(spacing, step) + 1e-12)
            best = np.where(ok, np.minimum(best, np.where(ok, r[src], np.inf)), best)
        binned = np.minimum(binned, best)
    with np.errstate(invalid="ignore"):
        binned[binned < range_min] = below_min
    return Scan(binned, out_angles, scan.time, float(range_min), float(range_max))


def odometry_from_message(msg: Any) -> tuple[float, Pose, FloatArray]:
    """A ``nav_msgs/Odometry`` as ``(stamp [s], pose (3,) (x, y, yaw), twist covariance
    (3, 3) of (vx, vy, ω))``.

    Raises:
        DataFormatError: a pose or orientation that is not finite.
    """
    stamp = stamp_seconds(msg.header.stamp)
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    pose = np.array([float(p.x), float(p.y), quaternion_to_yaw(float(q.x), float(q.y),
                                                               float(q.z), float(q.w))])
    if not np.all(np.isfinite(pose)):
        raise DataFormatError(f"Odometry at t={stamp:.3f} s: pose {pose.tolist()} is not finite")
    cov6 = np.asarray(msg.twist.covariance, dtype=np.float64).reshape(6, 6)
    return stamp, pose, cov6[np.ix_(COV6_INDEX, COV6_INDEX)].copy()


def covariance_to_ros(cov3: FloatArray) -> list[float]:
    """A ``(3, 3)`` (x, y, yaw) covariance as the 36 numbers of a ROS 6×6 covariance."""
    c = np.zeros((6, 6), dtype=np.float64)
    c[np.ix_(COV6_INDEX, COV6_INDEX)] = np.asarray(cov3, dtype=np.float64)
    return [float(v) for v in c.reshape(36)]


def grid_to_map_fields(grid: Any) -> dict[str, Any]:
    """The fields of a ``nav_msgs/OccupancyGrid`` for an occupancy grid.

    Returns ``width``, ``height`` (cells), ``resolution`` (m, rounded to float32 as the
    message stores it), ``origin`` ``(x, y)`` of cell
    (0, 0)'s lower-left corner (m) and ``data``: ``bytes`` of int8, row-major from that
    corner, −1 unknown, 0 free, 100 occupied (``map_server``'s trinary values).
    """
    state = np.ascontiguousarray(grid.state(), dtype=np.int8)
    height, width = state.shape
    return {
        "width": int(width),
        "height": int(height),
        # the message holds float32: what subscribers see (and compute completeness with)
        "resolution": float(np.float32(grid.resolution)),
        "origin": (float(grid.origin[0]), float(grid.origin[1])),
        "data": state.tobytes(),
    }


def map_completeness(
    data: Any, width: int, height: int, resolution: float, origin: tuple[float, float],
    free_centres: FloatArray, mode: str = "observed",
) -> float:
    """Share of a known floor plan's free cells that an ``OccupancyGrid`` knows.

    Args:
        data: the message's ``data`` (int8 values, row-major).
        width, height, resolution, origin: the message's ``info`` (origin = position of
            ``info.origin``; a rotated origin is not supported).
        free_centres: ``(K, 2)`` world positions of the floor plan's free cells, e.g.
            ``world.cell_to_world(np.argwhere(world.free_mask))``.
        mode: ``"observed"`` (known: free or occupied) or ``"free"`` (marked free).
    """
    if isinstance(data, bytes | bytearray | memoryview):
        state = np.frombuffer(data, dtype=np.int8)
    else:
        state = np.asarray(data, dtype=np.int8)
    state = state.reshape(int(height), int(width))
    known = state != -1 if mode == "observed" else state == 0
    pts = np.asarray(free_centres, dtype=np.float64)
    col = np.floor((pts[:, 0] - origin[0]) / resolution).astype(np.int64)
    row = np.floor((pts[:, 1] - origin[1]) / resolution).astype(np.int64)
    inside = (row >= 0) & (row < height) & (col >= 0) & (col < width)
    hits = known[row[inside], col[inside]]
    return float(np.count_nonzero(hits)) / float(max(pts.shape[0], 1))

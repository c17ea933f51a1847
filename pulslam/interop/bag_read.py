"""Reading ROS 1 / ROS 2 bags into scans and odometry (see :mod:`pulslam.interop.rosbag`)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pulslam.errors import DataFormatError, InvalidArgumentError
from pulslam.interop.bag_common import (
    LASER_SCAN,
    ODOMETRY,
    BagEpisode,
    OdometryMessage,
    _cov6_to_planar,
    _stamp,
    interpolate_poses,
    motion_model_covariance,
)
from pulslam.interop.tum import quaternion_to_yaw
from pulslam.types import FloatArray, Odometry, Scan, between

if TYPE_CHECKING:
    from pulslam.sims.config import OdometryNoiseConfig

def _open_reader(bag: Path) -> Any:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    if not bag.exists():
        raise DataFormatError(f"{bag}: no such bag (a ROS 1 .bag file or a ROS 2 bag folder)")
    try:
        reader = AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    except Exception as err:  # rosbags raises its own reader errors per format
        hint = (" (a ROS 1 bag must be a file ending in .bag)"
                if bag.is_file() and bag.suffix != ".bag" else "")
        raise DataFormatError(f"{bag}: cannot be read as a ROS bag: {err}{hint}") from None
    return reader


def bag_topics(bag: str | Path) -> dict[str, str]:
    """``{topic: message type}`` of every topic in ``bag``."""
    reader = _open_reader(Path(bag))
    try:
        return {name: info.msgtype for name, info in reader.topics.items()}
    finally:
        reader.close()


def _topics_text(topics: dict[str, str]) -> str:
    if not topics:
        return "(none)"
    return ", ".join(f"{t} ({m})" for t, m in sorted(topics.items()))


def _messages(reader: Any, bag: Path, topic: str, msgtype: str,
              topics: dict[str, str]) -> list[Any]:
    if topic not in topics:
        raise DataFormatError(f"{bag}: no topic {topic!r}; the bag has: {_topics_text(topics)}")
    if topics[topic] != msgtype:
        raise DataFormatError(f"{bag}: topic {topic!r} holds {topics[topic]}, expected {msgtype}")
    connections = [c for c in reader.connections if c.topic == topic]
    return [reader.deserialize(raw, conn.msgtype)
            for conn, _, raw in reader.messages(connections=connections)]


def _odometry_stream(msgs: list[Any], bag: Path, topic: str) -> OdometryMessage:
    if not msgs:
        raise DataFormatError(f"{bag}: topic {topic!r} has no messages")
    stamps = np.array([_stamp(m) for m in msgs], dtype=np.float64)
    order = np.argsort(stamps, kind="stable")
    stamps = stamps[order]
    keep = np.ones(stamps.shape[0], dtype=bool)
    keep[:-1] = np.diff(stamps) > 0  # of equal stamps keep the last
    idx = order[keep]
    stamps = stamps[keep]
    poses = np.empty((idx.size, 3), dtype=np.float64)
    twist_cov = np.empty((idx.size, 3, 3), dtype=np.float64)
    for k, i in enumerate(idx.tolist()):
        m = msgs[i]
        p, q = m.pose.pose.position, m.pose.pose.orientation
        poses[k] = (p.x, p.y, quaternion_to_yaw(np.array([[q.x, q.y, q.z, q.w]]))[0])
        twist_cov[k] = _cov6_to_planar(m.twist.covariance)
    dt = np.diff(stamps)
    dt = np.concatenate((dt[:1], dt)) if dt.size else np.zeros(1)
    step_cov = twist_cov * (dt**2)[:, None, None]
    return OdometryMessage(stamps, poses, step_cov)


def _laser_scan(msg: Any) -> Scan:
    ranges = np.asarray(msg.ranges, dtype=np.float64).copy()
    n = ranges.shape[0]
    angles = float(msg.angle_min) + np.arange(n, dtype=np.float64) * float(msg.angle_increment)
    range_max = float(msg.range_max)
    with np.errstate(invalid="ignore"):
        ranges[ranges > range_max] = np.inf
    return Scan(ranges, angles, _stamp(msg), float(msg.range_min), range_max)


def _is_spd(cov: FloatArray) -> bool:
    try:
        np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        return False
    return True


def _interval_covariance(odom: OdometryMessage, t0: float, t1: float) -> FloatArray:
    """Sum of the message increment covariances overlapping ``(t0, t1]``, by overlap."""
    stamps = odom.stamps
    cov = np.zeros((3, 3), dtype=np.float64)
    first = int(np.searchsorted(stamps, t0, side="right"))
    last = min(int(np.searchsorted(stamps, t1, side="left")), stamps.shape[0] - 1)
    for m in range(max(first, 1), last + 1):
        lo, hi = stamps[m - 1], stamps[m]
        overlap = min(hi, t1) - max(lo, t0)
        if overlap > 0:
            cov += odom.step_covariances[m] * (overlap / (hi - lo))
    return cov


def read_bag(
    bag: str | Path,
    *,
    scan_topic: str = "/scan",
    odom_topic: str = "/odom",
    max_dt: float = 0.1,
    truth_topic: str | None = "/ground_truth",
    noise: OdometryNoiseConfig | None = None,
) -> BagEpisode:
    """Read a bag's scans and pair each with the odometry at its time stamp.

    Args:
        bag: a ROS 1 ``.bag`` file or a ROS 2 bag folder (sqlite3 or mcap).
        scan_topic: the ``sensor_msgs/msg/LaserScan`` topic.
        odom_topic: the ``nav_msgs/msg/Odometry`` topic.
        max_dt: largest gap, s, between a scan and each odometry message used for it.
        truth_topic: optional ``nav_msgs/msg/Odometry`` ground-truth topic; used when the bag
            has it (``None`` = never).
        noise: motion model for bags without twist covariances (default: the simulator's).

    Raises:
        DataFormatError: not a bag, a topic missing (the message lists the bag's topics) or
            of the wrong type, no messages, or a scan without odometry within ``max_dt``.
    """
    if not (max_dt > 0 and math.isfinite(max_dt)):
        raise InvalidArgumentError(f"max_dt {max_dt!r}: must be a positive number of seconds")
    bag = Path(bag)
    reader = _open_reader(bag)
    try:
        topics = {name: info.msgtype for name, info in reader.topics.items()}
        scan_msgs = _messages(reader, bag, scan_topic, LASER_SCAN, topics)
        odom = _odometry_stream(_messages(reader, bag, odom_topic, ODOMETRY, topics), bag,
                                odom_topic)
        truth_stream = None
        if truth_topic is not None and topics.get(truth_topic) == ODOMETRY:
            truth_stream = _odometry_stream(
                _messages(reader, bag, truth_topic, ODOMETRY, topics), bag, truth_topic)
    finally:
        reader.close()
    if not scan_msgs:
        raise DataFormatError(f"{bag}: topic {scan_topic!r} has no messages")
    scans = sorted((_laser_scan(m) for m in scan_msgs), key=lambda s: s.time)
    stamps = np.array([s.time for s in scans], dtype=np.float64)

    if noise is None:
        from pulslam.sims.config import OdometryNoiseConfig

        noise = OdometryNoiseConfig()
    use_twist = bool(np.any(odom.step_covariances != 0.0))
    odom_poses = np.empty((len(scans), 3), dtype=np.float64)
    for k, t in enumerate(stamps.tolist()):
        pose, a, b, _ = interpolate_poses(odom.stamps, odom.poses, t)
        gap = max(abs(t - odom.stamps[a]), abs(odom.stamps[b] - t))
        if gap > max_dt:
            raise DataFormatError(
                f"{bag}: scan {k} at t = {t:.9f} s has no odometry on {odom_topic!r} within "
                f"max_dt = {max_dt} s (nearest used message {gap:.3f} s away; odometry spans "
                f"{odom.stamps[0]:.3f} … {odom.stamps[-1]:.3f} s); raise --max-dt or check "
                "the time stamps"
            )
        odom_poses[k] = pose
    odometry: list[Odometry] = []
    for k in range(len(scans)):
        if k == 0:
            delta = np.zeros(3, dtype=np.float64)
            cov = noise.min_variance * np.eye(3)
        else:
            delta = between(odom_poses[k - 1], odom_poses[k])
            if use_twist:
                cov = _interval_covariance(odom, stamps[k - 1], stamps[k])
                if not _is_spd(cov):  # e.g. outside the odometry's time span
                    cov = cov + noise.min_variance * np.eye(3)
            else:
                cov = motion_model_covariance(delta, noise)
        odometry.append(Odometry(delta, cov, float(stamps[k])))
    truth = None
    if truth_stream is not None:
        truth = np.array([interpolate_poses(truth_stream.stamps, truth_stream.poses, t)[0]
                          for t in stamps.tolist()])
    return BagEpisode(scans, odometry, stamps, odom_poses, truth, topics)


def read_scan_odometry(
    bag: str | Path, scan_topic: str = "/scan", odom_topic: str = "/odom", max_dt: float = 0.1
) -> list[tuple[Scan, Odometry]]:
    """``[(scan, odometry since the previous scan), …]`` of a bag (see :func:`read_bag`)."""
    ep = read_bag(bag, scan_topic=scan_topic, odom_topic=odom_topic, max_dt=max_dt,
                  truth_topic=None)
    return list(zip(ep.scans, ep.odometry, strict=True))

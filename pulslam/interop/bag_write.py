"""Writing a simulated episode as a ROS 1 / ROS 2 bag (see :mod:`pulslam.interop.rosbag`)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pulslam.errors import InvalidArgumentError, ResultsError
from pulslam.interop.bag_common import (
    BAG_FORMATS,
    LASER_SCAN,
    ODOMETRY,
    BagFormat,
    _planar_to_cov6,
    _seconds_to_ns,
    _split_ns,
)
from pulslam.interop.tum import yaw_to_quaternion
from pulslam.types import FloatArray, Pose, Scan, compose

if TYPE_CHECKING:
    from pulslam.sims.simulator import SimStep

def _time_msg(ts: Any, ns: int) -> Any:
    sec, nanosec = _split_ns(ns)
    return ts.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


def _header(ts: Any, ns: int, frame: str, ros1: bool, seq: int) -> Any:
    header_cls = ts.types["std_msgs/msg/Header"]
    if ros1:
        return header_cls(seq=seq, stamp=_time_msg(ts, ns), frame_id=frame)
    return header_cls(stamp=_time_msg(ts, ns), frame_id=frame)


def _odometry_msg(ts: Any, ns: int, frame: str, child: str, pose: Pose, pose_cov: FloatArray,
                  twist: FloatArray, twist_cov: FloatArray, ros1: bool, seq: int) -> Any:
    t = ts.types
    q = yaw_to_quaternion(np.array([pose[2]]))[0]
    return t[ODOMETRY](
        header=_header(ts, ns, frame, ros1, seq),
        child_frame_id=child,
        pose=t["geometry_msgs/msg/PoseWithCovariance"](
            pose=t["geometry_msgs/msg/Pose"](
                position=t["geometry_msgs/msg/Point"](x=float(pose[0]), y=float(pose[1]), z=0.0),
                orientation=t["geometry_msgs/msg/Quaternion"](
                    x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])),
            ),
            covariance=_planar_to_cov6(pose_cov),
        ),
        twist=t["geometry_msgs/msg/TwistWithCovariance"](
            twist=t["geometry_msgs/msg/Twist"](
                linear=t["geometry_msgs/msg/Vector3"](x=float(twist[0]), y=float(twist[1]),
                                                      z=0.0),
                angular=t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=float(twist[2])),
            ),
            covariance=_planar_to_cov6(twist_cov),
        ),
    )


def _scan_msg(ts: Any, ns: int, scan: Scan, scan_time: float, ros1: bool, seq: int) -> Any:
    angles = np.asarray(scan.angles, dtype=np.float64)
    n = angles.shape[0]
    increment = (angles[-1] - angles[0]) / (n - 1) if n > 1 else 0.0
    return ts.types[LASER_SCAN](
        header=_header(ts, ns, "base_scan", ros1, seq),
        angle_min=float(angles[0]),
        angle_max=float(angles[-1]),
        angle_increment=float(increment),
        time_increment=0.0,
        scan_time=float(scan_time),
        range_min=float(scan.range_min),
        range_max=float(scan.range_max),
        ranges=np.asarray(scan.ranges, dtype=np.float32),
        intensities=np.zeros(0, dtype=np.float32),
    )


def write_episode_bag(
    path: str | Path,
    steps: Sequence[SimStep],
    *,
    fmt: BagFormat = "ros2",
    start_time: float = 0.0,
    scan_topic: str = "/scan",
    odom_topic: str = "/odom",
    truth_topic: str = "/ground_truth",
    force: bool = False,
    ros2_version: int = 8,
) -> Path:
    """Write a simulated episode as a bag and return its path.

    Args:
        path: the bag (a folder for ROS 2, a ``.bag`` file for ROS 1); must not exist unless
            ``force`` (then it is replaced).
        steps: ``SimStep`` of the reset followed by those of every step, in time order; the
            first one's odometry is ignored (the odometry pose starts at its true pose).
        fmt: ``"ros2"`` (sqlite3), ``"ros2-mcap"`` or ``"ros1"``.
        start_time: header stamp of the first step, s (simulated time is added to it).
        scan_topic, odom_topic, truth_topic: topic names.
        force: replace an existing bag.
        ros2_version: ROS 2 bag metadata version, 8 (Iron and later read it) or 9 (Jazzy
            and later) — the two ``rosbags`` writes. ROS 2 Humble reads only up to version 5;
            there, ``ros2 bag reindex BAG`` rebuilds the metadata.

    The bag is written next to ``path`` under a temporary name and renamed when complete, so
    an interrupted run never leaves a half-written bag at ``path``.
    """
    import shutil
    import tempfile

    from rosbags.typesys import Stores, get_typestore

    if fmt not in BAG_FORMATS:
        raise InvalidArgumentError(f"bag format {fmt!r}: expected one of {', '.join(BAG_FORMATS)}")
    if ros2_version not in (8, 9):
        raise InvalidArgumentError(f"ros2_version {ros2_version!r}: rosbags writes 8 or 9")
    if not steps:
        raise InvalidArgumentError("an episode needs at least one step")
    path = Path(path)
    ros1 = fmt == "ros1"
    if ros1 and path.suffix != ".bag":
        raise InvalidArgumentError(f"{path}: a ROS 1 bag's name must end in .bag")
    if path.exists() and not force:
        raise ResultsError(f"{path}: exists; pass --force to overwrite")
    ts = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp_dir = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=path.parent))
    tmp = tmp_dir / path.name
    try:
        if ros1:
            from rosbags.rosbag1 import Writer as Writer1

            writer: Any = Writer1(tmp)
        else:
            from rosbags.rosbag2 import StoragePlugin, Writer

            plugin = StoragePlugin.MCAP if fmt == "ros2-mcap" else StoragePlugin.SQLITE3
            writer = Writer(tmp, version=ros2_version,  # type: ignore[arg-type]
                            storage_plugin=plugin)
        serialize = ts.serialize_ros1 if ros1 else ts.serialize_cdr
        with writer:
            conn_scan = writer.add_connection(scan_topic, LASER_SCAN, typestore=ts)
            conn_odom = writer.add_connection(odom_topic, ODOMETRY, typestore=ts)
            conn_truth = writer.add_connection(truth_topic, ODOMETRY, typestore=ts)
            odom_pose = np.asarray(steps[0].true_pose, dtype=np.float64).copy()
            odom_cov = np.zeros((3, 3), dtype=np.float64)
            prev_ns = None
            for seq, s in enumerate(steps):
                ns = _seconds_to_ns(start_time + float(s.time))
                if prev_ns is not None and ns <= prev_ns:
                    raise InvalidArgumentError(f"step {seq}: time {s.time} s does not increase")
                if seq == 0:
                    delta = np.zeros(3)
                    step_cov = np.asarray(s.odometry.covariance, dtype=np.float64)
                    dt = float(steps[1].time - steps[0].time) if len(steps) > 1 else 1.0
                else:
                    delta = np.asarray(s.odometry.delta, dtype=np.float64)
                    step_cov = np.asarray(s.odometry.covariance, dtype=np.float64)
                    assert prev_ns is not None
                    dt = (ns - prev_ns) * 1e-9  # the stamps the reader will see
                    odom_pose = compose(odom_pose, delta)
                    odom_cov = odom_cov + step_cov  # a plain accumulation, for display tools
                prev_ns = ns
                scan_time = dt
                odom_msg = _odometry_msg(ts, ns, "odom", "base_footprint", odom_pose, odom_cov,
                                         delta / dt, step_cov / dt**2, ros1, seq)
                truth_msg = _odometry_msg(ts, ns, "map", "base_footprint",
                                          np.asarray(s.true_pose), np.zeros((3, 3)),
                                          np.zeros(3), np.zeros((3, 3)), ros1, seq)
                writer.write(conn_odom, ns, bytes(serialize(odom_msg, ODOMETRY)))
                writer.write(conn_truth, ns, bytes(serialize(truth_msg, ODOMETRY)))
                writer.write(conn_scan, ns,
                             bytes(serialize(_scan_msg(ts, ns, s.scan, scan_time, ros1, seq),
                                             LASER_SCAN)))
        if path.exists():
            if path.is_dir():
                shutil.rmtree(path)
            else:
                path.unlink()
        tmp.rename(path)
    finally:
        shutil.rmtree(tmp_dir, ignore_errors=True)
    return path

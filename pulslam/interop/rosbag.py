"""ROS 1 / ROS 2 bags of a 2D lidar robot, through the pure-Python ``rosbags`` package.

Reading (:func:`read_bag`) works on ROS 1 ``.bag`` files and ROS 2 bag folders (sqlite3 or
mcap storage) holding ``sensor_msgs/msg/LaserScan`` and ``nav_msgs/msg/Odometry``. Each scan
is paired with the odometry at its header time stamp:

* the odometry pose at a scan time ``t`` is interpolated between the two odometry messages
  around it, ``o(t) = o_a ⊕ (s · (o_a⁻¹ ⊕ o_b))`` with ``s = (t − t_a)/(t_b − t_a)``; a
  message with exactly the scan's stamp is taken as it is; a scan before the first or after
  the last odometry message takes the nearest one. Both used messages must lie within
  ``max_dt`` seconds of the scan, else :class:`~pulslam.errors.DataFormatError`;
* the :class:`~pulslam.types.Odometry` handed to SLAM is the motion between consecutive
  scans, ``o(t_{k−1})⁻¹ ⊕ o(t_k)`` (robot frame at the earlier scan); the first scan gets a
  zero motion;
* its covariance is the sum, over the odometry messages inside the interval, of each
  message's increment covariance ``twist.covariance × Δt²`` (x, y, yaw block; each message
  counted by the fraction of its interval that lies inside; ``min_variance`` is added to the
  diagonal when that sum is not positive definite). A bag whose twist covariances are all
  zero gets the α₁…α₄ motion model of ``config.sim.robot.odometry`` instead.

Scans: beam ``i`` is at ``angle_min + i · angle_increment`` (robot frame); ranges are
float32 in ROS and become float64; a reading above ``range_max`` becomes ``inf`` (no return,
REP 117), ``nan`` stays invalid.

Writing (:func:`write_episode_bag`) stores a simulated episode as a ROS 2 bag (or ROS 1)
with ``/scan`` (LaserScan, frame ``base_scan``), ``/odom`` (Odometry ``odom`` →
``base_footprint``: the dead-reckoned pose, twist = motion / Δt, twist covariance = the
step's motion covariance / Δt²) and ``/ground_truth`` (Odometry ``map`` → ``base_footprint``,
the simulator's true pose). The ``odom`` frame coincides with the world frame at the start
of the episode, so a SLAM run on the bag and one online on the episode share a frame.

Time: header stamps are ``start_time + simulated time`` (seconds, stored as integer
nanoseconds); the bag's receive time equals the header stamp.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from pulslam.atomic import write_json
from pulslam.errors import DataFormatError, InvalidArgumentError, ResultsError
from pulslam.interop.tum import quaternion_to_yaw, write_tum, yaw_to_quaternion
from pulslam.types import FloatArray, Odometry, Pose, Scan, between, compose, wrap_angle

if TYPE_CHECKING:
    from pulslam.config import PulslamConfig
    from pulslam.sims.config import OdometryNoiseConfig
    from pulslam.sims.simulator import SimStep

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


# --------------------------------------------------------------------------- reading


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


# --------------------------------------------------------------------------- writing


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


# --------------------------------------------------------------------------- SLAM on a bag


def run_bag_slam(
    bag: Path,
    out: Path,
    *,
    backend: str,
    config: PulslamConfig,
    scan_topic: str = "/scan",
    odom_topic: str = "/odom",
    max_dt: float = 0.1,
    truth_topic: str | None = "/ground_truth",
) -> dict[str, Any]:
    """``pulslam slam --bag``: run a SLAM backend over a bag and write the results to ``out``.

    The backend starts at the odometry pose of the first scan (so the map frame is the
    ``odom`` frame at that time) and then consumes every scan with the odometry since the
    previous one. Writes ``trajectory.tum`` (the backend's final trajectory, one pose per
    scan), ``odometry.tum`` (odometry at the scans), ``ground_truth.tum`` (when the bag has
    it), ``map.pgm`` + ``map.yaml`` (ROS ``map_server``, loadable by
    :func:`pulslam.sims.load_world`) and ``summary.json``, and returns the summary.
    """
    import inspect

    from pulslam.slam.base import make_backend

    start = time.perf_counter()
    ep = read_bag(bag, scan_topic=scan_topic, odom_topic=odom_topic, max_dt=max_dt,
                  truth_topic=truth_topic, noise=config.sim.robot.odometry)
    if backend == "oracle" and ep.truth is None:
        raise DataFormatError(f"{bag}: the oracle backend needs a ground-truth topic "
                              f"({truth_topic!r}); the bag has: {_topics_text(ep.topics)}")
    slam = make_backend(backend, config.slam)
    truth = ep.truth
    first = truth[0] if backend == "oracle" and truth is not None else ep.odom_poses[0]
    if "scan" in inspect.signature(slam.reset).parameters:
        slam.reset(first, scan=ep.scans[0])  # type: ignore[call-arg]
    else:
        slam.reset(first)
    read_s = time.perf_counter() - start
    degraded = 0
    for k in range(1, len(ep)):
        est = slam.update(ep.scans[k], ep.odometry[k],
                          None if truth is None else truth[k])
        degraded += int(est.degraded)
    trajectory = slam.trajectory()
    slam_s = time.perf_counter() - start - read_s
    out = Path(out)
    write_tum(out / "trajectory.tum", ep.stamps, trajectory)
    write_tum(out / "odometry.tum", ep.stamps, ep.odom_poses)
    files = ["trajectory.tum", "odometry.tum", "map.pgm", "map.yaml", "summary.json"]
    if truth is not None:
        write_tum(out / "ground_truth.tum", ep.stamps, truth)
        files.insert(2, "ground_truth.tum")
    slam.grid.save_ros_map(out / "map")
    summary: dict[str, Any] = {
        "bag": str(bag),
        "backend": backend,
        "scan_topic": scan_topic,
        "odom_topic": odom_topic,
        "scans": len(ep),
        "duration_s": float(ep.stamps[-1] - ep.stamps[0]),
        "final_pose": trajectory[-1].tolist(),
        "path_length_m": float(np.sum(np.linalg.norm(np.diff(trajectory[:, :2], axis=0),
                                                     axis=1))),
        "degraded_updates": degraded,
        "known_area_m2": float(slam.grid.known_area),
        "read_time_s": read_s,
        "slam_time_s": slam_s,
        "files": files,
    }
    if truth is not None:
        summary["ate_rmse_m"] = _rmse(trajectory, truth)
        summary["odometry_ate_rmse_m"] = _rmse(ep.odom_poses, truth)
    write_json(out / "summary.json", summary)
    return summary


def _rmse(a: FloatArray, b: FloatArray) -> float:
    d = a[:, :2] - b[:, :2]
    return float(np.sqrt(np.mean(np.sum(d * d, axis=1))))

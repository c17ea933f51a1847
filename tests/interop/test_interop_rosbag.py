"""ROS bags: simulated episodes written and read back (ROS 2 sqlite3 / mcap, ROS 1), pairing
by time stamp, SLAM on a bag vs online, the map round trip and bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pulslam.config import load_config
from pulslam.errors import DataFormatError
from pulslam.interop.recording import simulate_episode
from pulslam.interop.rosbag import (
    LASER_SCAN,
    ODOMETRY,
    bag_topics,
    motion_model_covariance,
    read_bag,
    read_scan_odometry,
    run_bag_slam,
    write_episode_bag,
)
from pulslam.interop.tum import read_tum
from pulslam.sims import load_world
from pulslam.sims.config import OdometryNoiseConfig
from pulslam.slam.base import make_backend
from pulslam.types import between, compose

N_STEPS = 60


@pytest.fixture(scope="module")
def episode():
    return simulate_episode(load_world("env1"), n_steps=N_STEPS, seed=3)


@pytest.fixture(scope="module")
def ros2_bag(episode, tmp_path_factory):
    return write_episode_bag(tmp_path_factory.mktemp("bags") / "episode", episode)


def _online(backend: str, episode, cfg):
    slam = make_backend(backend, cfg.slam)
    slam.reset(episode[0].true_pose, scan=episode[0].scan)
    for s in episode[1:]:
        slam.update(s.scan, s.odometry, s.true_pose)
    return slam


@pytest.mark.parametrize("fmt", ["ros2", "ros2-mcap", "ros1"])
def test_episode_round_trip_gives_same_scans_and_odometry(episode, tmp_path, fmt):
    path = write_episode_bag(tmp_path / ("ep.bag" if fmt == "ros1" else "ep"), episode, fmt=fmt)
    assert bag_topics(path) == {"/scan": LASER_SCAN, "/odom": ODOMETRY,
                                "/ground_truth": ODOMETRY}
    ep = read_bag(path)
    assert len(ep) == N_STEPS + 1
    for got, step in zip(ep.scans, episode, strict=True):
        # LaserScan ranges are float32: the round trip is exact to that rounding
        np.testing.assert_array_equal(got.ranges, step.scan.ranges.astype(np.float32))
        np.testing.assert_allclose(got.angles, step.scan.angles, atol=2e-6, rtol=0)
        assert got.time == pytest.approx(step.time, abs=1e-9)
        assert (got.range_min, got.range_max) == pytest.approx(
            (step.scan.range_min, step.scan.range_max), rel=1e-7)
    for got, step in zip(ep.odometry[1:], episode[1:], strict=True):
        np.testing.assert_allclose(got.delta, step.odometry.delta, atol=1e-12, rtol=0)
        np.testing.assert_allclose(got.covariance, step.odometry.covariance, rtol=1e-9,
                                   atol=1e-18)
        assert got.time == pytest.approx(step.odometry.time, abs=1e-9)
    np.testing.assert_array_equal(ep.odometry[0].delta, np.zeros(3))
    np.testing.assert_allclose(ep.truth, [s.true_pose for s in episode], atol=1e-12, rtol=0)
    pairs = read_scan_odometry(path)
    assert len(pairs) == N_STEPS + 1
    np.testing.assert_array_equal(pairs[5][1].delta, ep.odometry[5].delta)


def test_bag_slam_equals_online_slam_odometry_backend(episode, ros2_bag, tmp_path):
    cfg = load_config()
    online = _online("odometry", episode, cfg)
    summary = run_bag_slam(ros2_bag, tmp_path, backend="odometry", config=cfg,
                           scan_topic="/scan", odom_topic="/odom", max_dt=0.1)
    stamps, traj = read_tum(tmp_path / "trajectory.tum")
    np.testing.assert_allclose(traj, online.trajectory(), atol=1e-9, rtol=0)
    np.testing.assert_allclose(stamps, [s.time for s in episode], atol=1e-9)
    assert summary["scans"] == N_STEPS + 1
    truth = np.array([s.true_pose for s in episode])
    err = np.sqrt(np.mean(np.sum((online.trajectory()[:, :2] - truth[:, :2]) ** 2, axis=1)))
    assert summary["ate_rmse_m"] == pytest.approx(err, abs=1e-9)
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["final_pose"] == pytest.approx(summary["final_pose"])


def test_bag_slam_equals_online_slam_gtsam_backend(episode, ros2_bag, tmp_path):
    pytest.importorskip("gtsam")
    cfg = load_config()
    online = _online("gtsam", episode, cfg)
    run_bag_slam(ros2_bag, tmp_path, backend="gtsam", config=cfg, scan_topic="/scan",
                 odom_topic="/odom", max_dt=0.1)
    _, traj = read_tum(tmp_path / "trajectory.tum")
    # the bag's float32 ranges move scan points by < 1e-6 m; measured: the trajectories
    # differ by ~1e-7 m / rad over 200 steps
    np.testing.assert_allclose(traj, online.trajectory(), atol=1e-5, rtol=0)


def test_slam_map_round_trips_as_a_world(ros2_bag, tmp_path):
    cfg = load_config()
    slam = make_backend("odometry", cfg.slam)
    ep = read_bag(ros2_bag)
    slam.reset(ep.odom_poses[0], scan=ep.scans[0])
    for scan, odom in zip(ep.scans[1:], ep.odometry[1:], strict=True):
        slam.update(scan, odom)
    run_bag_slam(ros2_bag, tmp_path, backend="odometry", config=cfg, scan_topic="/scan",
                 odom_topic="/odom", max_dt=0.1)
    world = load_world(tmp_path / "map.yaml")
    grid = slam.grid
    from pulslam.slam.grid import FREE

    assert world.resolution == pytest.approx(grid.resolution)
    np.testing.assert_allclose(world.origin, grid.origin[:2], atol=1e-12)
    np.testing.assert_array_equal(world.occupancy, grid.state() != FREE)
    assert world.occupancy.sum() < world.occupancy.size  # free space was mapped


def test_missing_topic_lists_the_bag_topics(ros2_bag):
    with pytest.raises(DataFormatError, match=r"no topic '/laser'; the bag has: "
                       r"/ground_truth \(nav_msgs/msg/Odometry\), /odom \(nav_msgs/msg/"
                       r"Odometry\), /scan \(sensor_msgs/msg/LaserScan\)"):
        read_bag(ros2_bag, scan_topic="/laser")
    with pytest.raises(DataFormatError, match=r"topic '/scan' holds sensor_msgs/msg/LaserScan, "
                       r"expected nav_msgs/msg/Odometry"):
        read_bag(ros2_bag, odom_topic="/scan")


def test_not_a_bag(tmp_path):
    (tmp_path / "x.bag").write_text("hello")
    with pytest.raises(DataFormatError, match="cannot be read as a ROS bag"):
        read_bag(tmp_path / "x.bag")
    with pytest.raises(DataFormatError, match="no such bag"):
        read_bag(tmp_path / "missing")
    (tmp_path / "x.dat").write_text("hello")
    with pytest.raises(DataFormatError, match=r"must be a file ending in \.bag"):
        read_bag(tmp_path / "x.dat")


def test_writer_refuses_existing_bag_and_bad_ros1_name(episode, tmp_path):
    from pulslam.errors import InvalidArgumentError, ResultsError

    path = write_episode_bag(tmp_path / "a", episode[:3])
    with pytest.raises(ResultsError, match="pass --force"):
        write_episode_bag(path, episode[:3])
    write_episode_bag(path, episode[:5], force=True)
    assert len(read_bag(path)) == 5
    with pytest.raises(InvalidArgumentError, match=r"must end in \.bag"):
        write_episode_bag(tmp_path / "b", episode[:3], fmt="ros1")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a"]  # no temporary left behind


# ---------------------------------------------------------------- a foreign bag, written by hand


def _foreign_bag(path: Path, scan_times, odom_times, odom_pose_at, twist_cov=None) -> Path:
    """A ROS 2 bag written with rosbags directly: LaserScans and Odometry at given times."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    t = ts.types

    def stamp(sec: float):
        ns = round(sec * 1e9)
        return t["std_msgs/msg/Header"](
            stamp=t["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
            frame_id="x")

    with Writer(path, version=9) as writer:
        c_scan = writer.add_connection("/base_scan", LASER_SCAN, typestore=ts)
        c_odom = writer.add_connection("/wheel_odom", ODOMETRY, typestore=ts)
        for ts_scan in scan_times:
            msg = t[LASER_SCAN](
                header=stamp(ts_scan), angle_min=-1.5, angle_max=1.5, angle_increment=1.0,
                time_increment=0.0, scan_time=0.1, range_min=0.1, range_max=10.0,
                ranges=np.array([1.0, 20.0, np.inf, np.nan], dtype=np.float32),
                intensities=np.zeros(0, dtype=np.float32))
            writer.write(c_scan, round(ts_scan * 1e9), ts.serialize_cdr(msg, LASER_SCAN))
        for ts_odom in odom_times:
            x, y, th = odom_pose_at(ts_odom)
            cov = np.zeros(36) if twist_cov is None else twist_cov
            msg = t[ODOMETRY](
                header=stamp(ts_odom), child_frame_id="base",
                pose=t["geometry_msgs/msg/PoseWithCovariance"](
                    pose=t["geometry_msgs/msg/Pose"](
                        position=t["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
                        orientation=t["geometry_msgs/msg/Quaternion"](
                            x=0.0, y=0.0, z=np.sin(th / 2), w=np.cos(th / 2))),
                    covariance=np.zeros(36)),
                twist=t["geometry_msgs/msg/TwistWithCovariance"](
                    twist=t["geometry_msgs/msg/Twist"](
                        linear=t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                        angular=t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)),
                    covariance=cov))
            writer.write(c_odom, round(ts_odom * 1e9), ts.serialize_cdr(msg, ODOMETRY))
    return path


def test_odometry_is_interpolated_at_scan_stamps(tmp_path):
    # straight drive along a line at 45°, 0.5 m/s: SE(2) interpolation is exact for it
    def pose_at(t):
        return (0.5 * t * np.cos(0.8), 0.5 * t * np.sin(0.8), 0.8)

    scans = [10.05, 10.25, 10.45, 10.65]
    odom = np.round(np.arange(10.0, 10.75, 0.1), 9)
    bag = _foreign_bag(tmp_path / "b", scans, odom, pose_at)
    ep = read_bag(bag, scan_topic="/base_scan", odom_topic="/wheel_odom", max_dt=0.06)
    np.testing.assert_allclose(ep.odom_poses, [pose_at(t) for t in scans], atol=1e-9)
    assert ep.truth is None
    for k in range(1, 4):
        np.testing.assert_allclose(ep.odometry[k].delta, [0.1, 0.0, 0.0], atol=1e-9)
        # all twist covariances are zero → the α motion model
        np.testing.assert_allclose(ep.odometry[k].covariance,
                                   motion_model_covariance(ep.odometry[k].delta,
                                                           OdometryNoiseConfig()), rtol=1e-12)
    scan = ep.scans[0]
    np.testing.assert_allclose(scan.angles, [-1.5, -0.5, 0.5, 1.5])
    assert scan.ranges[0] == 1.0 and np.isinf(scan.ranges[1])  # above range_max → no return
    assert np.isinf(scan.ranges[2]) and np.isnan(scan.ranges[3])


def test_interval_covariance_sums_twist_covariances(tmp_path):
    def pose_at(t):
        return (0.2 * t, 0.0, 0.0)

    twist_cov = np.zeros((6, 6))
    twist_cov[0, 0], twist_cov[1, 1], twist_cov[5, 5] = 4.0, 1.0, 9.0
    bag = _foreign_bag(tmp_path / "c", [0.0, 0.2, 0.4, 0.45],
                       np.round(np.arange(0, 0.45, 0.05), 9), pose_at,
                       twist_cov=twist_cov.reshape(36))
    ep = read_bag(bag, scan_topic="/base_scan", odom_topic="/wheel_odom")
    # four odometry increments of Δt = 0.05 s per scan interval: 4 · Σ_twist · Δt²
    np.testing.assert_allclose(ep.odometry[1].covariance, np.diag([4.0, 1.0, 9.0]) * 4 * 0.05**2,
                               rtol=1e-6)
    # the last scan is past the last odometry message: no motion, the variance floor
    np.testing.assert_array_equal(ep.odometry[3].delta, np.zeros(3))
    np.testing.assert_allclose(ep.odometry[3].covariance,
                               OdometryNoiseConfig().min_variance * np.eye(3))


def test_scan_without_odometry_within_max_dt_is_an_error(tmp_path):
    bag = _foreign_bag(tmp_path / "d", [1.0, 1.2, 3.0], [0.9, 1.0, 1.1, 1.2, 1.3],
                       lambda t: (t, 0.0, 0.0))
    with pytest.raises(DataFormatError, match=r"scan 2 at t = 3\.000000000 s has no odometry "
                       r"on '/wheel_odom' within max_dt = 0\.1 s"):
        read_bag(bag, scan_topic="/base_scan", odom_topic="/wheel_odom", max_dt=0.1)
    ep = read_bag(bag, scan_topic="/base_scan", odom_topic="/wheel_odom", max_dt=2.0)
    np.testing.assert_allclose(ep.odom_poses[2], [1.3, 0.0, 0.0])  # held at the last message


def test_motion_model_covariance_matches_a_numerical_jacobian():
    noise = OdometryNoiseConfig()
    delta = np.array([0.3, 0.1, 0.4])
    trans, rot1 = np.hypot(0.3, 0.1), np.arctan2(0.1, 0.3)
    rot2 = 0.4 - rot1

    def f(u):
        return compose(np.array([0.0, 0.0, u[0]]), np.array([u[1], 0.0, u[2]]))

    u0 = np.array([rot1, trans, rot2])
    jac = np.column_stack([(f(u0 + h) - f(u0 - h)) / 2e-6 for h in np.eye(3) * 1e-6])
    var = np.diag([noise.alpha1 * rot1**2 + noise.alpha2 * trans**2,
                   noise.alpha3 * trans**2 + noise.alpha4 * (rot1**2 + rot2**2),
                   noise.alpha1 * rot2**2 + noise.alpha2 * trans**2])
    expected = jac @ var @ jac.T + noise.min_variance * np.eye(3)
    np.testing.assert_allclose(motion_model_covariance(delta, noise), expected, rtol=1e-6)
    np.testing.assert_allclose(f(u0), delta, atol=1e-12)
    back = between(np.zeros(3), delta)
    np.testing.assert_allclose(back, delta)


def test_frontier_recording_is_seeded_and_its_truth_feeds_the_oracle(tmp_path):
    world = load_world("env1")
    a = simulate_episode(world, n_steps=40, seed=5, policy="frontier")
    b = simulate_episode(world, n_steps=40, seed=5, policy="frontier")
    truth = np.array([s.true_pose for s in a])
    np.testing.assert_array_equal(truth, [s.true_pose for s in b])
    for sa, sb in zip(a, b, strict=True):
        np.testing.assert_array_equal(sa.odometry.delta, sb.odometry.delta)
    assert np.sum(np.linalg.norm(np.diff(truth[:, :2], axis=0), axis=1)) > 1.0
    assert not any(s.collided for s in a)
    bag = write_episode_bag(tmp_path / "f", a)
    summary = run_bag_slam(bag, tmp_path / "o", backend="oracle", config=load_config(),
                           scan_topic="/scan", odom_topic="/odom", max_dt=0.1)
    _, traj = read_tum(tmp_path / "o" / "trajectory.tum")
    np.testing.assert_allclose(traj, truth, atol=1e-12)
    assert summary["ate_rmse_m"] < 1e-12


def test_oracle_on_a_bag_without_ground_truth_is_an_error(tmp_path):
    bag = _foreign_bag(tmp_path / "g", [0.0, 0.1], [0.0, 0.1], lambda t: (t, 0.0, 0.0))
    with pytest.raises(DataFormatError, match=r"oracle backend needs a ground-truth topic "
                       r"\('/ground_truth'\); the bag has: /base_scan"):
        run_bag_slam(bag, tmp_path / "o", backend="oracle", config=load_config(),
                     scan_topic="/base_scan", odom_topic="/wheel_odom", max_dt=0.1)

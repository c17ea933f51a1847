"""Message conversions and the robot-side run, checked against hand-computed values.

These need no ROS installation: the converters read any object with a message's fields.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from pulslam.config import PulslamConfig
from pulslam.errors import DataFormatError
from pulslam.ros2.convert import (
    covariance_to_ros,
    grid_to_map_fields,
    map_completeness,
    odometry_from_message,
    quaternion_to_yaw,
    resample_scan,
    scan_from_message,
    yaw_to_quaternion,
)
from pulslam.ros2.robot_run import OdometryBuffer, RobotRun, Site
from pulslam.slam.base import make_backend
from pulslam.slam.grid import OccupancyGrid
from pulslam.types import Scan, compose


def laser(ranges, angle_min=0.0, inc=None, rmin=0.12, rmax=3.5, t=2.5):
    ranges = list(ranges)
    inc = 2 * math.pi / max(len(ranges), 1) if inc is None else inc
    header = SimpleNamespace(stamp=SimpleNamespace(sec=int(t), nanosec=round((t % 1) * 1e9)),
                             frame_id="base_scan")
    return SimpleNamespace(header=header, ranges=ranges, angle_min=angle_min,
                           angle_increment=inc, range_min=rmin, range_max=rmax)


def odom_msg(t, x, y, yaw, twist_cov=None):
    qx, qy, qz, qw = yaw_to_quaternion(yaw)
    pose = SimpleNamespace(position=SimpleNamespace(x=x, y=y, z=0.0),
                           orientation=SimpleNamespace(x=qx, y=qy, z=qz, w=qw))
    header = SimpleNamespace(stamp=SimpleNamespace(sec=int(t), nanosec=round((t % 1) * 1e9)),
                             frame_id="odom")
    cov = covariance_to_ros(np.zeros((3, 3)) if twist_cov is None else twist_cov)
    return SimpleNamespace(header=header, pose=SimpleNamespace(pose=pose),
                           twist=SimpleNamespace(covariance=cov))


def test_scan_message_keeps_beams_and_marks_no_returns():
    msg = laser([1.0, float("nan"), 9.0, float("inf"), 2.0], angle_min=-1.0, inc=0.5, t=3.25)
    scan = scan_from_message(msg)
    assert scan.time == pytest.approx(3.25)
    np.testing.assert_allclose(scan.angles, [-1.0, -0.5, 0.0, 0.5, 1.0])
    assert scan.ranges[0] == 1.0 and math.isnan(scan.ranges[1])
    assert np.isinf(scan.ranges[2]) and np.isinf(scan.ranges[3])  # 9 m > range_max 3.5
    assert scan.ranges[4] == 2.0


@pytest.mark.parametrize(("ranges", "words"), [
    ([], "0 beams"),
    ([float("nan")] * 360, "all 360 ranges are NaN"),
])
def test_scan_message_refuses_scans_without_readings(ranges, words):
    with pytest.raises(DataFormatError, match=words):
        scan_from_message(laser(ranges))


def test_resample_is_identity_on_the_simulators_layout():
    rng = np.random.default_rng(3)
    ranges = rng.uniform(0.2, 3.4, 360)
    ranges[[5, 50]] = np.inf
    angles = 2 * math.pi * np.arange(360) / 360
    out = resample_scan(Scan(ranges, angles, 1.0), 360, 0.0, 0.12, 3.5)
    np.testing.assert_array_equal(out.ranges, ranges)
    np.testing.assert_allclose(out.angles, angles)


def test_resample_a_narrow_dense_long_range_sensor():
    # 720 beams over 270° (from −135°), 12 m range, in a circular room of radius 2 m, with a
    # NaN and a 5 m reading: output beams inside the field of view see 2 m, the 90° behind the
    # robot are not covered (inf), the 5 m reading is beyond the 3.5 m output range (inf).
    n = 720
    inc = math.radians(270) / (n - 1)
    amin = -math.radians(135)
    ranges = np.full(n, 2.0)
    ranges[0] = np.nan
    ranges[n // 2] = 5.0
    scan = Scan(ranges, amin + inc * np.arange(n), 0.0, 0.05, 12.0)
    out = resample_scan(scan, 360, 0.0, 0.12, 3.5)
    deg = np.degrees(np.mod(out.angles + math.pi, 2 * math.pi) - math.pi)
    inside = np.abs(deg) <= 134.5
    behind = np.abs(deg) >= 136
    np.testing.assert_array_equal(out.ranges[inside & (np.abs(deg) > 1)], 2.0)
    assert np.all(np.isinf(out.ranges[behind]))
    # beam 0 (straight ahead) gets the 2 m neighbours binned to it, not the 5 m one
    assert out.ranges[0] == 2.0


def test_resample_a_sparse_sensor_fills_between_beams_and_keeps_the_nearest_return():
    # 90 beams (4° apart): every 1° output beam lies within 2° of an input beam.
    ranges = np.linspace(0.5, 3.0, 90)
    angles = math.radians(4) * np.arange(90)
    out = resample_scan(Scan(ranges, angles, 0.0), 360, 0.0, 0.12, 3.5)
    assert np.all(np.isfinite(out.ranges))
    assert out.ranges[0] == ranges[0] and out.ranges[4] == ranges[1]
    assert out.ranges[2] == min(ranges[0], ranges[1])  # halfway: the shorter one
    # a return closer than range_min becomes the simulator's below_min value
    close = resample_scan(Scan(np.full(90, 0.05), angles, 0.0), 360, 0.0, 0.12, 3.5)
    assert np.all(np.isnan(close.ranges))


def test_odometry_message_pose_and_covariance():
    cov = np.array([[0.01, 0.0, 0.002], [0.0, 0.02, 0.0], [0.002, 0.0, 0.03]])
    stamp, pose, twist_cov = odometry_from_message(odom_msg(4.5, 1.0, -2.0, 3.0, cov))
    assert stamp == pytest.approx(4.5)
    np.testing.assert_allclose(pose, [1.0, -2.0, 3.0], atol=1e-12)
    np.testing.assert_allclose(twist_cov, cov)
    assert quaternion_to_yaw(*yaw_to_quaternion(-3.1)) == pytest.approx(-3.1)
    six = np.array(covariance_to_ros(cov)).reshape(6, 6)
    assert six[0, 5] == 0.002 and six[5, 5] == 0.03 and six[2, 2] == 0.0


def test_odometry_buffer_interpolates_by_stamp_and_refuses_time_going_back():
    buf = OdometryBuffer(max_dt=0.1)
    buf.add(1.0, np.array([0.0, 0.0, 0.0]), np.zeros((3, 3)))
    buf.add(1.1, np.array([0.1, 0.0, 0.2]), np.zeros((3, 3)))
    half = buf.pose_at(1.05)
    # SE(2) halfway along the arc of the motion (0.1, 0, 0.2)
    expected = compose(np.zeros(3), 0.5 * np.array([0.1, 0.0, 0.2]))
    np.testing.assert_allclose(half, expected, atol=1e-12)
    np.testing.assert_allclose(buf.pose_at(1.1), [0.1, 0.0, 0.2])
    assert buf.pose_at(1.3) is None  # odometry at 1.3 s has not arrived yet
    np.testing.assert_allclose(buf.pose_at(1.15), [0.1, 0.0, 0.2])  # within max_dt
    with pytest.raises(DataFormatError, match="backwards in time"):
        buf.add(1.05, np.zeros(3), np.zeros((3, 3)))
    assert len(buf) == 2


def test_map_fields_and_completeness_from_a_message():
    grid = OccupancyGrid(resolution=0.5, origin=(-1.0, 2.0), shape=(2, 3))
    grid.log_odds[0, 0] = -1.0  # free at x ∈ [−1, −0.5], y ∈ [2, 2.5]
    grid.log_odds[1, 2] = 2.0   # occupied at x ∈ [0, 0.5], y ∈ [2.5, 3]
    grid._stamp[0, 0] = grid._stamp[1, 2] = 1
    f = grid_to_map_fields(grid)
    assert (f["width"], f["height"], f["resolution"], f["origin"]) == (3, 2, 0.5, (-1.0, 2.0))
    assert list(np.frombuffer(f["data"], dtype=np.int8)) == [0, -1, -1, -1, -1, 100]
    # four floor-plan cells: one on the free cell, one on the occupied cell, one unknown,
    # one outside the map
    centres = np.array([[-0.75, 2.25], [0.25, 2.75], [-0.25, 2.25], [5.0, 5.0]])
    args = (f["data"], f["width"], f["height"], f["resolution"], f["origin"], centres)
    assert map_completeness(*args) == 0.5
    assert map_completeness(*args, mode="free") == 0.25
    assert map_completeness(list(np.frombuffer(f["data"], np.int8)), *args[1:]) == 0.5


def test_robot_run_maps_scans_and_reports_map_to_odom():
    cfg = PulslamConfig()
    site = Site("box", free_area=4.0, area_env=4.0, t_max=100.0)
    run = RobotRun(make_backend("odometry", cfg.slam), site, cfg, dt=0.2)
    angles = 2 * math.pi * np.arange(360) / 360
    scan = Scan(np.full(360, 1.0), angles, 10.0)
    start = np.array([0.5, -0.3, 0.4])
    first = run.start(scan, scan, start)
    assert first.step == 0 and first.time == 0.0 and first.delta_area == 0.0
    np.testing.assert_allclose(run.map_to_odom(), 0.0, atol=1e-12)  # map ≡ odom at start
    assert run.coverage == pytest.approx(min(run.known_area / 4.0, 1.0))
    moved = compose(start, np.array([0.2, 0.0, 0.1]))
    later = Scan(np.full(360, 1.0), angles, 10.2)
    report = run.update(later, later, moved)
    assert report.step == 1 and report.time == pytest.approx(0.2)
    np.testing.assert_allclose(report.estimate.pose, moved, atol=1e-9)  # odometry backend
    assert report.distance == pytest.approx(0.2)
    np.testing.assert_allclose(run.map_to_odom(), 0.0, atol=1e-9)
    assert report.delta_area == pytest.approx(run.known_area - first.coverage * 4.0)


def test_site_refuses_non_positive_numbers():
    with pytest.raises(Exception, match="free_area must be a positive number"):
        Site("robot", free_area=0.0, area_env=1.0, t_max=1.0)


def run_cli(args, capsys):
    from pulslam.cli import main

    with pytest.raises(SystemExit) as exc:
        main(args)
    return exc.value.code, capsys.readouterr().err


def test_without_ros_the_commands_say_what_to_install(monkeypatch, capsys):
    import sys

    monkeypatch.setitem(sys.modules, "rclpy", None)  # import rclpy → ImportError
    for args in (["ros2", "sim", "--world", "env2"], ["ros2", "explore", "--method", "frontier"]):
        code, err = run_cli(args, capsys)
        assert code == 2
        assert err.startswith("pulslam: error: the ROS 2 commands need rclpy")
        assert "pip install 'pulslam[ros2]'" in err and err.count("\n") == 1


@pytest.mark.parametrize(("args", "words"), [
    (["ros2", "explore", "--method", "nope"], "--method 'nope': choose one of"),
    (["ros2", "explore", "--method", "frontier", "--policy", "full"], "--policy applies"),
    (["ros2", "explore", "--method", "frontier", "stray"], "ROS arguments go after --ros-args"),
    (["ros2", "explore", "--backend", "oracle"], "--backend oracle needs the simulator"),
    (["ros2", "sim", "--rate", "0"], "--rate 0.0: must be a positive number"),
])
def test_bad_command_lines_are_refused_in_one_line(args, words, capsys):
    code, err = run_cli(args, capsys)
    assert code == 2 and words in err and err.count("\n") == 1

"""The ROS 2 nodes in separate processes over real DDS (localhost, one domain per test).

``pulslam ros2 sim`` plays the robot, ``pulslam ros2 explore`` explores, and a probe node in
the test process reads ``/map``, ``/cmd_vel``, ``/pulslam/status`` (see ``conftest.py``).
Marked ``ros2_dds``: the default run leaves them out, ``make test-ros2`` (a CI step of its
own) runs them, one at a time, on a machine the rest of the suite does not load.
"""

from __future__ import annotations

import json
import math
import signal

import numpy as np
import pytest
from conftest import STARTUP_TIMEOUT

from pulslam.ros2.convert import map_completeness, stamp_seconds

pytestmark = pytest.mark.ros2_dds

def free_centres(world):
    return world.cell_to_world(np.argwhere(world.free_mask))


def message_completeness(msg, centres, mode="observed"):
    info = msg.info
    origin = (info.origin.position.x, info.origin.position.y)
    return map_completeness(msg.data, info.width, info.height, info.resolution, origin,
                            centres, mode)


def free_cells_in_obstacles(msg, world):
    """Share of the message's free cells whose centre lies in an obstacle of the world."""
    info = msg.info
    state = np.asarray(msg.data, dtype=np.int8).reshape(info.height, info.width)
    rows, cols = np.nonzero(state == 0)
    x = info.origin.position.x + (cols + 0.5) * info.resolution
    y = info.origin.position.y + (rows + 0.5) * info.resolution
    rc = world.world_to_cell(np.stack((x, y), axis=-1))
    h, w = world.occupancy.shape
    inside = (rc[:, 0] >= 0) & (rc[:, 0] < h) & (rc[:, 1] >= 0) & (rc[:, 1] < w)
    blocked = np.zeros(rows.size, dtype=bool)
    blocked[inside] = world.occupancy[rc[inside, 0], rc[inside, 1]]
    blocked[~inside] = True
    return float(np.count_nonzero(blocked)) / max(rows.size, 1)


def in_process_frontier_time(world, target: float) -> float:
    """Simulated seconds the in-process frontier needs to reach ``target`` completeness."""
    from pulslam.explore.base import make_explorer
    from pulslam.run import ExplorationRun

    run = ExplorationRun(world, backend="gtsam", seed=0)
    run.reset(seed=0)
    explorer = make_explorer("frontier", run.config, seed=0)
    explorer.reset(run)
    while run.time < 1000.0:
        cmd = explorer.command(run)
        if cmd is None:
            break
        run.step(*cmd)
        if run.steps % 10 == 0 and run.completeness() >= target:
            break
    assert run.completeness() >= target
    return run.time


def last_status(probe):
    return json.loads(probe.status[-1]) if probe.status else {}


def start_explore_then_sim(procs, probe, explore_args, sim_args=("--rate", "5")):
    """Start the explore node, wait until the probe has discovered it, then start the sim:
    the sim's clock starts with the node ready, and no start-up time is exploration time."""
    explore = procs.start("ros2", "explore", *explore_args)
    up = probe.spin_until(lambda: (probe.matched("/cmd_vel") and probe.matched("/pulslam/pose"))
                          or explore.poll() is not None, timeout=STARTUP_TIMEOUT)
    assert up and explore.poll() is None, procs.log(explore)[-2000:]
    sim = procs.start("ros2", "sim", "--world", "env2", *sim_args)
    return explore, sim


def test_frontier_over_dds_maps_env2_like_the_in_process_harness(ros_domain):
    from pulslam.sims import load_world

    procs, probe = ros_domain
    world = load_world("env2")
    t_ref = in_process_frontier_time(world, 0.95)
    explore, _ = start_explore_then_sim(
        procs, probe, ("--method", "frontier", "--world", "env2",
                       "--ros-args", "-p", "use_sim_time:=true"))
    centres = free_centres(world)
    reached: list[float] = []

    def mapped() -> bool:
        if probe.maps and probe.pose_stamps and not reached:
            msg = probe.maps[-1]
            if message_completeness(msg, centres) >= 0.95:
                # simulated time since the node's first step (the stamp of its first pose)
                reached.append(stamp_seconds(msg.header.stamp)
                               - stamp_seconds(probe.pose_stamps[0]))
        return bool(reached) or explore.poll() is not None

    # generous in wall time (a busy machine slows the sim down); judged in simulated time
    probe.spin_until(mapped, timeout=STARTUP_TIMEOUT + 3 * 1.5 * t_ref / 5)
    log = procs.log(explore)
    assert reached, f"/map never reached 95 % (last status {last_status(probe)}):\n{log[-2000:]}"
    assert reached[0] <= 1.5 * t_ref, (reached[0], t_ref)
    # the map's free cells lie in the world's free space (5 cm cells straddle wall faces)
    # Free cells of /map inside the world's obstacles (wall smear at the rate-5 scan/odometry
    # association): below 2 % in most runs here, once 2.18 % (2026-12-17).
    assert free_cells_in_obstacles(probe.maps[-1], world) < 0.03
    assert "Traceback" not in log


def test_pul_with_the_shipped_policy_runs_end_to_end_and_stops_by_itself(ros_domain, tmp_path):
    from pulslam.interop.rosbag import read_scan_odometry
    from pulslam.sims import load_world

    procs, probe = ros_domain
    bag = tmp_path / "run"
    explore, _ = start_explore_then_sim(
        procs, probe, ("--method", "pul", "--world", "env2", "--record", str(bag),
                       "--out", str(tmp_path / "out")))
    probe.spin_until(lambda: explore.poll() is not None, timeout=2 * STARTUP_TIMEOUT)
    probe.spin_until(lambda: False, timeout=0.5)
    log = procs.log(explore)
    assert explore.returncode == 0, log[-2000:]
    final = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert final["termination_reason"] in ("map_stagnation", "explored")  # its own stop
    assert final["method"] == "pul" and final["steps"] > 20
    assert any(v != 0.0 for _, v, _ in probe.cmds)
    assert probe.cmds[-1][1:] == (0.0, 0.0)
    # the latched /map a subscriber holds agrees with the node's own completeness
    assert probe.maps
    got = message_completeness(probe.maps[-1], free_centres(load_world("env2")))
    assert got == pytest.approx(final["completeness"], abs=1e-9)
    # the recording reads back as scans paired with odometry
    pairs = read_scan_odometry(bag)
    assert len(pairs) >= final["steps"]
    assert pairs[0][0].ranges.shape == (360,)


def test_watchdog_stops_the_robot_when_scans_stop_and_sigint_leaves_zero_last(ros_domain):
    procs, probe = ros_domain
    explore = procs.start("ros2", "explore", "--method", "frontier", "--world", "env2")
    # the idle node already publishes zero commands (its watchdog): wait until it is discovered
    assert probe.wait_matched("/cmd_vel"), procs.log(explore)
    assert probe.spin_until(lambda: len(probe.cmds) > 0, timeout=60), procs.log(explore)
    sim = procs.start("ros2", "sim", "--world", "env2", "--rate", "5")
    assert probe.wait_matched("/scan"), procs.log(sim)
    assert probe.spin_until(lambda: len(probe.scans) >= 5
                            and any(v != 0 for _, v, _ in probe.cmds),
                            timeout=STARTUP_TIMEOUT), (
        procs.log(explore), procs.log(sim))
    # the sim ends: scans stop → a zero command within 1 s of the last scan
    sim.send_signal(signal.SIGINT)
    assert probe.spin_until(lambda: sim.poll() is not None, timeout=120), procs.log(sim)
    probe.spin_until(lambda: False, timeout=1.5)
    last_scan = probe.scans[-1]
    zeros = [t for t, v, w in probe.cmds if t > last_scan and (v, w) == (0.0, 0.0)]
    assert zeros and zeros[0] - last_scan < 1.0, (zeros[:3], last_scan, procs.log(explore))
    assert explore.poll() is None  # still waiting for scans, not crashed
    # a second sim (its clock later than the first's) drives it again; SIGINT then ends the
    # node with a zero command last
    procs.start("ros2", "sim", "--world", "env2", "--rate", "5",
                "--ros-args", "-p", "time_offset:=300.0")
    n = len(probe.cmds)
    assert probe.spin_until(lambda: any(v != 0 for _, v, _ in probe.cmds[n:]),
                            timeout=STARTUP_TIMEOUT), (
        procs.log(explore))
    explore.send_signal(signal.SIGINT)
    assert probe.spin_until(lambda: explore.poll() is not None, timeout=120)
    probe.spin_until(lambda: False, timeout=1.0)
    log = procs.log(explore)
    assert explore.returncode == 130, log[-2000:]
    assert probe.cmds[-1][1:] == (0.0, 0.0)
    assert "pulslam: interrupted" in log and "Traceback" not in log


def _scan_msg(ranges, t):
    from sensor_msgs.msg import LaserScan

    from pulslam.ros2 import messages

    msg = LaserScan()
    msg.header.stamp = messages.stamp(t)
    msg.header.frame_id = "base_scan"
    msg.angle_increment = 2 * math.pi / max(len(ranges), 1)
    msg.range_min, msg.range_max = 0.12, 3.5
    msg.ranges = [float(r) for r in ranges]
    return msg


def test_bad_input_is_logged_answered_by_a_zero_command_and_survived(ros_domain):
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import LaserScan

    from pulslam.ros2 import messages

    procs, probe = ros_domain
    explore = procs.start("ros2", "explore", "--method", "frontier", "--world", "env2",
                          "--ros-args", "-p", "watchdog_timeout:=600.0")
    scan_pub = probe.node.create_publisher(LaserScan, "/scan", 10)
    odom_pub = probe.node.create_publisher(Odometry, "/odom", 10)
    # discovery both ways: the node's subscriptions match the probe's publishers, and the
    # probe's /cmd_vel subscription the node's publisher
    assert probe.spin_until(lambda: scan_pub.get_subscription_count() > 1
                            and odom_pub.get_subscription_count() > 0
                            and probe.matched("/cmd_vel"), timeout=STARTUP_TIMEOUT), (
        procs.log(explore))
    probe.spin_until(lambda: False, timeout=1.0)

    def send_and_expect_zero(pub, msg, words):
        before = len(probe.cmds)
        pub.publish(msg)
        ok = probe.spin_until(lambda: len(probe.cmds) > before
                              and words in procs.log(explore), timeout=60)
        assert ok, (words, procs.log(explore)[-2000:])
        assert probe.cmds[-1][1:] == (0.0, 0.0)

    send_and_expect_zero(scan_pub, _scan_msg([], 2.0), "has 0 beams")
    send_and_expect_zero(scan_pub, _scan_msg([math.nan] * 360, 2.2), "ranges are NaN")
    odom = [messages.odometry(np.array([1.0, 2.0, 0.0]), np.zeros(3), np.zeros((3, 3)), t,
                              "odom", "base_footprint") for t in (5.0, 4.0)]
    odom_pub.publish(odom[0])
    send_and_expect_zero(odom_pub, odom[1], "went backwards in time")
    assert explore.poll() is None
    # a good scan afterwards is mapped: the node goes on
    odom_pub.publish(messages.odometry(np.array([1.0, 2.0, 0.0]), np.zeros(3),
                                       np.zeros((3, 3)), 6.0, "odom", "base_footprint"))
    scan_pub.publish(_scan_msg([1.0] * 360, 6.0))
    assert probe.spin_until(lambda: bool(probe.status), timeout=60), procs.log(explore)
    assert last_status(probe)["errors"] == 3
    assert "Traceback" not in procs.log(explore)


def test_a_policy_file_that_is_not_one_is_refused_with_a_zero_command(ros_domain, tmp_path):
    procs, probe = ros_domain
    bad = tmp_path / "bad.zip"
    bad.write_bytes(b"not a zip")
    # the node repeats its zero command while it lingers, so a probe that discovers it late
    # still gets one
    explore = procs.start("ros2", "explore", "--method", "pul", "--policy", str(bad),
                          "--world", "env2", "--ros-args", "-p", "exit_linger:=10.0")
    probe.spin_until(lambda: explore.poll() is not None, timeout=STARTUP_TIMEOUT)
    log = procs.log(explore)
    assert explore.returncode == 2, log[-2000:]
    assert probe.cmds and {c[1:] for c in probe.cmds} == {(0.0, 0.0)}, log[-2000:]
    assert "[ERROR]" in log and "pulslam: error:" in log and "bad.zip" in log
    assert "Traceback" not in log

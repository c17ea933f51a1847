"""The two nodes wired to each other directly (no DDS), one simulator step per command.

In lockstep the ROS path — LaserScan/Odometry messages (float32 ranges), the scan/odometry
pairing by stamp, the robot-side run, the explorer — must explore like the in-process harness
(:func:`pulslam.explore.runner.run_episode`) on the same world and seed.
"""

from __future__ import annotations

import random

import numpy as np
import pytest
from conftest import ros_available


class Forward:
    """Stands in for a publisher: hands each message to a callback of the other node."""

    def __init__(self, callback):
        self.callback = callback
        self.sent = []

    def publish(self, msg):
        self.sent.append(msg)
        if self.callback is not None:
            self.callback(msg)


@pytest.fixture
def context(monkeypatch):
    reason = ros_available()
    if reason is not None:
        pytest.skip(f"ROS 2 not installed (pip install 'pulslam[ros2]'): {reason}")
    import rclpy

    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")  # no traffic off this host

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=random.SystemRandom().randint(101, 200))
    yield ctx
    rclpy.try_shutdown(context=ctx)


def lockstep(context, method: str, max_steps: int = 3000, record=None):
    from pulslam.config import PulslamConfig
    from pulslam.evaluate import make_method_explorer
    from pulslam.ros2.explore_node import ExploreNode
    from pulslam.ros2.sim_node import SimNode
    from pulslam.sims import Simulator, load_world
    from pulslam.slam.base import make_backend

    cfg = PulslamConfig()
    world = load_world("env2")
    explore = ExploreNode(cfg, make_backend("gtsam", cfg.slam), method, "gtsam", world=world,
                          context=context)
    explore.set_explorer(make_method_explorer(method, cfg, seed=0))
    if record is not None:
        from pulslam.ros2.explore_node import RECORDED_TOPICS
        from pulslam.ros2.recorder import BagRecorder

        explore.recorder = BagRecorder(record, RECORDED_TOPICS)
    sim = SimNode(Simulator(world, cfg.sim, seed=0), rate=1.0, context=context)
    cmds = Forward(sim._on_cmd)
    explore.cmd_pub = cmds
    sim.scan_pub, sim.odom_pub = Forward(explore._on_scan), Forward(explore._on_odom)
    sim.publish_start()
    while not explore.done and sim.sim._steps < max_steps:
        sim.step()
    if explore.recorder is not None:
        explore.recorder.close()
    return explore, sim, cmds


def in_process(method: str):
    from pulslam.evaluate import make_method_explorer
    from pulslam.explore.runner import run_episode
    from pulslam.run import ExplorationRun

    run = ExplorationRun("env2", backend="gtsam", seed=0)
    run.reset(seed=0)
    result = run_episode(run, make_method_explorer(method, run.config, seed=0), max_time=1000)
    return result, run


def test_pul_in_lockstep_explores_like_the_in_process_harness(context, tmp_path):
    from pulslam.interop.rosbag import read_scan_odometry

    bag = tmp_path / "episode"
    explore, sim, cmds = lockstep(context, "pul", record=bag)
    result, run = in_process("pul")
    status = explore.status
    assert status.termination_reason == result.termination_reason
    assert result.termination_reason in ("map_stagnation", "explored")  # the policy stopped itself
    assert status.completeness == pytest.approx(result.metrics.completeness, abs=0.02)
    assert status.time_s == pytest.approx(result.metrics.time_s, abs=5 * run.dt)
    # the commands were the policy's actions (or its safety shield's turns in place), and the
    # last one stopped the robot
    explorer = explore.explorer
    spin = explorer.policy.config.env.spin_rate
    allowed = {(round(v, 6), round(w, 6)) for v, w in explorer.commands}
    allowed |= {(0.0, round(spin, 6)), (0.0, round(-spin, 6))}
    speeds = {(round(m.linear.x, 6), round(m.angular.z, 6)) for m in cmds.sent[:-1]}
    assert speeds <= allowed and len(speeds) >= 2
    assert (cmds.sent[-1].linear.x, cmds.sent[-1].angular.z) == (0.0, 0.0)
    # the pose published last is the SLAM estimate, with its covariance in the map's axes
    est = explore.run.estimate
    assert np.all(np.isfinite(est.covariance))
    # the recording holds every scan received, as sent (float32 ranges), with odometry
    pairs = read_scan_odometry(bag)
    sent = sim.scan_pub.sent
    assert len(pairs) == status.scans == len(sent)
    last = np.asarray(sent[-1].ranges, dtype=np.float64)
    np.testing.assert_array_equal(pairs[-1][0].ranges[np.isfinite(last)],
                                  last[np.isfinite(last)])
    explore.destroy_node()
    sim.destroy_node()


def test_scans_wait_for_odometry_that_arrives_after_them(context):
    """A node that cannot keep up takes the newest scans while odometry lags behind: each
    scan still steps once the odometry at its stamp arrives, oldest first, none lost."""
    from pulslam.config import PulslamConfig
    from pulslam.ros2.convert import stamp_seconds
    from pulslam.ros2.explore_node import ExploreNode
    from pulslam.ros2.sim_node import SimNode
    from pulslam.sims import Simulator, load_world
    from pulslam.slam.base import make_backend

    cfg = PulslamConfig()
    world = load_world("env2")
    sim = SimNode(Simulator(world, cfg.sim, seed=0), rate=1.0, context=context)
    sim.scan_pub, sim.odom_pub = Forward(None), Forward(None)
    sim.command = (0.1, 0.2)
    sim.publish_start()
    for _ in range(3):
        sim.step()
    explore = ExploreNode(cfg, make_backend("gtsam", cfg.slam), "frontier", "gtsam",
                          world=world, context=context)
    for msg in sim.scan_pub.sent:  # all four scans first, no odometry yet
        explore._on_scan(msg)
    assert not explore.run.started
    stamps = []
    for msg in sim.odom_pub.sent:  # then the odometry, one message at a time
        explore._on_odom(msg)
        stamps.append(explore.run.last.stamp)
    # one step per odometry message, each with the scan of the same stamp
    assert stamps == pytest.approx([stamp_seconds(m.header.stamp) for m in sim.scan_pub.sent])
    assert explore.status.steps == 3 and explore.status.errors == 0
    assert explore.status.late_steps == 0
    # four control periods later: that step is counted late (the node fell behind)
    for _ in range(4):
        sim.step()
    explore._on_odom(sim.odom_pub.sent[-1])
    explore._on_scan(sim.scan_pub.sent[-1])
    assert explore.status.steps == 4 and explore.status.late_steps == 1
    explore.destroy_node()
    sim.destroy_node()

"""``pulslam_sim``: the simulator as a TurtleBot3-Burger stand-in on ROS 2 topics.

Every simulator step (``config.sim.dt`` of simulated time, ``dt / rate`` of wall time) it
drives with the latest ``cmd_vel`` (``geometry_msgs/Twist``; held until the next one, as the
TurtleBot3 does) and publishes ``clock`` (``rosgraph_msgs/Clock``), ``odom``
(``nav_msgs/Odometry`` ``odom → base_footprint``: dead-reckoned from the noisy wheel odometry,
twist = motion / dt, twist covariance = the step's motion covariance / dt²), the transform
``odom → base_footprint``, ``scan`` (``sensor_msgs/LaserScan`` in ``base_scan``) and
``ground_truth`` (``nav_msgs/Odometry`` in ``map``, the true pose). The ``odom`` frame
coincides with the world frame at the start. Stamps are ``time_offset`` + simulated time
(a stamp of 0 means "latest" to TF, so the clock starts at ``time_offset`` = 1 s).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan

from pulslam.errors import InvalidArgumentError
from pulslam.ros2 import messages
from pulslam.ros2.runtime import COMMAND_QOS, SENSOR_QOS, TransformOutput
from pulslam.types import compose

PARAMETERS: dict[str, Any] = {
    "time_offset": 1.0,
    "odom_frame": "odom",
    "base_frame": "base_footprint",
    "scan_frame": "base_scan",
    "world_frame": "map",
}
"""ROS parameters of the node and their defaults."""


class SimNode(Node):
    """Steps a :class:`pulslam.sims.Simulator` and publishes what a TurtleBot3 would.

    Args:
        sim: a simulator, already built (its world, config and seed).
        rate: simulated seconds per wall second (1 = real time).
        start: start pose ``(x, y, θ)`` or ``None`` (the world's first start pose).
        node_name: the ROS node name.
        context: an ``rclpy`` context (default: the global one).
    """

    def __init__(self, sim: Any, rate: float = 1.0, start: Any = None,
                 node_name: str = "pulslam_sim", context: Any = None) -> None:
        super().__init__(node_name, context=context)
        if not (math.isfinite(rate) and rate > 0):
            raise InvalidArgumentError(f"rate must be a positive number, got {rate!r}")
        for name, default in PARAMETERS.items():
            self.declare_parameter(name, default)
        self.params = {name: self.get_parameter(name).value for name in PARAMETERS}
        self.sim = sim
        self.rate = float(rate)
        self.period = float(sim.dt) / self.rate
        self.command = (0.0, 0.0)
        self.commands_received = 0
        self.collisions = 0
        self.clock_pub = self.create_publisher(Clock, "/clock", COMMAND_QOS)
        self.scan_pub = self.create_publisher(LaserScan, "scan", COMMAND_QOS)
        self.odom_pub = self.create_publisher(Odometry, "odom", COMMAND_QOS)
        self.truth_pub = self.create_publisher(Odometry, "ground_truth", COMMAND_QOS)
        self.tf = TransformOutput(self, "pulslam/odom_to_base")
        self.create_subscription(Twist, "cmd_vel", self._on_cmd, SENSOR_QOS)
        self._first = sim.reset(pose=start)
        self._odom_pose = np.asarray(self._first.true_pose, dtype=np.float64).copy()

    def publish_start(self) -> None:
        """Publish the outputs at the start pose (before the first step)."""
        self._publish(self._first, np.zeros(3), np.eye(3) * 1e-9)

    def _on_cmd(self, msg: Twist) -> None:
        v, omega = float(msg.linear.x), float(msg.angular.z)
        if not (math.isfinite(v) and math.isfinite(omega)):
            self.get_logger().error(f"cmd_vel ({v!r}, {omega!r}) is not finite; ignored",
                                    throttle_duration_sec=1.0)
            return
        self.command = (v, omega)
        self.commands_received += 1

    @property
    def time(self) -> float:
        """Simulated time since the start, s."""
        return float(self.sim.time)

    def step(self) -> None:
        """One simulator step with the latest command; publish its outputs."""
        s = self.sim.step(*self.command)
        self.collisions += bool(s.collided)
        delta = np.asarray(s.odometry.delta, dtype=np.float64)
        self._odom_pose = compose(self._odom_pose, delta)
        dt = float(self.sim.dt)
        self._publish(s, delta / dt, np.asarray(s.odometry.covariance) / dt**2)

    def _publish(self, s: Any, velocity: np.ndarray, twist_cov: np.ndarray) -> None:
        p = self.params
        t = float(p["time_offset"]) + float(s.time)
        self.clock_pub.publish(messages.clock(t))
        self.odom_pub.publish(messages.odometry(self._odom_pose, velocity, twist_cov, t,
                                                str(p["odom_frame"]), str(p["base_frame"])))
        self.truth_pub.publish(messages.odometry(np.asarray(s.true_pose), np.zeros(3),
                                                 np.zeros((3, 3)), t, str(p["world_frame"]),
                                                 str(p["base_frame"])))
        self.tf.send(messages.transform(str(p["odom_frame"]), str(p["base_frame"]),
                                        self._odom_pose, t))
        self.scan_pub.publish(messages.laser_scan(s.scan, t, str(p["scan_frame"]),
                                                  float(self.sim.dt)))


def run_sim(node: SimNode, max_time: float | None = None) -> None:
    """Step ``node`` at its pace until ``max_time`` simulated seconds (``None``: forever)."""
    import rclpy

    node.publish_start()
    next_step = time.monotonic() + node.period
    while rclpy.ok() and (max_time is None or node.time < max_time - 1e-9):
        now = time.monotonic()
        if now >= next_step:
            node.step()
            next_step += node.period
            if next_step < now:  # behind (a slow machine): no burst of steps to catch up
                next_step = now + node.period
            continue
        rclpy.spin_once(node, timeout_sec=next_step - now)

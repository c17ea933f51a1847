"""Starting and stopping ``rclpy`` for a ``pulslam ros2`` command, QoS profiles, TF output."""

from __future__ import annotations

import signal
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any

import rclpy
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from rclpy.signals import SignalHandlerOptions

from pulslam.ros2 import tf_message_type

SENSOR_QOS = qos_profile_sensor_data
"""Best effort, keep last 5: matches reliable and best-effort sensor publishers."""

LATEST_SCAN_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                             reliability=ReliabilityPolicy.BEST_EFFORT)
"""Best effort, keep last 1: a node slower than the lidar maps the newest scan, not a
backlog of old ones (odometry keeps ``SENSOR_QOS``'s depth: a deeper queue would only lag
further behind the scans on a node that cannot keep up)."""

LATCHED_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Reliable + transient local, depth 1: a late subscriber still gets the last message
(``/map``, as ``map_server`` publishes it)."""

COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
"""Reliable, keep last 10 (``/cmd_vel``, poses, status)."""

TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


@contextmanager
def ros_context(args: list[str] | None) -> Iterator[None]:
    """``rclpy.init`` with ``args`` (``--ros-args …``) and pulslam's own signal handling.

    rclpy's handlers would shut the context down on SIGINT before a node can send its last
    zero ``/cmd_vel``; instead SIGINT and SIGTERM raise :class:`KeyboardInterrupt` in the
    spinning thread, the node stops the robot, and the context is shut down here.
    """
    rclpy.init(args=["pulslam", *(args or [])],
               signal_handler_options=SignalHandlerOptions.NO)

    def interrupt(signum: int, frame: FrameType | None) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
        rclpy.try_shutdown()


def spin_for(node: Node, seconds: float, until: Callable[[], bool] | None = None) -> None:
    """Process callbacks of ``node`` for ``seconds`` of wall time (or until ``until()``)."""
    end = time.monotonic() + seconds
    while rclpy.ok() and time.monotonic() < end and not (until is not None and until()):
        rclpy.spin_once(node, timeout_sec=min(0.02, max(0.0, end - time.monotonic())))


class TransformOutput:
    """Publishes transforms on ``/tf`` (``tf2_msgs/TFMessage``) when ``tf2_msgs`` is installed,
    else each as a ``geometry_msgs/TransformStamped`` on ``fallback_topic``."""

    def __init__(self, node: Node, fallback_topic: str) -> None:
        from geometry_msgs.msg import TransformStamped

        self._tf_type = tf_message_type()
        if self._tf_type is not None:
            self._pub: Any = node.create_publisher(self._tf_type, "/tf", TF_QOS)
        else:
            self._pub = node.create_publisher(TransformStamped, fallback_topic, TF_QOS)
            node.get_logger().info(
                f"tf2_msgs is not installed: transforms go to {fallback_topic} as "
                "geometry_msgs/TransformStamped instead of /tf (source a ROS 2 installation "
                "for /tf)")

    @property
    def uses_tf(self) -> bool:
        """Whether transforms go to ``/tf``."""
        return self._tf_type is not None

    def send(self, msg: Any) -> None:
        """Publish one ``TransformStamped``."""
        if self._tf_type is not None:
            self._pub.publish(self._tf_type(transforms=[msg]))
        else:
            self._pub.publish(msg)

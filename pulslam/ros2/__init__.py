"""ROS 2 adapter: run pulslam's SLAM and explorers on a robot's topics (extra ``ros2``).

Two nodes, each started by a ``pulslam ros2`` command:

* :mod:`pulslam.ros2.explore_node` — subscribes ``/scan`` + ``/odom``, runs a SLAM backend and
  an explorer (frontier, RRT or a trained policy), publishes ``/map``, ``/pulslam/pose``,
  ``map → odom``, ``/pulslam/status`` and ``/cmd_vel``;
* :mod:`pulslam.ros2.sim_node` — the simulator as a TurtleBot3-Burger stand-in.

The message conversions (:mod:`pulslam.ros2.convert`) and the robot-side run
(:mod:`pulslam.ros2.robot_run`) are plain NumPy and import without ROS; only the node
modules import ``rclpy`` (through :func:`require_ros`). Nothing outside this package
imports ``rclpy``.
"""

from __future__ import annotations

from pulslam.errors import PulslamError

INSTALL_HINT = "pip install 'pulslam[ros2]'"


class RosUnavailableError(PulslamError, ImportError):
    """The ROS 2 Python client (``rclpy``) or a message package cannot be imported."""


def require_ros() -> None:
    """Import ``rclpy`` and the message packages the nodes use, or say what to install.

    Raises:
        RosUnavailableError: naming the module that failed and the extra to install.
    """
    import importlib

    for module in ("rclpy", "sensor_msgs.msg", "nav_msgs.msg", "geometry_msgs.msg",
                   "std_msgs.msg", "rosgraph_msgs.msg"):
        try:
            importlib.import_module(module)
        except ImportError as err:  # also a missing middleware library (librmw_*.so)
            raise RosUnavailableError(
                f"the ROS 2 commands need {module.split('.')[0]} ({err}); install the extra: "
                f"{INSTALL_HINT}, or source a ROS 2 installation"
            ) from None


def tf_message_type() -> type | None:
    """``tf2_msgs/msg/TFMessage`` when installed, else ``None``.

    The pip wheels of ROS 2 Kilted do not include ``tf2_msgs``; a sourced ROS 2 installation
    does. Without it the nodes publish each transform as a ``geometry_msgs/TransformStamped``
    on a topic of their own (see ``docs/ros2.md``).
    """
    try:
        from tf2_msgs.msg import TFMessage
    except ImportError:
        return None
    return TFMessage  # type: ignore[no-any-return]

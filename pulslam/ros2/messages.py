"""Building the ROS messages the nodes publish (imports ``rclpy`` message packages)."""

from __future__ import annotations

import array
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseWithCovarianceStamped, TransformStamped, Twist
from nav_msgs.msg import OccupancyGrid, Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan

from pulslam.ros2.convert import (
    covariance_to_ros,
    grid_to_map_fields,
    seconds_to_stamp,
    yaw_to_quaternion,
)
from pulslam.slam.uncertainty import local_to_world_covariance
from pulslam.types import FloatArray, Pose, Scan


def stamp(t: float) -> Time:
    """A ``builtin_interfaces/Time`` of ``t`` seconds."""
    sec, nanosec = seconds_to_stamp(t)
    return Time(sec=int(sec), nanosec=int(nanosec))


def twist(v: float = 0.0, omega: float = 0.0) -> Twist:
    """``geometry_msgs/Twist`` with linear x ``v`` (m/s) and angular z ``omega`` (rad/s)."""
    msg = Twist()
    msg.linear.x = float(v)
    msg.angular.z = float(omega)
    return msg


def _set_pose(target: Any, pose: Pose) -> None:
    target.position.x, target.position.y = float(pose[0]), float(pose[1])
    qx, qy, qz, qw = yaw_to_quaternion(float(pose[2]))
    target.orientation.x, target.orientation.y = qx, qy
    target.orientation.z, target.orientation.w = qz, qw


def occupancy_grid(grid: Any, t: float, frame: str) -> OccupancyGrid:
    """``nav_msgs/OccupancyGrid`` of a SLAM grid (−1 unknown, 0 free, 100 occupied)."""
    fields = grid_to_map_fields(grid)
    msg = OccupancyGrid()
    msg.header.stamp = stamp(t)
    msg.header.frame_id = frame
    msg.info.map_load_time = msg.header.stamp
    msg.info.resolution = fields["resolution"]
    msg.info.width, msg.info.height = fields["width"], fields["height"]
    msg.info.origin.position.x, msg.info.origin.position.y = fields["origin"]
    msg.info.origin.orientation.w = 1.0
    msg.data = array.array("b", fields["data"])
    return msg


def pose_with_covariance(pose: Pose, local_cov: FloatArray, t: float,
                         frame: str) -> PoseWithCovarianceStamped:
    """The SLAM pose with its marginal covariance rotated into the map frame's axes."""
    msg = PoseWithCovarianceStamped()
    msg.header.stamp = stamp(t)
    msg.header.frame_id = frame
    _set_pose(msg.pose.pose, pose)
    msg.pose.covariance = covariance_to_ros(local_to_world_covariance(pose, local_cov))
    return msg


def transform(parent: str, child: str, pose: Pose, t: float) -> TransformStamped:
    """``geometry_msgs/TransformStamped`` of the planar transform ``parent → child``."""
    msg = TransformStamped()
    msg.header.stamp = stamp(t)
    msg.header.frame_id = parent
    msg.child_frame_id = child
    msg.transform.translation.x = float(pose[0])
    msg.transform.translation.y = float(pose[1])
    qx, qy, qz, qw = yaw_to_quaternion(float(pose[2]))
    r = msg.transform.rotation
    r.x, r.y, r.z, r.w = qx, qy, qz, qw
    return msg


def laser_scan(scan: Scan, t: float, frame: str, scan_time: float) -> LaserScan:
    """``sensor_msgs/LaserScan`` of a scan with evenly spaced beams (the simulator's)."""
    msg = LaserScan()
    msg.header.stamp = stamp(t)
    msg.header.frame_id = frame
    angles = np.asarray(scan.angles, dtype=np.float64)
    msg.angle_min = float(angles[0])
    msg.angle_increment = float(angles[1] - angles[0]) if angles.size > 1 else 0.0
    msg.angle_max = float(angles[-1])
    msg.scan_time = float(scan_time)
    msg.range_min, msg.range_max = float(scan.range_min), float(scan.range_max)
    msg.ranges = array.array("f", np.asarray(scan.ranges, dtype=np.float32).tobytes())
    return msg


def odometry(pose: Pose, velocity: FloatArray, twist_cov: FloatArray, t: float, frame: str,
             child: str) -> Odometry:
    """``nav_msgs/Odometry``: pose in ``frame``, twist ``(vx, vy, ω)`` in ``child``."""
    msg = Odometry()
    msg.header.stamp = stamp(t)
    msg.header.frame_id = frame
    msg.child_frame_id = child
    _set_pose(msg.pose.pose, pose)
    msg.twist.twist.linear.x = float(velocity[0])
    msg.twist.twist.linear.y = float(velocity[1])
    msg.twist.twist.angular.z = float(velocity[2])
    msg.twist.covariance = covariance_to_ros(twist_cov)
    return msg


def clock(t: float) -> Clock:
    """``rosgraph_msgs/Clock`` at ``t`` seconds."""
    return Clock(clock=stamp(t))

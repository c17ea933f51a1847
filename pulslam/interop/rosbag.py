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

The implementation is split by job: :mod:`~pulslam.interop.bag_common` (message types, data
classes, odometry helpers), :mod:`~pulslam.interop.bag_read`, :mod:`~pulslam.interop.bag_write`
and :mod:`~pulslam.interop.bag_slam` (``pulslam slam --bag``).
"""

from __future__ import annotations

from pulslam.interop.bag_common import (
    BAG_FORMATS,
    LASER_SCAN,
    ODOMETRY,
    BagEpisode,
    BagFormat,
    OdometryMessage,
    interpolate_poses,
    motion_model_covariance,
)
from pulslam.interop.bag_read import (
    bag_topics,
    read_bag,
    read_scan_odometry,
)
from pulslam.interop.bag_slam import (
    run_bag_slam,
)
from pulslam.interop.bag_write import (
    write_episode_bag,
)

__all__ = [
    "BAG_FORMATS",
    "LASER_SCAN",
    "ODOMETRY",
    "BagEpisode",
    "BagFormat",
    "OdometryMessage",
    "bag_topics",
    "interpolate_poses",
    "motion_model_covariance",
    "read_bag",
    "read_scan_odometry",
    "run_bag_slam",
    "write_episode_bag",
]

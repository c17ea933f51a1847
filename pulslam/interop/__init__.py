"""Interoperability with the robotics ecosystem.

One small module per format:

- :mod:`pulslam.interop.tum` — TUM trajectory files (``evo`` and friends read them),
- :mod:`pulslam.interop.g2o` — g2o ``VERTEX_SE2`` / ``EDGE_SE2`` pose graphs, optimised
  with GTSAM,
- :mod:`pulslam.interop.manhattan` — a seeded Manhattan-world pose-graph generator,
- :mod:`pulslam.interop.rosbag` — ROS 1 / ROS 2 bags (LaserScan + Odometry) through the
  pure-Python ``rosbags`` package: read, pair by time stamp, write simulated episodes and
  run SLAM on them.

ROS ``map_server`` maps are written by :meth:`pulslam.slam.grid.OccupancyGrid.save_ros_map`
and read back by :func:`pulslam.sims.load_world`.
"""

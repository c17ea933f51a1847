"""pulslam: SLAM-centric active exploration with the PUL-SLAM method.

Subpackages:

- :mod:`pulslam.sims` — fast 2D lidar simulator of a TurtleBot3-Burger-like robot.
- :mod:`pulslam.slam` — GTSAM pose-graph SLAM, scan matching, occupancy grids, uncertainty.
- :mod:`pulslam.explore` — frontier / RRT exploration baselines and the learned policy.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]

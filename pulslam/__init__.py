"""pulslam: SLAM-centric active exploration with the PUL-SLAM method.

Subpackages:

- :mod:`pulslam.sims` — fast 2D lidar simulator of a TurtleBot3-Burger-like robot.
- :mod:`pulslam.slam` — GTSAM pose-graph SLAM, scan matching, occupancy grids, uncertainty.
- :mod:`pulslam.explore` — frontier / RRT exploration baselines and the learned policy.

Importing the package registers the gymnasium environment ``pulslam/Explore-v0`` (by a string
entry point, so the import stays light: the simulator, SLAM and torch load on first use)::

    import gymnasium as gym
    import pulslam

    env = gym.make("pulslam/Explore-v0", world="env1")
"""

from pulslam.registration import ENV_ID, register

__version__ = "0.1.0"

register()

__all__ = ["ENV_ID", "__version__", "register"]

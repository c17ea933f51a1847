"""Fast 2D lidar simulator: worlds, a TurtleBot3-Burger-like robot and an LDS-01-like lidar.

>>> from pulslam.sims import load_world, Simulator
>>> sim = Simulator(load_world("env1"), seed=0)
>>> first = sim.reset()
>>> step = sim.step(0.2, 0.0)   # v m/s, omega rad/s, dt = 0.2 s
>>> office = load_world("generated:rooms/17")      # a procedural world (sims.procgen)
"""

from pulslam.sims.config import LidarConfig, RobotConfig, SimConfig
from pulslam.sims.formats import list_worlds, load_world
from pulslam.sims.procgen import FAMILIES, WorldSource, generate, world_source
from pulslam.sims.simulator import SimStep, Simulator
from pulslam.sims.world import World, make_world

__all__ = [
    "FAMILIES",
    "LidarConfig",
    "RobotConfig",
    "SimConfig",
    "SimStep",
    "Simulator",
    "World",
    "WorldSource",
    "generate",
    "list_worlds",
    "load_world",
    "make_world",
    "world_source",
]

"""Fast 2D lidar simulator: worlds, a TurtleBot3-Burger-like robot and an LDS-01-like lidar.

>>> from pulslam.sims import load_world, Simulator
>>> sim = Simulator(load_world("env1"), seed=0)
>>> first = sim.reset()
>>> step = sim.step(0.2, 0.0)   # v m/s, omega rad/s, dt = 0.2 s
>>> office = load_world("generated:rooms/17")      # a procedural world (sims.procgen)
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from pulslam.sims.config import LidarConfig, RobotConfig, SimConfig
    from pulslam.sims.formats import list_worlds, load_world
    from pulslam.sims.procgen import FAMILIES, WorldSource, generate, world_source
    from pulslam.sims.simulator import SimStep, Simulator
    from pulslam.sims.world import World, make_world

# Names are imported on first use, so `import pulslam.config` (which needs only the
# config models) does not pull numba and scipy in through the simulator.
_LAZY = {
    "LidarConfig": "pulslam.sims.config",
    "RobotConfig": "pulslam.sims.config",
    "SimConfig": "pulslam.sims.config",
    "list_worlds": "pulslam.sims.formats",
    "load_world": "pulslam.sims.formats",
    "SimStep": "pulslam.sims.simulator",
    "Simulator": "pulslam.sims.simulator",
    "World": "pulslam.sims.world",
    "make_world": "pulslam.sims.world",
    "FAMILIES": "pulslam.sims.procgen",
    "WorldSource": "pulslam.sims.procgen",
    "generate": "pulslam.sims.procgen",
    "world_source": "pulslam.sims.procgen",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'pulslam.sims' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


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

"""Procedural indoor worlds: thousands of seeded floor plans to train and test on.

Four families that differ a lot: ``rooms`` (office floors), ``corridors`` (corridor
networks with loops and dead ends), ``clutter`` (halls full of obstacles) and ``house``
(a few large furnished rooms, narrow doors). Each seed gives the same world in every
process; seeds are split into train / test / validation ranges that never overlap.

>>> from pulslam.sims.procgen import generate, world_source
>>> generate("house", 3).name
'generated:house/3'
>>> test_set = world_source("generated:rooms:test").worlds()     # 20 fixed worlds
>>> training = world_source("generated:all")                     # a new world per sample
"""

from pulslam.sims.procgen.build import MIN_REACHABLE, DoorInfo, Generated
from pulslam.sims.procgen.generator import FAMILIES, build, generate, world_name
from pulslam.sims.procgen.params import defaults
from pulslam.sims.procgen.sources import (
    FixedWorlds,
    GeneratedDistribution,
    WorldSource,
    is_generated,
    parse_generated,
    world_source,
)
from pulslam.sims.procgen.splits import SPLITS, check_seed, split_of

__all__ = [
    "FAMILIES",
    "MIN_REACHABLE",
    "SPLITS",
    "DoorInfo",
    "FixedWorlds",
    "Generated",
    "GeneratedDistribution",
    "WorldSource",
    "build",
    "check_seed",
    "defaults",
    "generate",
    "is_generated",
    "parse_generated",
    "split_of",
    "world_name",
    "world_source",
]

"""Where an episode's world comes from: one fixed world or a distribution drawn per episode.

A *world source* is what the environment, training and evaluation accept wherever a world is
expected:

- a :class:`~pulslam.sims.World`, a built-in name (``env1``) or a world file: one fixed world;
- ``generated:<family>/<seed>``: one procedural world (:mod:`pulslam.sims.procgen`);
- ``generated:<family>`` / ``generated:all`` / ``generated:<family>:<split>``: a
  distribution — every :meth:`WorldSource.sample` draws a new world (training split unless
  a split is named);
- several of these joined by commas (``generated:all,env1``): each episode first picks one
  entry uniformly, then draws from it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from pulslam.errors import InvalidArgumentError

GENERATED_PREFIX = "generated:"


@dataclass
class WorldSource:
    """A fixed world (``world``) or a distribution (``entries``) of worlds.

    Attributes:
        name: the spec it was made from.
        world: the fixed world (``None`` for a distribution).
        entries: the procedural sources or fixed worlds a distribution picks from.
    """

    name: str
    world: Any = None
    entries: tuple[Any, ...] = ()

    @property
    def is_distribution(self) -> bool:
        """Whether every episode may get another world."""
        return self.world is None

    def sample(self, rng: np.random.Generator) -> Any:
        """A world drawn with ``rng`` (the fixed world when there is only one)."""
        if self.world is not None:
            return self.world
        entry = self.entries[int(rng.integers(len(self.entries)))] if len(self.entries) > 1 \
            else self.entries[0]
        return entry.sample(rng) if hasattr(entry, "sample") else entry

    def first(self) -> Any:
        """A deterministic representative world (the first draw of a generator seeded 0)."""
        return self.sample(np.random.default_rng(0))


def _one(spec: str) -> Any:
    """A procedural source object, or a loaded fixed world."""
    if spec.startswith(GENERATED_PREFIX):
        from pulslam.sims.procgen import world_source

        source = world_source(spec)
        if not source.is_distribution:
            return source.worlds()[0]
        return source
    from pulslam.sims import load_world

    return load_world(spec)


def resolve_world_source(world: Any) -> WorldSource:
    """A :class:`WorldSource` for a world, a world name / path or a distribution spec.

    Raises:
        InvalidArgumentError: ``world`` is neither a World nor a string / path.
    """
    from pulslam.sims import World

    if isinstance(world, WorldSource):
        return world
    if isinstance(world, World):
        return WorldSource(world.name, world=world)
    if not isinstance(world, str | os.PathLike):
        raise InvalidArgumentError(
            f"world must be a World, a built-in world name, a world file or a "
            f"'generated:<family>' spec, got {world!r}"
        )
    spec = os.fspath(world)
    is_list = spec.startswith(GENERATED_PREFIX) or ("," in spec and not os.path.exists(spec))
    parts = [p.strip() for p in spec.split(",")] if is_list else [spec]
    if any(not p for p in parts):
        raise InvalidArgumentError(f"world {spec!r}: an empty entry in the comma-separated list")
    entries = tuple(_one(p) for p in parts)
    if len(entries) == 1 and not hasattr(entries[0], "sample"):
        return WorldSource(spec, world=entries[0])
    return WorldSource(spec, entries=entries)

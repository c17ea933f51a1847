"""World sources: where an episode's world comes from (one world, a fixed set, or a
distribution that draws a new generated world every episode).

Names understood by :func:`world_source` (and, for single worlds, by ``load_world``):

=============================== ==========================================================
``env1``, ``my_map.yaml``       one built-in or file world
``generated:rooms/17``          one generated world (family ``rooms``, seed 17)
``generated:rooms``             the train split of ``rooms``: a new world every sample
``generated:rooms:test``        the fixed test set (20 worlds); sampling draws from it
``generated:rooms+clutter``     a mix: the family is drawn uniformly, then the seed
``generated:all``               every family (``generated:all:test`` = 4 × 20 worlds)
=============================== ==========================================================
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from pulslam.errors import InvalidArgumentError
from pulslam.sims.procgen.generator import FAMILIES, check_family, generate
from pulslam.sims.procgen.params import validate
from pulslam.sims.procgen.splits import SPLITS, check_seed, check_split
from pulslam.sims.world import World

PREFIX = "generated:"
"""Names of generated worlds and distributions start with this."""

CACHE_SIZE = 32
"""Generated worlds a source keeps (about 1 MB each at 0.05 m)."""


@dataclass(frozen=True)
class GeneratedSpec:
    """A parsed ``generated:`` name.

    Attributes:
        families: the families, in the order given.
        split: the split (``"train"`` when none is named).
        seed: the seed of a single world, else ``None``.
        split_given: whether the name named its split.
    """

    families: tuple[str, ...]
    split: str
    seed: int | None
    split_given: bool


def is_generated(name: object) -> bool:
    """Whether ``name`` is a ``generated:`` world or distribution name."""
    return isinstance(name, str) and name.startswith(PREFIX)


def parse_generated(name: str) -> GeneratedSpec:
    """Parse ``generated:<families>[:<split>][/<seed>]``; errors name the bad part."""
    if not is_generated(name):
        raise InvalidArgumentError(f"world {name!r} is not a generated world name "
                                   f"(expected {PREFIX}<family>[:<split>][/<seed>])")
    body = name[len(PREFIX):]
    seed: int | None = None
    if "/" in body:
        body, seed_text = body.split("/", 1)
        try:
            seed = int(seed_text)
        except ValueError:
            raise InvalidArgumentError(f"world {name!r}: seed {seed_text!r} is not a whole "
                                       "number") from None
    split, split_given = "train", False
    if ":" in body:
        body, split = body.split(":", 1)
        check_split(split)
        split_given = True
    if not body:
        raise InvalidArgumentError(f"world {name!r}: no family; families: "
                                   f"{', '.join(FAMILIES)} or all")
    families = FAMILIES if body == "all" else tuple(body.split("+"))
    for family in families:
        check_family(family)
    if len(set(families)) != len(families):
        raise InvalidArgumentError(f"world {name!r}: a family is named twice")
    if seed is not None:
        if len(families) != 1:
            raise InvalidArgumentError(f"world {name!r}: a seed names one world of one "
                                       f"family, e.g. {PREFIX}{families[0]}/{seed}")
        check_seed(seed, split if split_given else None)
    return GeneratedSpec(families, split, seed, split_given)


@runtime_checkable
class WorldSource(Protocol):
    """Where the worlds of episodes come from.

    Attributes:
        name: the name the source was made from.
        is_distribution: whether :meth:`sample` may return different worlds (a train
            distribution, or a fixed set of several worlds such as a test split); ``False``
            for a single world.
    """

    name: str
    is_distribution: bool

    def sample(self, rng: np.random.Generator) -> World:
        """A world for the next episode, drawn with ``rng``."""
        ...

    def worlds(self) -> list[World]:
        """The fixed set of worlds (refused for train distributions, which have none)."""
        ...


@dataclass
class FixedWorlds:
    """A fixed list of worlds; :meth:`sample` draws one uniformly (a single world: always it).

    The worlds are built on first use.
    """

    name: str
    names: tuple[str, ...]
    params: dict[str, Any] = field(default_factory=dict)
    _loaded: dict[str, World] = field(default_factory=dict, repr=False)

    @property
    def is_distribution(self) -> bool:
        """Whether samples may differ (a set of several worlds), as for a distribution."""
        return len(self.names) > 1

    @classmethod
    def of(cls, world: World) -> FixedWorlds:
        source = cls(world.name, (world.name,))
        source._loaded[world.name] = world
        return source

    def _load(self, name: str) -> World:
        if name not in self._loaded:
            self._loaded[name] = _load_single(name, self.params)
        return self._loaded[name]

    def worlds(self) -> list[World]:
        return [self._load(n) for n in self.names]

    def sample(self, rng: np.random.Generator) -> World:
        if len(self.names) == 1:
            return self._load(self.names[0])
        return self._load(self.names[int(rng.integers(len(self.names)))])


@dataclass
class GeneratedDistribution:
    """New generated worlds from a split: each :meth:`sample` draws a family uniformly,
    then a seed uniformly from the split, and generates (or reuses) that world."""

    name: str
    families: tuple[str, ...]
    split: str = "train"
    params: dict[str, Any] = field(default_factory=dict)
    cache_size: int = CACHE_SIZE
    is_distribution: bool = True
    _cache: OrderedDict[tuple[str, int], World] = field(default_factory=OrderedDict, repr=False)

    def draw(self, rng: np.random.Generator) -> tuple[str, int]:
        """The ``(family, seed)`` of the next sample."""
        seeds = SPLITS[self.split]
        family = self.families[int(rng.integers(len(self.families)))]
        return family, int(seeds.start + rng.integers(len(seeds)))

    def get(self, family: str, seed: int) -> World:
        """The world of ``(family, seed)``, from the cache when it holds it."""
        key = (family, seed)
        if key in self._cache:
            self._cache.move_to_end(key)
            return self._cache[key]
        world = generate(family, seed, **self.params)
        self._cache[key] = world
        while len(self._cache) > self.cache_size:
            self._cache.popitem(last=False)
        return world

    def sample(self, rng: np.random.Generator) -> World:
        return self.get(*self.draw(rng))

    def worlds(self) -> list[World]:
        raise InvalidArgumentError(
            f"world source {self.name!r} is a distribution over the {self.split} split "
            f"({len(SPLITS[self.split]):,} seeds per family) and has no fixed list; use "
            f"{PREFIX}{'+'.join(self.families)}:test or :validation for a fixed set")


def load_generated(name: str, **params: Any) -> World:
    """The one generated world ``name`` names (``generated:<family>[:<split>]/<seed>``).

    Raises:
        InvalidArgumentError: a distribution name (use :func:`world_source`), a seed outside
            the split, or a bad parameter.
    """
    spec = parse_generated(name)
    if spec.seed is None:
        raise InvalidArgumentError(
            f"world {name!r} names a distribution of worlds, not one world; give a seed "
            f"({PREFIX}{spec.families[0]}/17) or use pulslam.sims.procgen.world_source"
            f"({name!r}) to sample from it")
    return generate(spec.families[0], spec.seed, **params)


def _load_single(name: str, params: dict[str, Any]) -> World:
    if is_generated(name):
        return load_generated(name, **params)
    from pulslam.sims.formats import load_world

    return load_world(name)


def world_source(spec: str | World, **params: Any) -> WorldSource:
    """The world source named by ``spec`` (see the module docstring for the names).

    Args:
        spec: a world name, a file, a ``generated:`` name, or a :class:`World`.
        **params: generator parameters for ``generated:`` names (see ``generate``).

    Raises:
        InvalidArgumentError, UnknownNameError, WorldError: a bad name, seed or parameter.
    """
    if isinstance(spec, World):
        return FixedWorlds.of(spec)
    name = str(spec)
    if not is_generated(name):
        if params:
            raise InvalidArgumentError(f"world {name!r}: generator parameters "
                                       f"{sorted(params)} apply only to {PREFIX} names")
        return FixedWorlds(name, (name,))
    parsed = parse_generated(name)
    for family in parsed.families:  # a bad parameter fails now, not at the first sample
        validate(family, params)
    if parsed.seed is not None:
        return FixedWorlds(name, (name,), dict(params))
    if parsed.split_given and parsed.split != "train":
        names = tuple(f"{PREFIX}{f}/{s}" for f in parsed.families for s in SPLITS[parsed.split])
        return FixedWorlds(name, names, dict(params))
    return GeneratedDistribution(name, parsed.families, parsed.split, dict(params))

"""``generate(family, seed, **params)``: one deterministic world per (family, seed, params).

Randomness comes only from ``np.random.default_rng`` seeded by a ``SeedSequence`` of the
family's fixed number, the seed and the attempt, so the same arguments give the same raster
in any process and on any machine (no ``hash()`` of strings, no set order).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np

from pulslam.errors import UnknownNameError, WorldError
from pulslam.sims.procgen import clutter, corridors, house, rooms
from pulslam.sims.procgen.build import Generated, Rejected, finish
from pulslam.sims.procgen.layout import Plan
from pulslam.sims.procgen.params import Params, validate
from pulslam.sims.procgen.splits import check_seed

FAMILIES: tuple[str, ...] = ("rooms", "corridors", "clutter", "house")
"""The generator's families, in a fixed order."""

FAMILY_KEYS: dict[str, int] = {"rooms": 1, "corridors": 2, "clutter": 3, "house": 4}
"""Fixed numbers mixed into each family's seed sequence (never change them: they define
which raster a seed gives)."""

MAX_ATTEMPTS = 40
"""Plans drawn for one seed before giving up (a plan that misses a guarantee is redrawn)."""

_PLANNERS: dict[str, Callable[[Params, np.random.Generator], tuple[Plan, str]]] = {
    "rooms": rooms.generate_plan,
    "corridors": corridors.generate_plan,
    "clutter": clutter.generate_plan,
    "house": house.generate_plan,
}


def check_family(family: str) -> str:
    """``family`` if it is known, else :class:`UnknownNameError` listing the families."""
    if family not in FAMILY_KEYS:
        raise UnknownNameError(f"unknown world family {family!r}; families: "
                               f"{', '.join(FAMILIES)}")
    return family


def world_name(family: str, seed: int) -> str:
    """The name of a generated world, e.g. ``generated:rooms/17``."""
    return f"generated:{family}/{seed}"


def build(family: str, seed: int, **params: Any) -> Generated:
    """Generate a world with what the generator knows about it (doors, reachability).

    Args:
        family: one of :data:`FAMILIES`.
        seed: a seed of one of the family's splits (see :data:`SPLITS`).
        **params: family parameters (see ``pulslam.sims.procgen.params``).

    Raises:
        UnknownNameError: unknown family.
        InvalidArgumentError: a bad seed or parameter.
        WorldError: no plan kept every guarantee in :data:`MAX_ATTEMPTS` attempts (the
            parameters are contradictory, e.g. a room count the area barely holds).
    """
    check_family(family)
    seed = check_seed(seed)
    checked = validate(family, params)
    name = world_name(family, seed)
    reasons: list[str] = []
    for attempt in range(MAX_ATTEMPTS):
        rng = np.random.default_rng(np.random.SeedSequence([FAMILY_KEYS[family], seed,
                                                            attempt]))
        try:
            plan, description = _PLANNERS[family](checked, rng)
            if params and checked.overrides():
                description += f"; parameters {checked.overrides()}"
            world, doors, reach = finish(plan, checked, name, description, rng)
        except Rejected as why:
            reasons.append(str(why))
            continue
        return Generated(world, family, seed, doors, plan.kinds.count("room"), reach,
                         attempt + 1, len(plan.sealed))
    common = Counter(reasons).most_common(1)[0][0] if reasons else "?"
    raise WorldError(f"{name}: no plan met the guarantees in {MAX_ATTEMPTS} attempts (most "
                     f"often: {common}); widen area or relax the other parameters "
                     f"{checked.overrides() or ''}".rstrip())


def generate(family: str, seed: int, **params: Any) -> Any:
    """A procedurally generated indoor world (a :class:`~pulslam.sims.World`).

    The same ``(family, seed, params)`` gives the same world in every process. Its name is
    ``generated:<family>/<seed>``; its starts keep ``start_clearance`` (0.4 m) from every
    obstacle; ``t_max``/``area_env`` follow the defaults of ``make_world``.

    >>> from pulslam.sims.procgen import generate
    >>> world = generate("rooms", 17)
    >>> world.name
    'generated:rooms/17'
    """
    return build(family, seed, **params).world

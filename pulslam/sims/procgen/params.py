"""Generator parameters: defaults per family, validation with errors that name the parameter.

Every parameter is either a number or a ``(low, high)`` range a world draws its value from
(a number ``v`` means the range ``(v, v)``). Probabilities lie in ``[0, 1]``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from pulslam.errors import InvalidArgumentError
from pulslam.sims.world import DEFAULT_ROBOT_RADIUS

Range = tuple[float, float]

PASSAGE_MARGIN = 0.1
"""A door or corridor must be at least the footprint diameter plus this many metres wide."""

MIN_RESOLUTION = 0.01
MAX_RESOLUTION = 0.1
"""Accepted cell sizes (m): finer rasters are slow to generate, coarser ones lose table legs."""

MIN_AREA = 10.0
MAX_AREA = 2000.0
"""Accepted free-area bounds (m²) of a generated world."""

COMMON_DEFAULTS: dict[str, Any] = {
    "area": (40.0, 200.0),
    "resolution": 0.05,
    "wall_thickness": 0.1,
    "door_width": (0.8, 1.0),
    "start_clearance": 0.4,
    "starts": 3,
    "robot_radius": DEFAULT_ROBOT_RADIUS,
}
"""Parameters every family takes: free area range (m²), cell size (m), wall thickness (m),
door width range (m), start clearance (m), number of start poses, footprint radius (m)."""

FAMILY_DEFAULTS: dict[str, dict[str, Any]] = {
    "rooms": {
        "rooms": None,                    # room count range; None: from the area
        "room_side": 2.4,                 # smallest room side, m
        "corridor_width": (1.2, 1.8),
        "join": 0.3,                      # P(two neighbouring rooms get a direct door)
        "furniture": 0.5,                 # P(a room gets a few pieces along its walls)
        "min_gap": 0.45,
        "sealed_rooms": 0,                # rooms left without a door (none unless asked)
    },
    "corridors": {
        "corridor_width": (1.0, 1.8),
        "spacing": (3.0, 8.0),            # distance between parallel corridor lines, m
        "loops": 0.25,                    # P(an extra lattice edge closes a loop)
        "straight": 0.6,                  # preference for corridors that run on straight
        "fire_doors": 0.15,               # P(a corridor segment has a door across it)
        "end_rooms": 0.35,                # P(a dead end opens into a small room)
    },
    "clutter": {
        "density": (0.15, 0.7),           # obstacles per m² of hall floor
        "gradient": 0.5,                  # P(density grows along the hall, env1-like)
        "min_gap": (0.42, 0.7),           # free gap between obstacles and walls, m
        "partitions": (0, 2),             # walls sticking out of the outer walls
        "shape": ("rect", "L", "U"),
    },
    "house": {
        "rooms": (3, 6),
        "room_side": 2.8,
        "door_width": (0.7, 0.85),
        "hallway": 0.5,                   # P(a narrow hallway joins the rooms)
        "corridor_width": (1.0, 1.3),
        "join": 0.2,
        "open_plan": 0.25,                # P(a wall between two rooms is a wide opening)
        "furniture": (0.8, 1.6),          # pieces per 10 m² of room
        "min_gap": 0.45,
        "sealed_rooms": 0,
    },
}
"""Family parameters and their defaults (see each family module)."""

_COUNTS = ("rooms", "partitions", "starts")
_PROBABILITIES = ("join", "loops", "straight", "fire_doors", "end_rooms",
                  "gradient", "hallway", "open_plan")
_SHAPES = ("rect", "L", "U")


@dataclass(frozen=True)
class Params:
    """Validated parameters of one family: ``values[name]`` is a number, range or tuple."""

    family: str
    values: Mapping[str, Any]

    def __getitem__(self, name: str) -> Any:
        return self.values[name]

    @property
    def res(self) -> float:
        return float(self.values["resolution"])

    @property
    def wall_cells(self) -> int:
        """Wall thickness in whole cells (at least one)."""
        return max(1, round(self.values["wall_thickness"] / self.res))

    def overrides(self) -> dict[str, Any]:
        """The parameters that differ from the family's defaults."""
        base = validate(self.family, {}).values
        return {k: v for k, v in self.values.items() if base.get(k) != v}


def defaults(family: str) -> dict[str, Any]:
    """The default parameters of ``family`` (common ones plus the family's own)."""
    merged = dict(COMMON_DEFAULTS)
    merged.update(FAMILY_DEFAULTS[family])
    return merged


def _range(name: str, value: Any, low: float, high: float, *, integer: bool = False) -> Range:
    """``value`` as a ``(lo, hi)`` range inside ``[low, high]``, or a clear error."""
    if isinstance(value, bool):
        raise InvalidArgumentError(f"parameter {name}={value!r}: expected a number or a "
                                   "(low, high) pair")
    if isinstance(value, int | float):
        pair = (value, value)
    elif isinstance(value, list | tuple) and len(value) == 2:
        pair = (value[0], value[1])
    else:
        raise InvalidArgumentError(f"parameter {name}={value!r}: expected a number or a "
                                   "(low, high) pair")
    try:
        lo, hi = float(pair[0]), float(pair[1])
    except (TypeError, ValueError):
        raise InvalidArgumentError(f"parameter {name}={value!r}: not numbers") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise InvalidArgumentError(f"parameter {name}={value!r}: values must be finite")
    if integer and (lo != math.floor(lo) or hi != math.floor(hi)):
        raise InvalidArgumentError(f"parameter {name}={value!r}: expected whole numbers")
    if lo > hi:
        raise InvalidArgumentError(f"parameter {name}={value!r}: inverted range, low {lo:g} "
                                   f"> high {hi:g}; give (low, high) with low ≤ high")
    if lo < low or hi > high:
        raise InvalidArgumentError(f"parameter {name}={value!r}: must lie in "
                                   f"[{low:g}, {high:g}]")
    return (lo, hi)


def validate(family: str, given: Mapping[str, Any]) -> Params:
    """Merge ``given`` over the family defaults and check every value.

    Raises:
        InvalidArgumentError: an unknown parameter, a value of the wrong kind, an inverted or
            out-of-bounds range, a door or corridor the footprint cannot pass, or a room
            count that cannot fit the area.
    """
    values = defaults(family)
    for key in given:
        if key not in values:
            raise InvalidArgumentError(
                f"unknown parameter {key!r} for family {family!r}; valid: "
                f"{', '.join(sorted(values))}")
    values.update(given)

    res = _range("resolution", values["resolution"], MIN_RESOLUTION, MAX_RESOLUTION)[0]
    values["resolution"] = res
    radius = _range("robot_radius", values["robot_radius"], 0.01, 1.0)[0]
    values["robot_radius"] = radius
    values["area"] = _range("area", values["area"], MIN_AREA, MAX_AREA)
    wall = _range("wall_thickness", values["wall_thickness"], res, 1.0)[0]
    values["wall_thickness"] = wall
    passage = 2 * radius + PASSAGE_MARGIN
    values["door_width"] = _range("door_width", values["door_width"], 0.0, 5.0)
    if values["door_width"][0] < passage:
        raise InvalidArgumentError(
            f"parameter door_width={given.get('door_width', values['door_width'])!r}: a door "
            f"must be at least {passage:.2f} m wide (footprint diameter {2 * radius:.2f} m "
            f"+ {PASSAGE_MARGIN} m) for the robot to pass")
    if "corridor_width" in values:
        values["corridor_width"] = _range("corridor_width", values["corridor_width"], 0.0, 10.0)
        if values["corridor_width"][0] < max(passage, values["door_width"][1]):
            raise InvalidArgumentError(
                f"parameter corridor_width={values['corridor_width']!r}: must be at least "
                f"{max(passage, values['door_width'][1]):.2f} m (the widest door, and the "
                "footprint diameter + margin)")
    values["start_clearance"] = _range("start_clearance", values["start_clearance"],
                                       radius, 5.0)[0]
    for key in _COUNTS:
        if key in values and values[key] is not None:
            values[key] = _range(key, values[key], 1 if key != "partitions" else 0, 10_000,
                                 integer=True)
    values["starts"] = int(values["starts"][0])
    for key in _PROBABILITIES:
        if key in values:
            values[key] = _range(key, values[key], 0.0, 1.0)[0]
    if family in ("rooms", "house"):
        values["furniture"] = (_range("furniture", values["furniture"], 0.0, 1.0)[0]
                               if family == "rooms"
                               else _range("furniture", values["furniture"], 0.0, 10.0))
        values["room_side"] = _range("room_side", values["room_side"], 1.5, 20.0)[0]
        if values["room_side"] < values["door_width"][1] + 2 * wall + 0.3:
            raise InvalidArgumentError(
                f"parameter room_side={values['room_side']:g}: must leave room for the widest "
                f"door ({values['door_width'][1]:g} m) plus 0.15 m and a wall each side")
        _check_room_count(values)
        values["sealed_rooms"] = _sealed_count(values["sealed_rooms"], values["rooms"])
    if "min_gap" in values:
        values["min_gap"] = _range("min_gap", values["min_gap"], passage, 5.0)
    if family == "corridors":
        values["spacing"] = _range("spacing", values["spacing"], 0.5, 50.0)
        need = values["corridor_width"][1] + wall + 0.5
        if values["spacing"][0] < need:
            raise InvalidArgumentError(
                f"parameter spacing={values['spacing']!r}: corridor lines must be at least "
                f"{need:.2f} m apart (widest corridor + wall + 0.5 m)")
    if family == "clutter":
        values["density"] = _range("density", values["density"], 0.0, 5.0)
        shape = values["shape"]
        shapes = (shape,) if isinstance(shape, str) else tuple(shape)
        if not shapes or any(s not in _SHAPES for s in shapes):
            raise InvalidArgumentError(f"parameter shape={shape!r}: expected one or more of "
                                       f"{', '.join(_SHAPES)}")
        values["shape"] = shapes
    return Params(family, values)


def _check_room_count(values: dict[str, Any]) -> None:
    """Refuse room counts whose smallest rooms cannot fit the largest allowed area."""
    rooms = values["rooms"]
    if rooms is None:
        return
    side = values["room_side"]
    smallest = rooms[0] * side * side
    if smallest > values["area"][1]:
        shown = f"{rooms[0]:g}" if rooms[0] == rooms[1] else f"({rooms[0]:g}, {rooms[1]:g})"
        raise InvalidArgumentError(
            f"parameter rooms={shown}: {rooms[0]:g} rooms of at least "
            f"{side:g} m × {side:g} m need {smallest:.0f} m², more than the largest area "
            f"{values['area'][1]:g} m²; lower rooms or raise area")


def _sealed_count(value: Any, rooms: Range | None) -> int:
    """``sealed_rooms`` as a whole number, fewer than the smallest room count asked for."""
    lo, hi = _range("sealed_rooms", value, 0, 10_000, integer=True)
    if lo != hi:
        raise InvalidArgumentError(f"parameter sealed_rooms={value!r}: expected one whole "
                                   "number of rooms")
    if rooms is not None and lo >= rooms[0]:
        raise InvalidArgumentError(
            f"parameter sealed_rooms={lo:g}: must be fewer than the smallest room count "
            f"{rooms[0]:g} (at least one room keeps a door)")
    return int(lo)

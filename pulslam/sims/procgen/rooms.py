"""Family ``rooms``: office and apartment floors, rooms off corridors.

A rectangular floor is crossed by one or two corridors along its length and up to two
across it (crossing corridors make loops). The bands of floor between corridors are cut
into rooms by binary space partition; deep bands give inner rooms reached only through a
neighbour (apartments). Every room that borders a corridor gets a door to it where that
keeps the floor a tree; rooms off the corridors join through a neighbour; then neighbouring
rooms get extra direct doors with probability ``join`` (loops through rooms). Sometimes a
corner room is left out, giving an L-shaped outline. A few pieces of furniture stand along
the walls (desks on legs, cabinets).
"""

from __future__ import annotations

import math

import numpy as np

from pulslam.sims.procgen import furniture as fur
from pulslam.sims.procgen.build import Rejected
from pulslam.sims.procgen.layout import (
    Plan,
    Rect,
    SharedWall,
    UnionFind,
    cells,
    door_through,
    overlapping,
    shared_walls,
    strips,
    subdivide,
)
from pulslam.sims.procgen.params import Params

WALL_SHARE = 0.1
"""Rough share of a floor's interior taken by walls (sizing only; the area is checked)."""


def floor_size(area: float, aspect_range: tuple[float, float], rng: np.random.Generator
               ) -> tuple[float, float]:
    """``(width, height)`` m of a rectangle of ``area`` m² with a random aspect ratio, in a
    random orientation."""
    aspect = float(rng.uniform(*aspect_range))
    width = math.sqrt(area * aspect)
    height = area / width
    return (width, height) if rng.random() < 0.5 else (height, width)


def corridor_strips(plan_len: int, n: int, width: int, min_band: int, wall: int,
                    rng: np.random.Generator) -> tuple[list[tuple[int, int]],
                                                       list[tuple[int, int]]]:
    """:func:`strips` with at least one band of rooms."""
    corridors, bands = strips(plan_len, n, width, min_band, wall, rng)
    if not bands:
        return [], [(0, plan_len)]
    return corridors, bands


def _joined(n: int, walls: list[SharedWall], pairs: list[tuple[int, int]]) -> UnionFind:
    sets = UnionFind(n)
    for w in walls:
        sets.union(w.a, w.b)
    for i, j in pairs:
        sets.union(i, j)
    return sets


def seal_rooms(plan: Plan, walls: list[SharedWall], count: int,
               rng: np.random.Generator) -> None:
    """Choose ``count`` rooms to leave without a door (``plan.sealed``), in a random order,
    each only if the other unsealed spaces stay joinable (or :class:`Rejected`)."""
    n = len(plan.spaces)
    pairs = overlapping(plan.spaces)
    for i in rng.permutation(n).tolist():
        if len(plan.sealed) == count:
            break
        if plan.kinds[i] != "room":
            continue
        shut = set(plan.sealed) | {i}
        sets = _joined(n, [w for w in walls if w.a not in shut and w.b not in shut],
                       [(a, b) for a, b in pairs if a not in shut and b not in shut])
        if len({sets.find(k) for k in range(n) if k not in shut}) == 1:
            plan.sealed.append(i)
    if len(plan.sealed) < count:
        raise Rejected(f"cannot seal {count} rooms and keep the rest joined")


def connect(plan: Plan, params: Params, rng: np.random.Generator, *, prefer_corridors: bool,
            join: float, wide: float = 0.0) -> int:
    """Carve doors so every space is reachable: a random spanning tree over the shared
    walls (doors to corridors first when ``prefer_corridors``), then extra doors between
    neighbours with probability ``join``; with probability ``wide`` a door between two
    rooms is a wide opening (open plan). The ``sealed_rooms`` rooms chosen by
    :func:`seal_rooms` get no door. Returns the number of doors."""
    res = params.res
    lo_w, hi_w = params["door_width"]
    margin = cells(0.1, res)
    widest = cells(hi_w, res)
    walls = shared_walls(plan.spaces, plan.wall, widest + 2 * margin)
    if params["sealed_rooms"]:
        seal_rooms(plan, walls, int(params["sealed_rooms"]), rng)
        walls = [w for w in walls if w.a not in plan.sealed and w.b not in plan.sealed]
    sets = _joined(len(plan.spaces), [], overlapping(plan.spaces))

    def is_corridor(w: SharedWall) -> bool:
        return plan.kinds[w.a] == "corridor" or plan.kinds[w.b] == "corridor"

    keys = rng.random(len(walls))
    order = sorted(range(len(walls)),
                   key=lambda k: (0.0 if (prefer_corridors and is_corridor(walls[k])) else 1.0)
                   + float(keys[k]))
    chosen: list[SharedWall] = []
    for k in order:
        if sets.union(walls[k].a, walls[k].b):
            chosen.append(walls[k])
    if sets.groups() > 1 + len(plan.sealed):
        raise Rejected("spaces cannot all be joined")
    tree = {id(w) for w in chosen}
    for w in walls:
        if id(w) not in tree and rng.random() < (join if not is_corridor(w) else join / 2):
            chosen.append(w)
    for w in chosen:
        width = cells(float(rng.uniform(lo_w, hi_w)), res)
        if wide > 0 and not is_corridor(w) and rng.random() < wide:
            width = max(width, min(w.length - 2 * margin, cells(float(rng.uniform(1.5, 2.5)),
                                                                res)))
        plan.add_door(door_through(w, width, margin, rng))
    return len(chosen)


def drop_corner_room(plan: Plan, interior: Rect, rng: np.random.Generator) -> None:
    """Leave one room touching two outer walls uncarved (an L-shaped outline), if the rest
    stays connected."""
    corners = [i for i, (r, k) in enumerate(zip(plan.spaces, plan.kinds, strict=True))
               if k == "room" and (r.r0 == interior.r0 or r.r1 == interior.r1)
               and (r.c0 == interior.c0 or r.c1 == interior.c1)]
    if not corners:
        return
    drop = corners[int(rng.integers(len(corners)))]
    rest = [r for i, r in enumerate(plan.spaces) if i != drop]
    sets = _joined(len(rest), shared_walls(rest, plan.wall, 1), overlapping(rest))
    if sets.groups() == 1 and len(rest) > 1:
        del plan.spaces[drop]
        del plan.kinds[drop]


def doors_of(plan: Plan, index: int) -> list[tuple[fur.Box, int]]:
    """Boxes (m) and passage axes of the doors of space ``index``."""
    return [(d.rect.metres(plan.res), d.axis) for d in plan.doors if index in (d.a, d.b)]


def furnish_office(plan: Plan, params: Params, rng: np.random.Generator) -> int:
    """Desks on legs and cabinets along the walls of some rooms; returns the piece count."""
    res = params.res
    gap = float(rng.uniform(*params["min_gap"]))
    count = 0
    for i, (room, kind) in enumerate(zip(plan.spaces, plan.kinds, strict=True)):
        if kind != "room" or rng.random() >= params["furniture"]:
            continue
        area = room.metres(res)
        placer = fur.Placer([area], gap, fur.door_zones(doors_of(plan, i), 0.8))
        for _ in range(int(rng.integers(1, 4))):
            if rng.random() < 0.6:
                spot = fur.against_wall(area, float(rng.uniform(0.6, 0.8)),
                                        float(rng.uniform(1.0, 1.6)), rng)
                piece = None if spot is None else fur.legged("desk", *spot, res)
            else:
                spot = fur.against_wall(area, float(rng.uniform(0.35, 0.6)),
                                        float(rng.uniform(0.8, 2.0)), rng)
                piece = None if spot is None else fur.solid("cabinet", *spot)
            if piece is not None and placer.add(piece):
                piece.paint(plan.solid, res)
                count += 1
    return count


def empty_floor(params: Params, share: float, aspect_range: tuple[float, float],
                rng: np.random.Generator) -> tuple[Plan, Rect]:
    """A solid plan around a rectangular interior of the drawn free area times ``share``
    (walls, furniture) with an aspect ratio in ``aspect_range``; ``(plan, interior)``."""
    res = params.res
    t = params.wall_cells
    target = float(rng.uniform(*params["area"]))
    width_m, height_m = floor_size(target * share, aspect_range, rng)
    wc, hc = cells(width_m, res), cells(height_m, res)
    interior = Rect(t + 1, t + 1, t + 1 + hc, t + 1 + wc)
    return Plan.empty(hc + 2 * t + 2, wc + 2 * t + 2, res, t), interior


def generate_plan(params: Params, rng: np.random.Generator) -> tuple[Plan, str]:
    """A ``rooms`` floor plan and a one-line description."""
    res = params.res
    plan, interior = empty_floor(params, 1 + WALL_SHARE, (1.0, 2.2), rng)
    t, hc, wc = plan.wall, interior.h, interior.w
    side = cells(params["room_side"], res)
    cw = cells(float(rng.uniform(*params["corridor_width"])), res)
    long_rows = hc >= wc  # corridors run along the longer side
    n_long = 1 + int(min(hc, wc) * res > 11.0 and rng.random() < 0.5)
    n_cross = int(rng.choice(3, p=[0.45, 0.4, 0.15])) if max(hc, wc) * res > 9.0 else 0
    along, bands_a = corridor_strips(wc if long_rows else hc, n_long, cw, side, t, rng)
    across, bands_b = corridor_strips(hc if long_rows else wc, n_cross, cw, side, t, rng)
    if not long_rows:
        along, bands_a, across, bands_b = across, bands_b, along, bands_a
    # along: intervals of columns (vertical corridors); across: intervals of rows
    for c0, c1 in along:
        plan.carve(Rect(interior.r0, interior.c0 + c0, interior.r1, interior.c0 + c1),
                   "corridor")
    for r0, r1 in across:
        plan.spaces.append(Rect(interior.r0 + r0, interior.c0, interior.r0 + r1, interior.c1))
        plan.kinds.append("corridor")
    blocks = [Rect(interior.r0 + r0, interior.c0 + c0, interior.r0 + r1, interior.c0 + c1)
              for r0, r1 in bands_b for c0, c1 in bands_a]
    block_m2 = sum(b.cells for b in blocks) * res * res
    if params["rooms"] is not None:
        lo, hi = params["rooms"]
        n_rooms = int(rng.integers(int(lo), int(hi) + 1))
    else:
        n_rooms = max(1, round(block_m2 / float(rng.uniform(10.0, 22.0))))
    rooms = subdivide(blocks, max(n_rooms, len(blocks)), side, t, rng)
    if params["rooms"] is not None and len(rooms) < params["rooms"][0]:
        raise Rejected("rooms do not fit")
    for r in rooms:
        plan.spaces.append(r)
        plan.kinds.append("room")
    wanted = params["rooms"]
    if rng.random() < 0.35 and (wanted is None or len(rooms) > wanted[0]):
        drop_corner_room(plan, interior, rng)
    if wanted is not None and not wanted[0] <= plan.kinds.count("room") <= wanted[1]:
        raise Rejected("room count outside the range")
    for r in plan.spaces:
        plan.carve(r)
    n_doors = connect(plan, params, rng, prefer_corridors=True, join=params["join"])
    pieces = furnish_office(plan, params, rng)
    n_room = plan.kinds.count("room")
    n_corr = plan.kinds.count("corridor")
    return plan, (f"office floor: {n_room} rooms off {n_corr} corridor(s), {n_doors} doors, "
                  f"{pieces} pieces of furniture")

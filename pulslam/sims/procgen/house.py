"""Family ``house``: a few large furnished rooms joined by narrow doors (tb3_house-like).

A floor is cut into ``rooms`` large rooms (sides ≥ ``room_side``), sometimes along a narrow
hallway (``hallway``, ``corridor_width``). Rooms join through narrow doors
(``door_width``, 0.7–0.85 m) on a random spanning tree, plus extra doors (``join``); some
walls between rooms are wide openings (``open_plan``). Rooms are furnished at
``furniture`` pieces per 10 m²: beds, sofas, wardrobes and counters against the walls;
dining sets (a table on legs with chairs), coffee tables on legs, round tables on one
pedestal and plant pots standing free, keeping ``min_gap`` between pieces (narrow
passages) and the door approaches clear.
"""

from __future__ import annotations

import numpy as np

from pulslam.sims.procgen import furniture as fur
from pulslam.sims.procgen.build import Rejected
from pulslam.sims.procgen.layout import Plan, Rect, cells, subdivide
from pulslam.sims.procgen.params import Params
from pulslam.sims.procgen.rooms import (
    WALL_SHARE,
    connect,
    corridor_strips,
    doors_of,
    drop_corner_room,
    empty_floor,
)

FURNITURE_SHARE = 0.1
"""Rough share of the floor under furniture the robot cannot enter (sizing only)."""

# (kind, depth range m, length range m) of pieces that stand against a wall
_WALL_PIECES = (
    ("bed", (1.4, 2.0), (0.9, 1.6)),
    ("sofa", (0.8, 0.95), (1.6, 2.4)),
    ("wardrobe", (0.4, 0.6), (0.8, 2.0)),
    ("counter", (0.55, 0.65), (1.5, 3.0)),
)


def _free_piece(room: fur.Box, res: float, rng: np.random.Generator) -> fur.Piece:
    x0, y0, x1, y1 = room
    x, y = float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))
    roll = rng.random()
    if roll < 0.35:
        w, h = float(rng.uniform(1.0, 1.8)), float(rng.uniform(0.7, 1.0))
        if rng.random() < 0.5:
            w, h = h, w
        return fur.dining_set(x - w / 2, y - h / 2, w, h, res, rng)
    if roll < 0.6:
        w, h = float(rng.uniform(0.9, 1.2)), float(rng.uniform(0.5, 0.6))
        if rng.random() < 0.5:
            w, h = h, w
        return fur.legged("coffee_table", x - w / 2, y - h / 2, w, h, res)
    if roll < 0.8:
        return fur.round_table(x, y, float(rng.uniform(0.4, 0.6)))
    return fur.cylinder(x, y, float(rng.uniform(0.12, 0.25)))


def furnish(plan: Plan, params: Params, rng: np.random.Generator) -> int:
    """Furniture in every room; returns the number of pieces placed."""
    res = params.res
    gap = float(rng.uniform(*params["min_gap"]))
    count = 0
    for i, (room, kind) in enumerate(zip(plan.spaces, plan.kinds, strict=True)):
        if kind != "room":
            continue
        area = room.metres(res)
        m2 = room.cells * res * res
        wanted = round(m2 / 10.0 * float(rng.uniform(*params["furniture"])))
        placer = fur.Placer([area], gap, fur.door_zones(doors_of(plan, i), 0.9))
        for _ in range(6 * wanted):
            if len(placer.placed) >= wanted:
                break
            if rng.random() < 0.5:
                name, depth, length = _WALL_PIECES[int(rng.integers(len(_WALL_PIECES)))]
                spot = fur.against_wall(area, float(rng.uniform(*depth)),
                                        float(rng.uniform(*length)), rng)
                if spot is None:
                    continue
                piece = fur.solid(name, *spot)
                ok = placer.add(piece, touch=True)
            else:
                piece = _free_piece(area, res, rng)
                ok = placer.add(piece, touch=False)
            if ok:
                piece.paint(plan.solid, res)
                count += 1
    return count


def generate_plan(params: Params, rng: np.random.Generator) -> tuple[Plan, str]:
    """A ``house`` plan and a one-line description."""
    res = params.res
    share = 1 + WALL_SHARE + FURNITURE_SHARE * float(np.mean(params["furniture"])) / 1.2
    plan, interior = empty_floor(params, share, (1.0, 1.8), rng)
    t, hc, wc = plan.wall, interior.h, interior.w
    side = cells(params["room_side"], res)
    blocks = [interior]
    if rng.random() < params["hallway"]:
        cw = cells(float(rng.uniform(*params["corridor_width"])), res)
        along_cols = wc >= hc  # the hallway runs along the longer side
        hall, bands = corridor_strips(hc if along_cols else wc, 1, cw, side, t, rng)
        for a, b in hall:
            rect = (Rect(interior.r0 + a, interior.c0, interior.r0 + b, interior.c1)
                    if along_cols else
                    Rect(interior.r0, interior.c0 + a, interior.r1, interior.c0 + b))
            plan.spaces.append(rect)
            plan.kinds.append("corridor")
        blocks = [Rect(interior.r0 + a, interior.c0, interior.r0 + b, interior.c1)
                  if along_cols else
                  Rect(interior.r0, interior.c0 + a, interior.r1, interior.c0 + b)
                  for a, b in bands]
    lo, hi = params["rooms"]
    n_rooms = int(rng.integers(int(lo), int(hi) + 1))
    rooms = subdivide(blocks, max(n_rooms, len(blocks)), side, t, rng)
    if len(rooms) < lo:
        raise Rejected("rooms do not fit")
    for r in rooms:
        plan.spaces.append(r)
        plan.kinds.append("room")
    if len(rooms) > max(3, lo) and rng.random() < 0.3:
        drop_corner_room(plan, interior, rng)
    if not lo <= plan.kinds.count("room") <= hi:
        raise Rejected("room count outside the range")
    for r in plan.spaces:
        plan.carve(r)
    n_doors = connect(plan, params, rng, prefer_corridors=True, join=params["join"],
                      wide=params["open_plan"])
    pieces = furnish(plan, params, rng)
    hallway = " along a hallway" if "corridor" in plan.kinds else ""
    return plan, (f"house: {plan.kinds.count('room')} furnished rooms{hallway}, "
                  f"{n_doors} doors, {pieces} pieces of furniture")

"""Family ``corridors``: long corridors, junctions, dead ends and loops.

Corridors follow the lines of an irregular lattice (random spacing between lines, one
width per line). A random tree grows over the lattice from one junction, preferring to run
on straight (``straight``), until the corridors hold the drawn free area; then lattice
edges between reached junctions close loops with probability ``loops`` (where loop closure
matters). Dead ends stay, and some open through a door into a small room (``end_rooms``);
some corridor segments have a fire door across them (``fire_doors``).
"""

from __future__ import annotations

import math

import numpy as np

from pulslam.sims.procgen.build import Rejected
from pulslam.sims.procgen.layout import Door, Plan, Rect, cells
from pulslam.sims.procgen.params import Params

Node = tuple[int, int]
Edge = tuple[Node, Node]


def _edge_rect(a: Node, b: Node, xs: list[int], ys: list[int], width: int) -> Rect:
    """Cells of the corridor from junction ``a`` to ``b`` (square caps of half a width)."""
    (i0, j0), (i1, j1) = sorted((a, b))
    lo = width // 2
    if j0 == j1:  # along x
        return Rect(ys[j0] - lo, xs[i0] - lo, ys[j0] - lo + width, xs[i1] - lo + width)
    return Rect(ys[j0] - lo, xs[i0] - lo, ys[j1] - lo + width, xs[i0] - lo + width)


def _neighbours(node: Node, nx: int, ny: int) -> list[Node]:
    i, j = node
    return [(a, b) for a, b in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1))
            if 0 <= a < nx and 0 <= b < ny]


def _grow(shape: tuple[int, int], came: dict[Node, Node | None], tree: list[Edge],
          area: float, target: float, area_m2: dict[Edge, float], straight: float,
          rng: np.random.Generator) -> float:
    """Grow the random tree (``came``: reached junction → the one it was reached from) until
    its edges hold ``target`` m²; straight continuations weigh ``1 + 4·straight``. Returns
    the area reached."""
    while area < target:
        options: list[Edge] = []
        weights: list[float] = []
        for node in sorted(came):
            for nxt in _neighbours(node, *shape):
                if nxt in came:
                    continue
                options.append((node, nxt))
                prev = came[node]
                on = prev is not None and (nxt[0] - node[0], nxt[1] - node[1]) == (
                    node[0] - prev[0], node[1] - prev[1])
                weights.append(1.0 + 4.0 * straight * on)
        if not options:
            break
        p = np.asarray(weights) / sum(weights)
        a, b = options[int(rng.choice(len(options), p=p))]
        came[b] = a
        tree.append(_key(a, b))
        area += area_m2[_key(a, b)]
    return area


def _key(a: Node, b: Node) -> Edge:
    return (a, b) if a <= b else (b, a)


def generate_plan(params: Params, rng: np.random.Generator) -> tuple[Plan, str]:
    """A ``corridors`` plan and a one-line description."""
    res = params.res
    t = params.wall_cells
    lo_a, hi_a = params["area"]
    target = float(rng.uniform(lo_a, hi_a))
    s_lo, s_hi = params["spacing"]
    w_lo, w_hi = params["corridor_width"]
    s_mid, w_mid = (s_lo + s_hi) / 2, (w_lo + w_hi) / 2
    # a lattice whose every edge would hold about 1.8× the target: the tree then reaches
    # most junctions, leaving room for loops and dead ends
    n = math.ceil((1 + math.sqrt(1 + 1.8 * target / (s_mid * w_mid))) / 2)
    skew = int(rng.integers(-1, 2))
    nx, ny = min(max(n + skew, 2), 60), min(max(n - skew, 2), 60)
    margin = cells(w_hi + 5.0 + 2 * params["wall_thickness"], res)
    xs = [margin + cells(float(v), res) for v in np.cumsum(rng.uniform(s_lo, s_hi, nx))]
    ys = [margin + cells(float(v), res) for v in np.cumsum(rng.uniform(s_lo, s_hi, ny))]
    row_w = [cells(float(rng.uniform(w_lo, w_hi)), res) for _ in range(ny)]
    col_w = [cells(float(rng.uniform(w_lo, w_hi)), res) for _ in range(nx)]
    plan = Plan.empty(ys[-1] + margin, xs[-1] + margin, res, t)

    def width(e: Edge) -> int:
        (i0, j0), (_i1, j1) = e
        return row_w[j0] if j0 == j1 else col_w[i0]

    edges = sorted({_key(a, b) for i in range(nx) for j in range(ny)
                    for a in [(i, j)] for b in _neighbours(a, nx, ny)})
    area_m2 = {e: (abs(xs[e[1][0]] - xs[e[0][0]]) + abs(ys[e[1][1]] - ys[e[0][1]]))
               * width(e) * res * res for e in edges}
    start = (int(rng.integers(nx)), int(rng.integers(ny)))
    came: dict[Node, Node | None] = {start: None}
    tree: list[Edge] = []
    share = 1.0 - 0.5 * params["loops"]  # the rest of the area goes to loops
    area = _grow((nx, ny), came, tree, 0.0, target * share, area_m2, params["straight"], rng)
    used = set(tree)
    loops = 0
    for e in edges:
        if e in used or e[0] not in came or e[1] not in came:
            continue
        if rng.random() < params["loops"] and area + area_m2[e] <= target:
            used.add(e)
            area += area_m2[e]
            loops += 1
    if area < target:  # too few loops fitted: more corridors
        area = _grow((nx, ny), came, tree, area, target, area_m2, params["straight"], rng)
        used |= set(tree)
    ordered = sorted(used)
    for e in ordered:
        plan.carve(_edge_rect(e[0], e[1], xs, ys, width(e)), "corridor")
    fire = _fire_doors(plan, ordered, xs, ys, width, params, rng)
    rooms = _end_rooms(plan, ordered, xs, ys, width, params, rng)
    if not plan.spaces:
        raise Rejected("no corridor")
    return plan, (f"corridors: {len(ordered)} segments, {loops} loop(s), {rooms} end room(s), "
                  f"{fire} fire door(s)")


def _door_width(params: Params, corridor: int, rng: np.random.Generator) -> int:
    lo, hi = params["door_width"]
    return min(cells(float(rng.uniform(lo, hi)), params.res), corridor)


def _fire_doors(plan: Plan, edges: list[Edge], xs: list[int], ys: list[int], width,
                params: Params, rng: np.random.Generator) -> int:
    """A wall with a door across some segments, away from the junctions."""
    t = plan.wall
    count = 0
    for e in edges:
        if rng.random() >= params["fire_doors"]:
            continue
        (i0, j0), (i1, j1) = e
        w = width(e)
        along_x = j0 == j1
        a, b = (xs[i0], xs[i1]) if along_x else (ys[j0], ys[j1])
        clear = cells(1.0, plan.res) + max(w, 1)
        if b - a < 2 * clear + t:
            continue
        at = int(rng.integers(a + clear, b - clear - t + 1))
        dw = _door_width(params, w, rng)
        if w - dw < 2:
            continue
        lo = (ys[j0] if along_x else xs[i0]) - w // 2
        off = lo + int(rng.integers(0, w - dw + 1))
        if along_x:
            plan.fill(Rect(lo, at, lo + w, at + t))
            plan.add_door(Door(Rect(off, at, off + dw, at + t), axis=1))
        else:
            plan.fill(Rect(at, lo, at + t, lo + w))
            plan.add_door(Door(Rect(at, off, at + t, off + dw), axis=0))
        count += 1
    return count


def _end_rooms(plan: Plan, edges: list[Edge], xs: list[int], ys: list[int], width,
               params: Params, rng: np.random.Generator) -> int:
    """Small rooms behind a door at some dead ends."""
    res, t = plan.res, plan.wall
    degree: dict[Node, list[Edge]] = {}
    for e in edges:
        for v in e:
            degree.setdefault(v, []).append(e)
    count = 0
    for node in sorted(degree):
        if len(degree[node]) != 1 or rng.random() >= params["end_rooms"]:
            continue
        e = degree[node][0]
        other = e[1] if e[0] == node else e[0]
        dx, dy = node[0] - other[0], node[1] - other[1]
        w = width(e)
        cx, cy = xs[node[0]], ys[node[1]]
        depth = cells(float(rng.uniform(2.5, 4.5)), res)
        span = max(cells(float(rng.uniform(2.5, 4.5)), res), w + 2)
        shift = int(rng.integers(-(span - w) // 2, (span - w) // 2 + 1))
        # the corridor's end cap lies `w - w//2` cells past the junction line going up/right
        # and `w//2` going down/left (see _edge_rect); the wall with the door comes next
        if dx:
            wall0 = cx + (w - w // 2) if dx > 0 else cx - w // 2 - t
            near = wall0 + t if dx > 0 else wall0 - depth
            room = Rect(cy - span // 2 + shift, near, cy - span // 2 + shift + span, near + depth)
        else:
            wall0 = cy + (w - w // 2) if dy > 0 else cy - w // 2 - t
            near = wall0 + t if dy > 0 else wall0 - depth
            room = Rect(near, cx - span // 2 + shift, near + depth, cx - span // 2 + shift + span)
        grown = Rect(room.r0 - t, room.c0 - t, room.r1 + t, room.c1 + t)
        h, wd = plan.solid.shape
        if grown.r0 < 0 or grown.c0 < 0 or grown.r1 > h or grown.c1 > wd:
            continue
        if not plan.solid[grown.r0:grown.r1, grown.c0:grown.c1].all():
            continue
        dw = _door_width(params, w, rng)
        lo = (cy if dx else cx) - w // 2 + int(rng.integers(0, w - dw + 1))
        door = (Door(Rect(lo, wall0, lo + dw, wall0 + t), axis=1) if dx
                else Door(Rect(wall0, lo, wall0 + t, lo + dw), axis=0))
        plan.carve(room, "room")
        plan.add_door(door)
        count += 1
    return count

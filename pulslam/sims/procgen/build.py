"""Turn a finished plan into a :class:`World` and check the guarantees on the way.

Guarantees checked for every generated world (a plan that misses one is discarded and the
generator draws the next attempt from the same seed):

* at least :data:`MIN_REACHABLE` of the footprint-sweepable free space is reachable from
  the starts (in practice all of it: nothing is sealed);
* the free area lies in the requested range;
* every start pose keeps ``start_clearance`` from every obstacle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from pulslam.sims.procgen.layout import Plan
from pulslam.sims.procgen.params import Params
from pulslam.sims.world import World, configuration_space, make_world

MIN_REACHABLE = 0.95
"""Least share of the sweepable free space the start must reach."""


@dataclass(frozen=True)
class DoorInfo:
    """A door of a generated world in the world frame.

    Attributes:
        center: ``(x, y)`` m, the middle of the opening.
        width: clear width of the opening, m.
        depth: thickness of the wall it goes through, m.
        axis: direction of passage: 0 along y, 1 along x.
    """

    center: tuple[float, float]
    width: float
    depth: float
    axis: int


@dataclass(frozen=True)
class Generated:
    """A generated world with what the generator knows about it.

    Attributes:
        world: the world.
        family, seed: what made it.
        doors: its doors (world frame).
        reachable: share of the sweepable free space reachable from the starts.
        attempts: plans drawn until one kept every guarantee (1 = the first).
    """

    world: World
    family: str
    seed: int
    doors: tuple[DoorInfo, ...]
    reachable: float
    attempts: int


class Rejected(Exception):
    """A plan missed a guarantee; the generator tries its next attempt."""


def _sweep(cspace: NDArray[np.bool_], occupancy: NDArray[np.bool_], radius_cells: float
           ) -> NDArray[np.bool_]:
    """Cells within the footprint radius of a c-space cell (what the disc can cover)."""
    if not cspace.any():
        return np.zeros_like(cspace)
    return (ndimage.distance_transform_edt(~cspace) <= radius_cells) & ~occupancy


def finish(plan: Plan, params: Params, name: str, description: str,
           rng: np.random.Generator) -> tuple[World, tuple[DoorInfo, ...], float]:
    """Crop the plan, pick starts, build the world and check it (or raise :class:`Rejected`).

    The raster is cropped to the free cells plus one wall thickness on every side, and
    shifted so the lower-left corner of the free space's bounding box is the world origin
    ``(0, 0)`` (the raster's origin is ``(−wall, −wall)`` m, as for the built-in worlds).
    """
    res = params.res
    free = ~plan.solid
    rows = np.flatnonzero(free.any(axis=1))
    cols = np.flatnonzero(free.any(axis=0))
    if rows.size == 0:
        raise Rejected("nothing carved")
    t = plan.wall
    r0, r1 = rows[0] - t, rows[-1] + 1 + t
    c0, c1 = cols[0] - t, cols[-1] + 1 + t
    if r0 < 0 or c0 < 0 or r1 > plan.solid.shape[0] or c1 > plan.solid.shape[1]:
        padded = np.pad(plan.solid, t, constant_values=True)
        r0, r1, c0, c1 = r0 + t, r1 + t, c0 + t, c1 + t
    else:
        padded = plan.solid
    occ = np.ascontiguousarray(padded[r0:r1, c0:c1])
    shift_r, shift_c = rows[0], cols[0]  # plan cell of the world's (0, 0)
    origin = np.array([-t * res, -t * res])

    radius = float(params["robot_radius"])
    cspace = configuration_space(occ, res, radius)
    labels, n = ndimage.label(cspace)
    if n == 0:
        raise Rejected("no room for the footprint")
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    main = labels == int(np.argmax(sizes))
    r_cells = radius / res
    swept_main = float(_sweep(main, occ, r_cells).sum())
    reach = swept_main / max(float(_sweep(cspace, occ, r_cells).sum()), 1.0)
    if reach < MIN_REACHABLE:
        raise Rejected(f"only {reach:.1%} reachable")
    lo, hi = params["area"]
    estimate = swept_main * res * res
    if not lo <= estimate <= hi:
        raise Rejected(f"free area {estimate:.1f} m² outside [{lo}, {hi}]")

    depth = (ndimage.distance_transform_edt(~occ) - 0.5) * res
    ok = main & (depth >= params["start_clearance"])
    rr, cc = np.nonzero(ok)
    k = int(params["starts"])
    if rr.size < k:
        raise Rejected("no room for the starts")
    picks = rng.choice(rr.size, size=k, replace=False)
    theta = rng.uniform(-math.pi, math.pi, size=k)
    starts = np.stack([origin[0] + (cc[picks] + 0.5) * res, origin[1] + (rr[picks] + 0.5) * res,
                       theta], axis=1)
    world = make_world(name, occ, res, origin, description=description, start_poses=starts,
                       robot_radius=radius)
    if not lo <= world.free_area <= hi:
        raise Rejected(f"free area {world.free_area:.1f} m² outside [{lo}, {hi}]")
    doors = tuple(
        DoorInfo(
            center=(float((d.rect.c0 + d.rect.c1) / 2 - shift_c) * res,
                    float((d.rect.r0 + d.rect.r1) / 2 - shift_r) * res),
            width=float((d.rect.h if d.axis == 1 else d.rect.w) * res),
            depth=float((d.rect.w if d.axis == 1 else d.rect.h) * res),
            axis=d.axis,
        )
        for d in plan.doors
    )
    return world, doors, reach

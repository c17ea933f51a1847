"""Turn a finished plan into a :class:`World` and check the guarantees on the way.

Guarantees checked for every generated world (a plan that misses one is discarded and the
generator draws the next attempt from the same seed):

* at least :data:`MIN_REACHABLE` of the footprint-sweepable free space is reachable from
  the starts (in practice all of it: nothing is sealed unless ``sealed_rooms`` asks; the
  sealed rooms are then left out of the share and of the world's free space);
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
from pulslam.sims.raycast import OCCUPIED
from pulslam.sims.world import DEFAULT_T_MAX_PER_M2, World
from pulslam.types import wrap_angle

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
        rooms: number of rooms (0 for families without rooms; corridors' end rooms count).
        reachable: share of the sweepable free space reachable from the starts, sealed rooms
            left out.
        attempts: plans drawn until one kept every guarantee (1 = the first).
        sealed_rooms: rooms left without a door (``sealed_rooms``; counted in ``rooms``).
    """

    world: World
    family: str
    seed: int
    doors: tuple[DoorInfo, ...]
    rooms: int
    reachable: float
    attempts: int
    sealed_rooms: int = 0


class Rejected(Exception):
    """A plan missed a guarantee; the generator tries its next attempt."""


def disc_kernel(radius: float, res: float) -> NDArray[np.bool_]:
    """Cell offsets within ``radius`` m of a cell centre (the footprint, as a stencil)."""
    k = math.ceil(radius / res)
    dy, dx = np.mgrid[-k:k + 1, -k:k + 1]
    return np.sqrt((dx * dx + dy * dy).astype(np.float64)) * res <= radius


def assemble(name: str, description: str, occ: NDArray[np.bool_], res: float,
             origin: NDArray[np.float64], starts: NDArray[np.float64], radius: float,
             distance: NDArray[np.float64], main: NDArray[np.bool_]) -> World:
    """The :class:`World` ``make_world`` would build, from fields already computed.

    ``distance`` is the Euclidean distance (cells) from each cell centre to the nearest
    blocked cell centre, ``main`` the configuration-space component holding the starts.
    One distance transform gives the clearance field and the configuration space, and the
    footprint sweep is a dilation by the disc stencil, so a world costs one distance
    transform instead of four. ``tests/sims/test_procgen.py`` checks the result equals
    ``make_world``'s field by field.
    """
    free = ndimage.binary_dilation(main, structure=disc_kernel(radius, res)) & ~occ
    free_area = float(free.sum()) * res * res
    clearance = np.maximum(distance - math.sqrt(2.0) - 1e-3, 0.0).astype(np.float32)
    clearance[occ] = OCCUPIED
    for array in (occ, free, starts, origin):
        array.setflags(write=False)
    world = World(
        name=name, description=description, occupancy=occ, resolution=float(res),
        origin=origin, free_mask=free, free_area=free_area, start_poses=starts,
        area_env=free_area, t_max=float(max(DEFAULT_T_MAX_PER_M2 * free_area, 1.0)),
        robot_radius=float(radius), source="",
    )
    world.__dict__["clearance"] = clearance
    return world


def _sweep(cspace: NDArray[np.bool_], occupancy: NDArray[np.bool_], radius_cells: float
           ) -> NDArray[np.bool_]:
    """Cells within the footprint radius of a c-space cell (what the disc can cover)."""
    if not cspace.any():
        return np.zeros_like(cspace)
    return (ndimage.distance_transform_edt(~cspace) <= radius_cells) & ~occupancy


def finish(plan: Plan, params: Params, name: str, description: str,
           rng: np.random.Generator) -> tuple[World, tuple[DoorInfo, ...], float]:
    """Crop the plan, pick starts, build the world and check it (or raise :class:`Rejected`).

    The raster is cropped to the free cells plus one wall thickness (at least two cells)
    on every side, and
    shifted so the lower-left corner of the free space's bounding box is the world origin
    ``(0, 0)`` (the raster's origin is ``(−wall, −wall)`` m, as for the built-in worlds).
    """
    res = params.res
    free = ~plan.solid
    rows = np.flatnonzero(free.any(axis=1))
    cols = np.flatnonzero(free.any(axis=0))
    if rows.size == 0:
        raise Rejected("nothing carved")
    t = max(plan.wall, 2)  # outer walls: never thinner than two cells
    r0, r1 = rows[0] - t, rows[-1] + 1 + t
    c0, c1 = cols[0] - t, cols[-1] + 1 + t
    sealed_plan = plan.sealed_mask()
    if r0 < 0 or c0 < 0 or r1 > plan.solid.shape[0] or c1 > plan.solid.shape[1]:
        padded = np.pad(plan.solid, t, constant_values=True)
        sealed_plan = np.pad(sealed_plan, t, constant_values=False)
        r0, r1, c0, c1 = r0 + t, r1 + t, c0 + t, c1 + t
    else:
        padded = plan.solid
    occ = np.ascontiguousarray(padded[r0:r1, c0:c1])
    sealed = sealed_plan[r0:r1, c0:c1]
    shift_r, shift_c = rows[0], cols[0]  # plan cell of the world's (0, 0)
    origin = np.array([-t * res, -t * res])

    radius = float(params["robot_radius"])
    lo, hi = params["area"]
    # one distance transform serves the configuration space, the start clearance and the
    # ray-casting clearance field; the raster border is all wall, so padding it (as
    # make_world does) would change nothing
    distance = ndimage.distance_transform_edt(~occ)
    depth = (distance - 0.5) * res
    cspace = (depth >= radius) & ~occ
    labels, n = ndimage.label(cspace)
    if n == 0:
        raise Rejected("no room for the footprint")
    # the starts' component: the largest outside the sealed rooms
    sizes = np.bincount(labels[~sealed], minlength=n + 1)
    sizes[0] = 0
    main = labels == int(np.argmax(sizes))
    # cheap bounds before the rest: free cells ≥ free area ≥ main c-space cells
    if float((~occ).sum()) * res * res < lo or float(main.sum()) * res * res > hi:
        raise Rejected(f"free area outside [{lo}, {hi}] m²")
    ok = main & (depth >= params["start_clearance"])
    rr, cc = np.nonzero(ok)
    k = int(params["starts"])
    if rr.size < k:
        raise Rejected("no room for the starts")
    picks = rng.choice(rr.size, size=k, replace=False)
    theta = wrap_angle(rng.uniform(-math.pi, math.pi, size=k))  # as make_world stores it
    starts = np.stack([origin[0] + (cc[picks] + 0.5) * res, origin[1] + (rr[picks] + 0.5) * res,
                       theta], axis=1)
    world = assemble(name, description, occ, res, origin, starts, radius, distance, main)
    if not lo <= world.free_area <= hi:
        raise Rejected(f"free area {world.free_area:.1f} m² outside [{lo}, {hi}]")
    reach = 1.0
    if n > 1:  # other pockets of configuration space: how much could the footprint sweep?
        # (sealed rooms are meant to be out of reach: measured on the rest)
        sweepable = float(_sweep(cspace & ~sealed, occ, radius / res).sum())
        reach = float(world.free_mask.sum()) / max(sweepable, 1.0)
    if reach < MIN_REACHABLE:
        raise Rejected(f"only {reach:.1%} reachable")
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

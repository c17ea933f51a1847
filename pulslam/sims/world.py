"""The :class:`World`: an occupancy raster with its ground-truth free region and start poses.

Grid convention: ``occupancy[row, col]``; cell ``(row, col)`` covers
``x ∈ [origin_x + col·res, origin_x + (col+1)·res)`` and ``y ∈ [origin_y + row·res, …)``;
the row index grows with ``y``.

The ground-truth free region (``free_mask``) is what the robot's footprint can sweep when it
drives from its start poses: the centres the disc can occupy without touching an obstacle,
restricted to the connected components holding a start pose, dilated by the footprint radius.
Specks of free space inside walls and laser fans seen through windows, which no robot can
enter, do not count. This region is also the denominator of map completeness.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from pulslam.errors import InvalidArgumentError, WorldError
from pulslam.sims.raycast import clearance_field, footprint_blocked
from pulslam.types import FloatArray, Pose, wrap_angle

DEFAULT_ROBOT_RADIUS = 0.105
"""Footprint radius (m) used for the free region when a world does not say otherwise."""

DEFAULT_T_MAX_PER_M2 = 3.0
"""Default ``T_max`` (s) per m² of free area when a world file gives none: a robot at
0.2 m/s sweeping a 3.5 m lidar needs roughly this long per m² including turns."""

MAX_RASTER_CELLS = 25_000_000
"""Largest raster (H·W cells) accepted from any file: 5,000 × 5,000, i.e. 250 m × 250 m at
0.05 m. Larger maps would need gigabytes for the distance fields."""


@dataclass(frozen=True, eq=False, repr=False)
class World:
    """A 2D world for the simulator.

    Attributes:
        name: short name (``env1``, a file stem, …).
        description: one line for ``pulslam worlds``.
        occupancy: ``(H, W) bool``, ``True`` where rays and the robot are blocked.
        resolution: metres per cell (> 0).
        origin: ``(2,) float64`` world ``(x, y)`` of the lower-left corner of cell ``(0, 0)``, m.
        free_mask: ``(H, W) bool`` ground-truth free region reachable by the footprint.
        free_area: ``free_mask.sum() · resolution²``, m².
        start_poses: ``(K, 3) float64`` start poses ``(x, y, theta)`` in the world frame.
        area_env: ``A_env`` of LSD's ε = β·A_env/T_max, m² (default: ``free_area``).
        t_max: ``T_max`` of LSD's ε, the typical exploration time, s.
        robot_radius: footprint radius (m) the free region was computed for.
        source: the file the world was loaded from (``""`` if built in code).
    """

    name: str
    description: str
    occupancy: NDArray[np.bool_]
    resolution: float
    origin: FloatArray
    free_mask: NDArray[np.bool_]
    free_area: float
    start_poses: FloatArray
    area_env: float
    t_max: float
    robot_radius: float = DEFAULT_ROBOT_RADIUS
    source: str = ""

    def __repr__(self) -> str:
        h, w = self.shape
        return (f"World(name={self.name!r}, {h}×{w} cells of {self.resolution:g} m, "
                f"origin=({self.origin[0]:g}, {self.origin[1]:g}), "
                f"free_area={self.free_area:.2f} m², starts={len(self.start_poses)}, "
                f"t_max={self.t_max:g} s)")

    @property
    def shape(self) -> tuple[int, int]:
        """Raster shape ``(H, W)`` in cells."""
        return (int(self.occupancy.shape[0]), int(self.occupancy.shape[1]))

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` of the raster in metres (matplotlib's order)."""
        h, w = self.shape
        ox, oy = float(self.origin[0]), float(self.origin[1])
        return (ox, ox + w * self.resolution, oy, oy + h * self.resolution)

    @property
    def size(self) -> tuple[float, float]:
        """``(width, height)`` of the raster in metres."""
        h, w = self.shape
        return (w * self.resolution, h * self.resolution)

    @cached_property
    def clearance(self) -> NDArray[np.float32]:
        """``(H, W) float32`` clearance in cells (see ``raycast.clearance_field``)."""
        return clearance_field(self.occupancy)

    def world_to_cell(self, xy: NDArray[np.float64]) -> NDArray[np.int64]:
        """``(..., 2) int64`` ``(row, col)`` of the cells holding world points ``xy (..., 2)`` m.

        Points outside the raster give indices outside ``[0, H) × [0, W)``.
        """
        p = np.asarray(xy, dtype=np.float64)
        col = np.floor((p[..., 0] - self.origin[0]) / self.resolution).astype(np.int64)
        row = np.floor((p[..., 1] - self.origin[1]) / self.resolution).astype(np.int64)
        return np.stack((row, col), axis=-1)

    def cell_to_world(self, rc: NDArray[np.int64]) -> FloatArray:
        """``(..., 2) float64`` world ``(x, y)`` of the centres of cells ``rc (..., 2)``."""
        q = np.asarray(rc, dtype=np.float64)
        x = self.origin[0] + (q[..., 1] + 0.5) * self.resolution
        y = self.origin[1] + (q[..., 0] + 0.5) * self.resolution
        return np.stack((x, y), axis=-1)

    def cell_centers(self) -> FloatArray:
        """``(H, W, 2) float64`` world ``(x, y)`` of every cell centre, metres."""
        h, w = self.shape
        xs = self.origin[0] + (np.arange(w) + 0.5) * self.resolution
        ys = self.origin[1] + (np.arange(h) + 0.5) * self.resolution
        gx, gy = np.meshgrid(xs, ys)
        return np.stack((gx, gy), axis=-1)

    def is_free_pose(self, x: float, y: float, radius: float | None = None) -> bool:
        """Whether a disc of ``radius`` m (default: the robot's) at ``(x, y)`` touches no
        occupied cell and stays on the raster."""
        r = self.robot_radius if radius is None else float(radius)
        if not (math.isfinite(x) and math.isfinite(y)):
            return False
        return not footprint_blocked(
            self.clearance, float(self.origin[0]), float(self.origin[1]),
            self.resolution, float(x), float(y), r,
        )


def _centre_clearance(occupancy: NDArray[np.bool_], resolution: float) -> FloatArray:
    """``(H, W)`` distance (m) from each cell centre to the nearest occupied cell *boundary*
    (centre-to-centre distance minus half a cell; exact along the axes)."""
    if not occupancy.any():
        return np.full(occupancy.shape, np.inf)
    return (ndimage.distance_transform_edt(~occupancy) - 0.5) * resolution


def _pad_blocked(occupancy: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """The raster with a one-cell occupied border, so the footprint never leaves it."""
    return np.pad(occupancy, 1, constant_values=True)


def configuration_space(occupancy: NDArray[np.bool_], resolution: float,
                        radius: float) -> NDArray[np.bool_]:
    """``(H, W) bool``: cells whose centre the footprint disc can occupy without contact."""
    d = _centre_clearance(_pad_blocked(occupancy), resolution)[1:-1, 1:-1]
    return (d >= radius) & ~occupancy


def default_start(occupancy: NDArray[np.bool_], resolution: float, origin: FloatArray,
                  radius: float = DEFAULT_ROBOT_RADIUS) -> FloatArray:
    """The documented default start ``(x, y, 0)``: the free cell deepest inside the largest
    region the footprint can roam (the largest connected component of the configuration
    space). Cells within half a cell of the greatest depth tie; of those, the one nearest the
    region's centroid wins (so a corridor-like room starts in its middle)."""
    cspace = configuration_space(occupancy, resolution, radius)
    labels, n = ndimage.label(cspace)
    if n == 0:
        raise WorldError("the world has no place where the robot's footprint "
                         f"(radius {radius} m) fits; nothing to explore")
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    region = labels == int(np.argmax(sizes))
    depth = np.where(region, _centre_clearance(_pad_blocked(occupancy), resolution)[1:-1, 1:-1],
                     -np.inf)
    rows, cols = np.nonzero(depth >= depth.max() - 0.5 * resolution)
    rr, cc = np.nonzero(region)
    k = int(np.argmin((rows - rr.mean()) ** 2 + (cols - cc.mean()) ** 2))
    x = origin[0] + (cols[k] + 0.5) * resolution
    y = origin[1] + (rows[k] + 0.5) * resolution
    return np.array([x, y, 0.0], dtype=np.float64)


def reachable_free_mask(occupancy: NDArray[np.bool_], resolution: float, origin: FloatArray,
                        starts: FloatArray, radius: float) -> NDArray[np.bool_]:
    """``(H, W) bool`` region swept by the footprint from any of ``starts (K, 3)``."""
    cspace = configuration_space(occupancy, resolution, radius)
    labels, _ = ndimage.label(cspace)
    h, w = occupancy.shape
    keep = np.zeros(labels.max() + 1, dtype=bool)
    for x, y, _theta in starts:
        col = math.floor((x - origin[0]) / resolution)
        row = math.floor((y - origin[1]) / resolution)
        if 0 <= row < h and 0 <= col < w and labels[row, col] > 0:
            keep[labels[row, col]] = True
        else:
            # the start cell centre itself may sit just too close; take the nearest c-space cell
            near = _nearest_label(labels, row, col)
            if near > 0:
                keep[near] = True
    keep[0] = False
    reach = keep[labels]
    if not reach.any():
        return np.zeros_like(occupancy)
    # sweep: every cell whose centre lies within `radius` of a reachable centre
    dist = ndimage.distance_transform_edt(~reach) * resolution
    return (dist <= radius) & ~occupancy


def _nearest_label(labels: NDArray[np.int32], row: int, col: int, reach: int = 3) -> int:
    h, w = labels.shape
    r0, r1 = max(row - reach, 0), min(row + reach + 1, h)
    c0, c1 = max(col - reach, 0), min(col + reach + 1, w)
    window = labels[r0:r1, c0:c1]
    if window.size == 0 or not window.any():
        return 0
    rr, cc = np.nonzero(window)
    k = int(np.argmin((rr + r0 - row) ** 2 + (cc + c0 - col) ** 2))
    return int(window[rr[k], cc[k]])


def make_world(
    name: str,
    occupancy: NDArray[np.bool_],
    resolution: float,
    origin: FloatArray | tuple[float, float],
    *,
    description: str = "",
    start_poses: FloatArray | list[list[float]] | None = None,
    t_max: float | None = None,
    area_env: float | None = None,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
    source: str = "",
    free_cells: NDArray[np.bool_] | None = None,
) -> World:
    """Build a :class:`World`, computing its free region, free area and default start.

    Args:
        occupancy: ``(H, W) bool`` blocked cells (row index grows with y).
        resolution: metres per cell.
        origin: world ``(x, y)`` of the lower-left corner of cell ``(0, 0)``, m.
        start_poses: ``(K, 3)`` poses; ``None`` → :func:`default_start`.
        t_max: ``T_max`` (s); ``None`` → :data:`DEFAULT_T_MAX_PER_M2` · free area.
        area_env: ``A_env`` (m²); ``None`` → the free area.
        robot_radius: footprint radius (m) for the free region and start checks.
        free_cells: ``(H, W) bool`` cells known to be free (a map's free pixels); when given,
            cells that are neither blocked nor known free (unknown) never count as free area.

    Raises:
        WorldError: bad resolution, shape, origin, or a start pose inside an obstacle.
    """
    where = source or name
    occ = np.ascontiguousarray(occupancy, dtype=bool)
    if occ.ndim != 2 or occ.shape[0] < 2 or occ.shape[1] < 2:
        raise WorldError(f"{where}: occupancy must be a 2D raster of at least 2×2 cells, "
                         f"got shape {occ.shape}")
    if occ.size > MAX_RASTER_CELLS:
        raise WorldError(f"{where}: raster of {occ.shape[0]}×{occ.shape[1]} cells exceeds the "
                         f"limit of {MAX_RASTER_CELLS} cells")
    if not (math.isfinite(resolution) and resolution > 0):
        raise WorldError(f"{where}: resolution {resolution!r} must be a positive number of "
                         "metres per cell")
    org = np.asarray(origin, dtype=np.float64).reshape(-1)
    if org.shape != (2,) or not np.all(np.isfinite(org)):
        raise WorldError(f"{where}: origin {origin!r} must be two finite numbers (x, y) in m")
    if start_poses is None or len(start_poses) == 0:
        starts = default_start(occ, resolution, org, robot_radius)[None, :]
    else:
        starts = np.asarray(start_poses, dtype=np.float64)
        if starts.ndim != 2 or starts.shape[1] != 3 or not np.all(np.isfinite(starts)):
            raise WorldError(f"{where}: start poses must be a list of finite [x, y, theta], "
                             f"got {np.asarray(start_poses).tolist()!r}")
        starts = starts.copy()
        starts[:, 2] = wrap_angle(starts[:, 2])
    world = World(
        name=name, description=description, occupancy=occ, resolution=float(resolution),
        origin=org, free_mask=np.zeros_like(occ), free_area=0.0, start_poses=starts,
        area_env=0.0, t_max=1.0, robot_radius=float(robot_radius), source=source,
    )
    for x, y, theta in starts:
        if not world.is_free_pose(x, y):
            raise WorldError(
                f"{where}: start pose ({x:g}, {y:g}, {theta:g}) puts the robot "
                f"(radius {robot_radius} m) inside an obstacle or off the map; choose a pose "
                "in free space"
            )
    free = reachable_free_mask(occ, resolution, org, starts, robot_radius)
    if free_cells is not None:
        known = np.asarray(free_cells, dtype=bool)
        if known.shape != occ.shape:
            raise WorldError(f"{where}: free_cells shape {known.shape} differs from the "
                             f"occupancy shape {occ.shape}")
        free &= known
    free_area = float(free.sum()) * resolution * resolution
    if t_max is None:
        t_max = max(DEFAULT_T_MAX_PER_M2 * free_area, 1.0)
    if not (math.isfinite(t_max) and t_max > 0):
        raise WorldError(f"{where}: t_max {t_max!r} must be a positive number of seconds")
    if area_env is None:
        area_env = free_area
    if not (math.isfinite(area_env) and area_env > 0):
        raise WorldError(f"{where}: area_env {area_env!r} must be a positive area in m²")
    occ.setflags(write=False)
    free.setflags(write=False)
    starts.setflags(write=False)
    org.setflags(write=False)
    # the clearance field is reused by the probe World above; carry it over
    result = World(
        name=name, description=description, occupancy=occ, resolution=float(resolution),
        origin=org, free_mask=free, free_area=free_area, start_poses=starts,
        area_env=float(area_env), t_max=float(t_max), robot_radius=float(robot_radius),
        source=source,
    )
    result.__dict__["clearance"] = world.clearance
    return result


def random_free_pose(world: World, clearance: float, rng: np.random.Generator) -> Pose:
    """A uniformly random start pose ``(x, y, θ)`` inside the world's free region.

    The position is the centre of a uniformly drawn cell of ``world.free_mask`` that keeps at
    least ``clearance`` metres from every obstacle; the heading is uniform in ``[−π, π)``.

    Raises:
        InvalidArgumentError: if ``clearance`` is not positive or no free cell keeps it.
    """
    if not (math.isfinite(clearance) and clearance > 0):
        raise InvalidArgumentError(f"clearance must be a number of metres > 0, got {clearance!r}")
    ok = world.free_mask & (world.clearance * world.resolution >= clearance)
    rows, cols = np.nonzero(ok)
    if rows.size == 0:
        raise InvalidArgumentError(
            f"world {world.name!r} has no free cell {clearance:g} m from every obstacle; "
            "lower env.random_start_clearance"
        )
    k = int(rng.integers(rows.size))
    x, y = world.cell_to_world(np.array([rows[k], cols[k]]))
    theta = float(rng.uniform(-math.pi, math.pi))
    return np.array([float(x), float(y), theta])


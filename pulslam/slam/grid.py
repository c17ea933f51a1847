"""Log-odds occupancy grid built from planar scans at estimated poses.

Raster convention (shared by the whole library): the array is indexed ``[row, col]``; cell
``(row, col)`` covers ``x ∈ [origin_x + col·res, origin_x + (col+1)·res)`` and
``y ∈ [origin_y + row·res, origin_y + (row+1)·res)``, so the row index grows with ``y`` (as in
a ROS ``OccupancyGrid``'s data). ``origin`` is the world position of the lower-left corner of
cell ``(0, 0)``. Image files put the highest ``y`` on the top row, so writers flip.

Each scan is integrated by a numba kernel in two passes so that every cell gets at most one
update per scan, and hits win over misses within a scan (as Cartographer's range inserter
does):

1. every return inside ``[range_min, max_range]`` adds ``l_occ`` to the cell it ends in;
2. every beam that is not NaN and not below ``range_min`` adds ``l_free`` to the cells it
   crosses (exact grid traversal, Amanatides & Woo 1987) before its end cell — a return
   beyond ``max_range`` or ``inf`` (no return) clears free space up to ``max_range`` only,
   including the cell that range ends in — skipping cells already updated by this scan.

Known area is the area of the cells updated at least once since the last :meth:`clear`; the
kernel counts newly observed cells, so :meth:`OccupancyGrid.integrate` costs O(cells the
beams cross), not O(grid).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numba
import numpy as np
import yaml
from numpy.typing import ArrayLike, NDArray

from pulslam.atomic import write_bytes, write_text
from pulslam.errors import InvalidArgumentError
from pulslam.types import FloatArray, Pose, Scan

if TYPE_CHECKING:
    from pulslam.slam.config import GridConfig

UNKNOWN: int = -1
"""Value of a never-observed cell in :meth:`OccupancyGrid.state` (ROS convention)."""
FREE: int = 0
"""Value of a free cell in :meth:`OccupancyGrid.state`."""
OCCUPIED: int = 100
"""Value of an occupied cell in :meth:`OccupancyGrid.state`."""

# ROS map_server "trinary" pixel values and thresholds written to the map YAML.
_PGM_FREE, _PGM_OCCUPIED, _PGM_UNKNOWN = 254, 0, 205
_ROS_OCCUPIED_THRESH, _ROS_FREE_THRESH = 0.65, 0.196


@numba.njit(cache=True)
def _scan_extent(
    px: float,
    py: float,
    ptheta: float,
    ranges: NDArray[np.float64],
    angles: NDArray[np.float64],
    range_min: float,
    max_range: float,
) -> tuple[float, float, float, float]:
    """World box ``(xmin, xmax, ymin, ymax)`` holding the sensor and every beam end point."""
    xmin = xmax = px
    ymin = ymax = py
    for i in range(ranges.size):
        r = ranges[i]
        if not (r >= range_min):  # NaN and too-short readings are skipped
            continue
        if r > max_range:
            r = max_range
        a = ptheta + angles[i]
        x = px + r * math.cos(a)
        y = py + r * math.sin(a)
        xmin = min(xmin, x)
        xmax = max(xmax, x)
        ymin = min(ymin, y)
        ymax = max(ymax, y)
    return xmin, xmax, ymin, ymax


@numba.njit(cache=True)
def _touch(
    log_odds: NDArray[np.float32],
    stamp: NDArray[np.int32],
    row: int,
    col: int,
    scan_id: int,
    delta: float,
    l_min: float,
    l_max: float,
) -> int:
    """Apply ``delta`` to cell (row, col) once per scan; return 1 if it was never observed."""
    if row < 0 or col < 0 or row >= log_odds.shape[0] or col >= log_odds.shape[1]:
        return 0
    previous = stamp[row, col]
    if previous == scan_id:
        return 0
    stamp[row, col] = scan_id
    value = log_odds[row, col] + delta
    log_odds[row, col] = min(max(value, l_min), l_max)
    return 1 if previous == 0 else 0


@numba.njit(cache=True)
def _dda_axis(start: float, cell: int, delta: float) -> tuple[int, float, float]:
    """Amanatides–Woo set-up on one axis (cell units): ``(step, t_delta, t_max)``.

    ``start`` is the ray's start coordinate, ``cell`` its cell, ``delta`` the ray's extent on
    this axis; ``t`` is the ray parameter in [0, 1].
    """
    if delta > 0.0:
        return 1, 1.0 / delta, (cell + 1.0 - start) / delta
    if delta < 0.0:
        return -1, -1.0 / delta, (start - cell) / -delta
    return 0, math.inf, math.inf


@numba.njit(cache=True)
def _integrate_scan(
    log_odds: NDArray[np.float32],
    stamp: NDArray[np.int32],
    scan_id: int,
    origin_x: float,
    origin_y: float,
    resolution: float,
    px: float,
    py: float,
    ptheta: float,
    ranges: NDArray[np.float64],
    angles: NDArray[np.float64],
    range_min: float,
    max_range: float,
    l_free: float,
    l_occ: float,
    l_min: float,
    l_max: float,
    refuse_outside: bool,
) -> int:
    """Integrate one scan taken at world pose (px, py, ptheta); return newly observed cells.

    ``stamp[row, col]`` holds the id of the last scan that updated the cell (0 = never);
    ``scan_id`` must be ≥ 1 and differ from every earlier scan's id. With ``refuse_outside``
    a scan reaching beyond the grid changes nothing and returns −1 (the caller grows the grid
    and calls again); otherwise the parts of beams outside the grid are dropped.
    """
    inv = 1.0 / resolution
    sx = (px - origin_x) * inv  # sensor in grid units (cell edges at integers)
    sy = (py - origin_y) * inv
    rows, cols = log_odds.shape
    n = ranges.size
    # Pass 0: beam vectors in grid units (one cos/sin per beam), usable beams, bounds.
    dxs = np.empty(n)
    dys = np.empty(n)
    kind = np.zeros(n, dtype=np.int8)  # 0 unusable, 1 return, 2 free space only
    inside = 0.0 <= sx < cols and 0.0 <= sy < rows
    for i in range(n):
        r = ranges[i]
        if not (r >= range_min):  # NaN and too-short readings are skipped
            continue
        if r <= max_range:
            kind[i] = 1
        else:
            kind[i] = 2
            r = max_range
        a = ptheta + angles[i]
        dxs[i] = r * math.cos(a) * inv
        dys[i] = r * math.sin(a) * inv
        ex = sx + dxs[i]
        ey = sy + dys[i]
        if not (0.0 <= ex < cols and 0.0 <= ey < rows):
            inside = False
    if refuse_outside and not inside:
        return -1
    new_cells = 0
    # Pass 1: hits first, so a miss of a neighbouring beam cannot erase a wall cell.
    for i in range(n):
        if kind[i] != 1:
            continue
        col = math.floor(sx + dxs[i])
        row = math.floor(sy + dys[i])
        new_cells += _touch(log_odds, stamp, row, col, scan_id, l_occ, l_min, l_max)
    # Pass 2: free space along every usable beam.
    for i in range(n):
        if kind[i] == 0:
            continue
        hit = kind[i] == 1
        dx = dxs[i]
        dy = dys[i]
        col = math.floor(sx)
        row = math.floor(sy)
        end_col = math.floor(sx + dx)
        end_row = math.floor(sy + dy)
        step_c, t_delta_x, t_max_x = _dda_axis(sx, col, dx)
        step_r, t_delta_y, t_max_y = _dda_axis(sy, row, dy)
        # Exactly |Δcol| + |Δrow| steps lead from the sensor cell to the end cell.
        n_steps = abs(end_col - col) + abs(end_row - row)
        for _ in range(n_steps):
            new_cells += _touch(log_odds, stamp, row, col, scan_id, l_free, l_min, l_max)
            if t_max_x < t_max_y:
                col += step_c
                t_max_x += t_delta_x
            else:
                row += step_r
                t_max_y += t_delta_y
        if not hit:
            new_cells += _touch(log_odds, stamp, row, col, scan_id, l_free, l_min, l_max)
    return new_cells


class OccupancyGrid:
    """A log-odds occupancy grid in the world frame that grows as scans reach beyond it.

    Args:
        resolution: cell side, metres.
        origin: ``(2,)`` world ``(x, y)`` of the lower-left corner of cell (0, 0), metres.
        shape: ``(rows, cols)`` of the initial grid (rows along ``y``, columns along ``x``).
        l_free: log-odds added to a cell a beam passes through (< 0).
        l_occ: log-odds added to the cell a return ends in (> 0).
        l_min: lower clamp of a cell's log-odds (keeps cells able to change their mind).
        l_max: upper clamp of a cell's log-odds.
        grow: enlarge the grid (shifting ``origin`` by whole cells, nothing lost) when a scan
            reaches beyond it; when ``False`` the parts of beams outside are dropped.
        grow_margin: extra border beyond a scan's extent added when growing, metres; a side
            that grows also gains a quarter of the current size so regrowth stays rare.
        max_range: returns beyond this and no-returns clear free space up to it only, metres;
            ``None`` uses each scan's ``range_max``.
        max_cells: growth that would exceed this many cells is refused (a diverging pose
            estimate must not exhaust memory); the parts of that scan outside are dropped and
            :attr:`refused_growths` counts it.

    Attributes:
        log_odds: ``(H, W) float32`` log-odds ``log(p / (1 − p))`` of each cell (0 for cells
            never observed; :meth:`observed_mask` tells them from observed ones).
        resolution: metres per cell.
        origin: ``(2,) float64`` world coordinates of cell (0, 0)'s lower-left corner.
    """

    def __init__(
        self,
        resolution: float = 0.05,
        origin: ArrayLike = (-10.0, -10.0),
        shape: tuple[int, int] = (400, 400),
        *,
        l_free: float = -0.4,
        l_occ: float = 0.85,
        l_min: float = -2.0,
        l_max: float = 3.5,
        grow: bool = True,
        grow_margin: float = 2.0,
        max_range: float | None = None,
        max_cells: int = 25_000_000,
    ) -> None:
        if not (resolution > 0 and math.isfinite(resolution)):
            raise InvalidArgumentError(
                f"grid resolution must be a positive number of m, got {resolution!r}"
            )
        origin_arr = np.asarray(origin, dtype=np.float64).reshape(-1)
        if origin_arr.shape != (2,) or not np.all(np.isfinite(origin_arr)):
            raise InvalidArgumentError(f"grid origin must be finite (x, y) in m, got {origin!r}")
        rows, cols = (int(v) for v in shape)
        if rows < 1 or cols < 1:
            raise InvalidArgumentError(f"grid shape must be (rows ≥ 1, cols ≥ 1), got {shape!r}")
        if not (l_free < 0 < l_occ and l_min <= l_free and l_occ <= l_max):
            raise InvalidArgumentError(
                "log-odds need l_min ≤ l_free < 0 < l_occ ≤ l_max, got "
                f"l_min={l_min}, l_free={l_free}, l_occ={l_occ}, l_max={l_max}"
            )
        if max_range is not None and not max_range > 0:
            raise InvalidArgumentError(f"max_range must be > 0 m or None, got {max_range!r}")
        self.resolution = float(resolution)
        self.origin: FloatArray = origin_arr.copy()
        self.l_free, self.l_occ, self.l_min, self.l_max = (
            float(l_free),
            float(l_occ),
            float(l_min),
            float(l_max),
        )
        self.grow = bool(grow)
        self.grow_margin = float(grow_margin)
        self.max_range = None if max_range is None else float(max_range)
        self.max_cells = int(max_cells)
        self.refused_growths = 0
        self.log_odds: NDArray[np.float32] = np.zeros((rows, cols), dtype=np.float32)
        # Id of the last scan that updated each cell (0 = never observed).
        self._stamp: NDArray[np.int32] = np.zeros((rows, cols), dtype=np.int32)
        self._scan_id = 0
        self._known_cells = 0

    @classmethod
    def from_config(cls, config: GridConfig, centre: ArrayLike = (0.0, 0.0)) -> OccupancyGrid:
        """A grid of ``config.initial_size`` m square centred on world ``centre`` ``(x, y)``.

        The origin is snapped to a multiple of the resolution so that cells line up with world
        rasters whose origin is (a multiple of the resolution away from) the world origin.
        """
        res = config.resolution
        side = max(1, math.ceil(config.initial_size / res))
        c = np.asarray(centre, dtype=np.float64).reshape(-1)[:2]
        origin = np.floor((c - 0.5 * side * res) / res + 0.5) * res
        return cls(
            res,
            origin,
            (side, side),
            l_free=config.l_free,
            l_occ=config.l_occ,
            l_min=config.l_min,
            l_max=config.l_max,
            grow=config.grow,
            grow_margin=config.grow_margin,
            max_range=config.max_range,
            max_cells=config.max_cells,
        )

    # ----------------------------------------------------------------------------- geometry
    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)`` of the grid."""
        return (int(self.log_odds.shape[0]), int(self.log_odds.shape[1]))

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """World ``(xmin, xmax, ymin, ymax)`` covered by the grid, metres."""
        rows, cols = self.shape
        x0, y0 = float(self.origin[0]), float(self.origin[1])
        return (x0, x0 + cols * self.resolution, y0, y0 + rows * self.resolution)

    def world_to_cell(self, xy: ArrayLike) -> NDArray[np.int64]:
        """``(..., 2)`` world ``(x, y)`` [m] → ``(..., 2) int64`` ``(row, col)``, maybe outside."""
        p = np.asarray(xy, dtype=np.float64)
        col = np.floor((p[..., 0] - self.origin[0]) / self.resolution)
        row = np.floor((p[..., 1] - self.origin[1]) / self.resolution)
        return np.stack((row, col), axis=-1).astype(np.int64)

    def cell_to_world(self, rc: ArrayLike) -> FloatArray:
        """``(..., 2)`` ``(row, col)`` → ``(..., 2) float64`` world ``(x, y)`` of cell centres."""
        c = np.asarray(rc, dtype=np.float64)
        x = self.origin[0] + (c[..., 1] + 0.5) * self.resolution
        y = self.origin[1] + (c[..., 0] + 0.5) * self.resolution
        return np.stack((x, y), axis=-1)

    def contains(self, xy: ArrayLike) -> NDArray[np.bool_]:
        """``(...)`` whether world points ``(..., 2)`` lie inside the grid."""
        rc = self.world_to_cell(xy)
        rows, cols = self.shape
        return (rc[..., 0] >= 0) & (rc[..., 0] < rows) & (rc[..., 1] >= 0) & (rc[..., 1] < cols)

    # --------------------------------------------------------------------------- integration
    def integrate(self, scan: Scan, pose: Pose) -> float:
        """Integrate ``scan`` taken by a sensor at world ``pose`` ``(x, y, θ)``.

        Returns:
            Newly known area this scan added, m² (cells never observed before × res²).
        """
        ranges = np.ascontiguousarray(scan.ranges, dtype=np.float64)
        angles = np.ascontiguousarray(scan.angles, dtype=np.float64)
        if ranges.shape != angles.shape or ranges.ndim != 1:
            raise InvalidArgumentError(
                f"scan ranges {ranges.shape} and angles {angles.shape} must be equal (N,) arrays"
            )
        px, py, ptheta = (float(v) for v in pose[:3])
        if not (math.isfinite(px) and math.isfinite(py) and math.isfinite(ptheta)):
            raise InvalidArgumentError(f"cannot integrate a scan at a non-finite pose {pose!r}")
        max_range = float(scan.range_max) if self.max_range is None else self.max_range
        max_range = min(max_range, float(scan.range_max))
        range_min = float(scan.range_min)
        self._scan_id += 1
        args = (
            ranges,
            angles,
            range_min,
            max_range,
            self.l_free,
            self.l_occ,
            self.l_min,
            self.l_max,
        )
        new_cells = _integrate_scan(
            self.log_odds,
            self._stamp,
            self._scan_id,
            float(self.origin[0]),
            float(self.origin[1]),
            self.resolution,
            px,
            py,
            ptheta,
            *args,
            self.grow,
        )
        if new_cells < 0:  # the scan reaches beyond the grid: grow it, then integrate
            box = _scan_extent(px, py, ptheta, ranges, angles, range_min, max_range)
            if not self._grow_to(*box):
                self.refused_growths += 1
            new_cells = _integrate_scan(
                self.log_odds,
                self._stamp,
                self._scan_id,
                float(self.origin[0]),
                float(self.origin[1]),
                self.resolution,
                px,
                py,
                ptheta,
                *args,
                False,
            )
        self._known_cells += new_cells
        return new_cells * self.resolution**2

    def integrate_many(self, scans: list[Scan], poses: ArrayLike) -> float:
        """Integrate ``scans[k]`` at ``poses[k]`` (``(K, 3)``) in order; return the new area, m².

        With :meth:`clear` this re-builds the map from keyframes after a loop closure.
        """
        p = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
        if len(scans) != p.shape[0]:
            raise InvalidArgumentError(f"{len(scans)} scans but {p.shape[0]} poses")
        return float(sum(self.integrate(s, pose) for s, pose in zip(scans, p, strict=True)))

    def rebuild_region(
        self, scans: list[Scan], poses: ArrayLike, box: tuple[float, float, float, float]
    ) -> None:
        """Re-compute the cells inside ``box`` as if only ``scans`` had ever been integrated.

        ``box`` is ``(xmin, xmax, ymin, ymax)`` in world metres, clipped to the grid. The cells
        of the box are cleared and ``scans[k]`` integrated at ``poses[k]`` in order into them
        alone (beam parts outside the box are dropped), so inside the box the result equals a
        :meth:`clear` + :meth:`integrate_many` of the same scans (up to floating-point rounding
        at cell edges); cells outside keep their values. Pass every scan whose beams can reach
        the box. Counts as one scan in :attr:`scans_integrated`.
        """
        p = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
        if len(scans) != p.shape[0]:
            raise InvalidArgumentError(f"{len(scans)} scans but {p.shape[0]} poses")
        xmin, xmax, ymin, ymax = (float(v) for v in box)
        if not (xmin <= xmax and ymin <= ymax) or not all(
            math.isfinite(v) for v in (xmin, xmax, ymin, ymax)
        ):
            raise InvalidArgumentError(f"region box must be finite (xmin ≤ xmax, ymin ≤ ymax), "
                                       f"got {box!r}")
        rows, cols = self.shape
        res = self.resolution
        c0 = max(0, math.floor((xmin - self.origin[0]) / res))
        c1 = min(cols, math.ceil((xmax - self.origin[0]) / res))
        r0 = max(0, math.floor((ymin - self.origin[1]) / res))
        r1 = min(rows, math.ceil((ymax - self.origin[1]) / res))
        if c0 >= c1 or r0 >= r1:
            return
        part = OccupancyGrid(
            res, self.origin + np.array([c0, r0], dtype=np.float64) * res, (r1 - r0, c1 - c0),
            l_free=self.l_free, l_occ=self.l_occ, l_min=self.l_min, l_max=self.l_max,
            grow=False, max_range=self.max_range,
        )
        part.integrate_many(scans, p)
        window = (slice(r0, r1), slice(c0, c1))
        was_known = int(np.count_nonzero(self._stamp[window]))
        self._scan_id += 1  # a stamp no later scan can carry
        self.log_odds[window] = part.log_odds
        self._stamp[window] = np.where(part._stamp != 0, self._scan_id, 0)
        self._known_cells += part.known_cells - was_known

    def _grow_to(self, xmin: float, xmax: float, ymin: float, ymax: float) -> bool:
        # Each side that must grow gets the missing part, the margin, and at least a quarter of
        # the current size more, so a robot driving away regrows O(log distance) times.
        res = self.resolution
        rows, cols = self.shape
        gx0, gx1, gy0, gy1 = self.extent
        margin = self.grow_margin

        def extra(missing: float, size_cells: int) -> int:
            if missing <= 0.0:
                return 0
            return math.ceil((missing + margin) / res) + size_cells // 4

        left = extra(gx0 - xmin, cols)
        right = extra(xmax - gx1 + res, cols)
        down = extra(gy0 - ymin, rows)
        up = extra(ymax - gy1 + res, rows)
        if (rows + down + up) * (cols + left + right) > self.max_cells:
            return False
        new_log = np.zeros((rows + down + up, cols + left + right), dtype=np.float32)
        new_stamp = np.zeros(new_log.shape, dtype=np.int32)
        new_log[down : down + rows, left : left + cols] = self.log_odds
        new_stamp[down : down + rows, left : left + cols] = self._stamp
        self.log_odds, self._stamp = new_log, new_stamp
        self.origin = self.origin - np.array([left, down], dtype=np.float64) * res
        return True

    def clear(self) -> None:
        """Forget every observation (keeps size and origin); known area becomes 0."""
        self.log_odds.fill(0.0)
        self._stamp.fill(0)
        self._scan_id = 0
        self._known_cells = 0

    def copy(self) -> OccupancyGrid:
        """An independent deep copy."""
        other = OccupancyGrid.__new__(OccupancyGrid)
        other.__dict__.update(self.__dict__)
        other.origin = self.origin.copy()
        other.log_odds = self.log_odds.copy()
        other._stamp = self._stamp.copy()
        return other

    # ------------------------------------------------------------------------------ queries
    @property
    def known_cells(self) -> int:
        """Number of cells observed at least once since the last :meth:`clear`."""
        return self._known_cells

    @property
    def known_area(self) -> float:
        """Area of the cells observed at least once since the last :meth:`clear`, m²."""
        return self._known_cells * self.resolution**2

    @property
    def scans_integrated(self) -> int:
        """Scans integrated since the last :meth:`clear`."""
        return self._scan_id

    def observed_mask(self) -> NDArray[np.bool_]:
        """``(H, W) bool``: cells observed at least once (free or occupied)."""
        return self._stamp != 0

    def occupied_mask(self) -> NDArray[np.bool_]:
        """``(H, W) bool``: observed cells with occupancy probability > 0.5 (log-odds > 0)."""
        return (self._stamp != 0) & (self.log_odds > 0.0)

    def free_mask(self) -> NDArray[np.bool_]:
        """``(H, W) bool``: observed cells with occupancy probability ≤ 0.5 (log-odds ≤ 0)."""
        return (self._stamp != 0) & (self.log_odds <= 0.0)

    def state(self) -> NDArray[np.int8]:
        """``(H, W) int8``: −1 unknown, 0 free, 100 occupied (ROS ``OccupancyGrid`` values)."""
        out = np.full(self.shape, UNKNOWN, dtype=np.int8)
        out[self.free_mask()] = FREE
        out[self.occupied_mask()] = OCCUPIED
        return out

    def probabilities(self) -> FloatArray:
        """``(H, W) float64`` occupancy probability of each cell (0.5 = unknown)."""
        return 1.0 / (1.0 + np.exp(-self.log_odds.astype(np.float64)))

    # ------------------------------------------------------------------------------- export
    def save_ros_map(self, stem: str | Path) -> tuple[Path, Path]:
        """Write ``stem.pgm`` + ``stem.yaml``, a ROS ``map_server`` map (trinary mode).

        Pixels: 0 occupied, 254 free, 205 unknown; the image's top row is the grid's highest
        ``y`` row. The YAML's ``origin`` is the world pose of the lower-left pixel, ``image``
        the PGM's file name relative to the YAML. Both files are written atomically.

        Returns:
            ``(pgm_path, yaml_path)``.
        """
        stem = Path(stem)
        pgm_path = stem.with_name(stem.name + ".pgm")
        yaml_path = stem.with_name(stem.name + ".yaml")
        state = self.state()
        pixels = np.full(state.shape, _PGM_UNKNOWN, dtype=np.uint8)
        pixels[state == FREE] = _PGM_FREE
        pixels[state == OCCUPIED] = _PGM_OCCUPIED
        pixels = np.ascontiguousarray(np.flipud(pixels))
        rows, cols = state.shape
        header = f"P5\n# pulslam occupancy grid, {self.resolution} m/cell\n{cols} {rows}\n255\n"
        write_bytes(pgm_path, header.encode("ascii") + pixels.tobytes())
        meta: dict[str, Any] = {
            "image": pgm_path.name,
            "mode": "trinary",
            "resolution": self.resolution,
            "origin": [float(self.origin[0]), float(self.origin[1]), 0.0],
            "negate": 0,
            "occupied_thresh": _ROS_OCCUPIED_THRESH,
            "free_thresh": _ROS_FREE_THRESH,
        }
        write_text(yaml_path, yaml.safe_dump(meta, sort_keys=False))
        return pgm_path, yaml_path

    def __repr__(self) -> str:
        rows, cols = self.shape
        return (
            f"OccupancyGrid({rows}×{cols} @ {self.resolution} m, origin=({self.origin[0]:.3f}, "
            f"{self.origin[1]:.3f}), known={self.known_area:.2f} m²)"
        )

"""Scripted, deterministic drives for SLAM tests and benchmarks.

:class:`ReactiveDriver` turns the latest scan into ``(v, ω)``: drive at ``speed`` steering
toward the more open side; when the front sector is blocked, turn in place (keeping the turn
direction until the front is clear). It reads only the scan (no randomness), so a drive is
reproducible from the simulator's seed.

:func:`city_world`, :func:`city_route` and :class:`RouteDriver` make the long drive of the
SLAM scaling benchmark: a generated street grid large enough for 10,000 keyframes, and a
waypoint follower on the true pose that drives every street of it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pulslam.types import FloatArray, Scan, wrap_angle


class ReactiveDriver:
    """Wall-avoiding wanderer.

    Args:
        speed: forward speed in the open, m/s.
        turn_rate: in-place turn rate when blocked, rad/s.
        clearance: nearest return in the front sector (±35°) that counts as blocked, m.
        steer_gain: rad/s of steering per metre of left-minus-right mean clearance.
    """

    def __init__(self, speed: float = 0.2, turn_rate: float = 0.8, clearance: float = 0.5,
                 steer_gain: float = 0.4) -> None:
        self.speed, self.turn_rate = speed, turn_rate
        self.clearance, self.steer_gain = clearance, steer_gain
        self._turning = 0.0

    def command(self, scan: Scan) -> tuple[float, float]:
        """``(v [m/s], ω [rad/s])`` for the next step from ``scan`` (robot frame)."""
        r = np.where(np.isfinite(scan.ranges), scan.ranges, scan.range_max)
        a = np.angle(np.exp(1j * np.asarray(scan.angles)))
        front = np.abs(a) <= np.radians(35)
        left = (a > np.radians(20)) & (a <= np.radians(90))
        right = (a < -np.radians(20)) & (a >= -np.radians(90))
        f = float(r[front].min()) if np.any(front) else float(scan.range_max)
        lm = float(r[left].mean()) if np.any(left) else 0.0
        rm = float(r[right].mean()) if np.any(right) else 0.0
        if f < self.clearance or (self._turning and f < 1.5 * self.clearance):
            if not self._turning:
                self._turning = self.turn_rate if lm >= rm else -self.turn_rate
            return 0.0, self._turning
        self._turning = 0.0
        steer = float(np.clip(self.steer_gain * (lm - rm), -0.4, 0.4))
        slow = min(1.0, (f - self.clearance) / 0.5 + 0.4)
        return self.speed * slow, steer


def scripted_drive(world: str = "env4", steps: int = 2000, seed: int = 0,
                   config: Any = None) -> tuple[Any, list[Any]]:
    """Drive a :class:`~pulslam.sims.Simulator` in ``world`` with a :class:`ReactiveDriver`.

    ``config``: the simulator's :class:`~pulslam.sims.config.SimConfig` (``None`` = defaults).

    Returns:
        ``(start, steps)``: the reset :class:`~pulslam.sims.SimStep` and the ``steps``
        simulator steps that followed (the SLAM tests' and benchmarks' common drive).
    """
    from pulslam.sims import Simulator, load_world

    sim = Simulator(load_world(world), config, seed=seed)
    start = sim.reset()
    driver = ReactiveDriver()
    out, st = [], start
    for _ in range(steps):
        st = sim.step(*driver.command(st.scan))
        out.append(st)
    return start, out


def city_lines(blocks: int = 16, pitch: tuple[float, float] = (6.0, 10.0), street: float = 2.0,
               seed: int = 0) -> FloatArray:
    """Left (= lower) edges of the ``blocks + 1`` streets of :func:`city_world`, m.

    Consecutive streets are a uniform random ``pitch`` apart (seeded), so the blocks differ
    in size: a periodic street grid would let scan matching and loop closure alias.
    """
    if blocks < 1 or not 0 < street < pitch[0] <= pitch[1]:
        raise ValueError(f"need blocks >= 1 and 0 < street < pitch[0] <= pitch[1], got "
                         f"blocks={blocks}, street={street}, pitch={pitch}")
    gaps = np.random.default_rng(seed).uniform(pitch[0], pitch[1], size=blocks)
    return np.concatenate(([0.0], np.cumsum(gaps)))


def city_world(blocks: int = 16, pitch: tuple[float, float] = (6.0, 10.0), street: float = 2.0,
               resolution: float = 0.05, seed: int = 0,
               pillar_spacing: float | None = None, pillar_size: float = 0.3) -> Any:
    """A large generated world: ``blocks`` × ``blocks`` blocks on an irregular street grid.

    Streets are ``street`` m wide, consecutive ones ``pitch`` m apart (:func:`city_lines`,
    seeded), the outer ones along the boundary walls. With ``pillar_spacing`` square pillars
    (``pillar_size``) stand against the block faces, on average one per ``pillar_spacing`` m
    of each street side and never in a crossing (default ``None``: bare walls). The default
    is about 130 m × 130 m with 4.4 km of street centre line: room for more than 10,000
    keyframes without revisiting a place, and every intersection a loop. For the SLAM
    scaling benchmark.
    """
    from pulslam.sims.world import make_world

    edges = city_lines(blocks, pitch, street, seed)
    size = float(edges[-1]) + street
    n = round(size / resolution)
    centres = (np.arange(n) + 0.5) * resolution
    k = np.searchsorted(edges, centres, side="right") - 1
    in_block = (centres - edges[k] >= street) & (k < blocks)
    occ = in_block[None, :] & in_block[:, None]
    if pillar_spacing is not None:
        _add_pillars(occ, edges, street, resolution, pillar_spacing, pillar_size, seed)
    occ[:2, :] = occ[-2:, :] = True  # boundary walls, two cells thick
    occ[:, :2] = occ[:, -2:] = True
    half = street / 2
    return make_world(f"city{blocks}", occ, resolution, (0.0, 0.0),
                      description=f"{blocks}x{blocks} irregular blocks, {street} m streets",
                      start_poses=[[half, half, 0.0]])


def _add_pillars(occ: Any, edges: FloatArray, street: float, resolution: float,
                 spacing: float, size: float, seed: int) -> None:
    """Pillars against both faces of every street, between its crossings (in place)."""
    if not (spacing > 0 and 0 < size < street / 3):
        raise ValueError(f"need pillar_spacing > 0 and 0 < pillar_size < street / 3, got "
                         f"{spacing}, {size}")
    rng = np.random.default_rng(seed + 1)
    cell = round(size / resolution)
    for lo in edges:  # street from lo to lo + street; its two faces
        for face in (lo, lo + street - size):
            f = round(face / resolution)
            for b0, b1 in zip(edges[:-1] + street, edges[1:], strict=True):  # between crossings
                count = rng.poisson((b1 - b0) / spacing)
                for along in rng.uniform(b0, b1 - size, size=count):
                    a = round(along / resolution)
                    occ[f:f + cell, a:a + cell] = True  # on an east–west street
                    occ[a:a + cell, f:f + cell] = True  # the same on the north–south one


def city_route(blocks: int = 16, pitch: tuple[float, float] = (6.0, 10.0),
               street: float = 2.0, seed: int = 0,
               order: str = "serpentine") -> FloatArray:
    """Waypoints (intersection centres) that drive every street of :func:`city_world`.

    ``order="serpentine"``: first every east–west street, serpentine from the south, then
    every north–south street, serpentine back from where the first pass ended. The first pass
    never revisits a place (about 2 km), so the second pass closes loops over metres of
    accumulated drift at every intersection.

    ``order="blocks"``: around each block in turn (counter-clockwise from its south-west
    corner), block rows serpentine from the south: a loop every block, as an explorer that
    closes loops as it goes would drive; streets shared by two blocks are driven twice.
    """
    lines = city_lines(blocks, pitch, street, seed) + street / 2
    first, end = lines[0], lines[-1]
    pts: list[tuple[float, float]] = []
    if order == "blocks":
        for j in range(blocks):
            row = range(blocks) if j % 2 == 0 else range(blocks - 1, -1, -1)
            for i in row:
                x0, x1, y0, y1 = lines[i], lines[i + 1], lines[j], lines[j + 1]
                if pts and pts[-1] != (x0, y0):
                    pts.append((x0, pts[-1][1]))  # along the street to the corner's column
                pts += [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]
        return np.array(pts, dtype=np.float64)
    if order != "serpentine":
        raise ValueError(f"order must be 'serpentine' or 'blocks', got {order!r}")
    for k, y in enumerate(lines):
        xs = (first, end) if k % 2 == 0 else (end, first)
        pts += [(xs[0], y), (xs[1], y)]
    x_last = pts[-1][0]
    columns = lines if x_last == first else lines[::-1]
    for k, x in enumerate(columns):
        ys = (end, first) if k % 2 == 0 else (first, end)
        pts += [(x, ys[0]), (x, ys[1])]
    return np.array(pts, dtype=np.float64)


class RouteDriver:
    """Follows waypoints with the true pose (a scripted drive, not a controller to ship).

    Turns in place while the heading error exceeds ``max_heading_error``, else drives at
    ``speed`` steering proportionally toward the next waypoint.

    Args:
        waypoints: ``(K, 2)`` positions to reach in order, m (e.g. :func:`city_route`).
        speed: forward speed, m/s.
        turn_rate: largest turn rate, rad/s (in place, and the steering limit).
        max_heading_error: heading error above which the robot turns in place, rad.
        reach: distance at which a waypoint counts as reached, m.
    """

    def __init__(self, waypoints: FloatArray, speed: float = 0.2, turn_rate: float = 0.8,
                 max_heading_error: float = 0.3, reach: float = 0.1) -> None:
        self.waypoints = np.asarray(waypoints, dtype=np.float64)
        self.speed, self.turn_rate = speed, turn_rate
        self.max_heading_error, self.reach = max_heading_error, reach
        self.index = 0

    @property
    def done(self) -> bool:
        """Whether the last waypoint has been reached."""
        return self.index >= len(self.waypoints)

    def command(self, pose: FloatArray) -> tuple[float, float]:
        """``(v, ω)`` toward the current waypoint from the true ``pose``; ``(0, 0)`` at the end."""
        while not self.done:
            dx, dy = self.waypoints[self.index] - pose[:2]
            if math.hypot(dx, dy) > self.reach:
                break
            self.index += 1
        if self.done:
            return 0.0, 0.0
        err = float(wrap_angle(math.atan2(dy, dx) - float(pose[2])))
        if abs(err) > self.max_heading_error:
            return 0.0, math.copysign(self.turn_rate, err)
        return self.speed, float(np.clip(2.0 * err, -self.turn_rate, self.turn_rate))

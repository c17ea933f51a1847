"""Harder variants of a recorded log: fewer scans, a shorter or narrower laser.

A SLAM tuned on a handful of logs can fail on the next building's. These variants make the
bundled logs look like other recordings — a log written at a lower rate (consecutive scans
farther apart), a shorter-range laser (an 8 m Hokuyo instead of an 80 m SICK), a narrower
one — so that robustness can be measured without new data (``benchmarks/bench_slam_logs.py
--every / --max-range / --crop-fov``, ``pulslam slam --log … --every …``). Each variant
keeps every scan's reference pose.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from pulslam.errors import InvalidArgumentError
from pulslam.slam.carmen import CarmenLaser


@dataclass(frozen=True)
class LogVariant:
    """How to thin a log.

    Attributes:
        every: keep every ``every``-th scan, starting with the first (1 = all).
        max_range: returns beyond this many metres become no-returns (``inf``), and the scan's
            ``range_max`` becomes it (``None`` = as recorded).
        fov: keep only the beams within ``±fov/2`` of the robot's heading, rad (``None`` =
            all).
    """

    every: int = 1
    max_range: float | None = None
    fov: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.every, int) or self.every < 1:
            raise InvalidArgumentError(f"every {self.every!r}: expected an integer ≥ 1")
        if self.max_range is not None and not (math.isfinite(self.max_range)
                                               and self.max_range > 0):
            raise InvalidArgumentError(
                f"max_range {self.max_range!r}: expected a positive number of metres")
        if self.fov is not None and not 0 < self.fov <= 2 * math.pi:
            raise InvalidArgumentError(
                f"fov {self.fov!r}: expected radians in (0, 2π]")

    @property
    def is_identity(self) -> bool:
        """Whether the variant leaves a log as it is."""
        return self.every == 1 and self.max_range is None and self.fov is None

    def describe(self) -> dict[str, Any]:
        """JSON-ready record (``fov`` in degrees)."""
        return {"every": self.every, "max_range_m": self.max_range,
                "fov_deg": None if self.fov is None else round(math.degrees(self.fov), 9)}

    def apply(self, lasers: list[CarmenLaser]) -> list[CarmenLaser]:
        """The thinned scans (new objects; ``lasers`` is left unchanged)."""
        kept = lasers[:: self.every]
        if self.max_range is None and self.fov is None:
            return list(kept)
        return [self._thin(las) for las in kept]

    def _thin(self, las: CarmenLaser) -> CarmenLaser:
        scan = las.scan
        ranges = np.array(scan.ranges, dtype=np.float64)
        angles = np.asarray(scan.angles, dtype=np.float64)
        range_max = scan.range_max
        if self.max_range is not None:
            ranges[ranges > self.max_range] = np.inf  # NaN (invalid) stays NaN
            range_max = min(range_max, self.max_range)
        if self.fov is not None:
            # Beams exactly at ±fov/2 stay (a 180° crop of a 180° scan keeps every beam).
            keep = np.abs(angles) <= 0.5 * self.fov + 1e-9
            ranges, angles = ranges[keep], angles[keep]
        return dataclasses.replace(
            las, scan=dataclasses.replace(scan, ranges=ranges, angles=angles.copy(),
                                          range_max=range_max))

"""LDS-01-like 360° lidar on the exact raycast kernel, with range noise and faults.

Beam ``i`` points at ``angle_min + i·2π/n_beams`` rad from the robot's heading
(counter-clockwise). Ranges are metres from the robot centre; ``inf`` = no return within
``range_max``; hits closer than ``range_min`` are reported as the configured ``below_min``
value (``nan`` by default). Noisy ranges are clamped to ``[range_min, range_max]``.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from pulslam.sims.config import LidarConfig, LidarFaultConfig
from pulslam.sims.raycast import cast_rays
from pulslam.types import FloatArray

NOISE_KINDS = {"none": 0, "gaussian": 1, "lds01": 2}
"""Range-noise models and their kernel codes."""


@numba.njit(cache=True)
def simulate_scan(safe: NDArray[np.float32], origin_x: float, origin_y: float,
                  resolution: float, x: float, y: float, theta: float,
                  cos_beam: NDArray[np.float64], sin_beam: NDArray[np.float64],
                  range_min: float, range_max: float, kind: int, near_sigma: float,
                  near_range: float, fraction: float, sigma: float,
                  normals: NDArray[np.float64], below_min: float,
                  out: NDArray[np.float64]) -> None:
    """Noisy ranges (m) from pose ``(x, y, theta)`` into ``out (N,)``.

    ``normals (N,)``: standard normal draws, one per beam. ``kind``: 0 none, 1 gaussian σ,
    2 LDS-01 (``near_sigma`` below ``near_range``, else ``fraction``·range).
    """
    cast_rays(safe, origin_x, origin_y, resolution, x, y, theta, cos_beam, sin_beam,
              range_max, out)
    for i in range(out.shape[0]):
        r = out[i]
        if r == math.inf:
            continue
        if r < range_min:
            out[i] = below_min
            continue
        if kind == 1:
            r += sigma * normals[i]
        elif kind == 2:
            r += (near_sigma if r < near_range else fraction * r) * normals[i]
        out[i] = min(max(r, range_min), range_max)


class Lidar:
    """A 2D lidar: beam geometry, range noise and fault state.

    Args:
        n_beams: beams over 360°.
        range_min, range_max: valid range, m.
        angle_min: angle of beam 0 from the heading, rad.
        noise: ``"lds01"``, ``"gaussian"`` or ``"none"`` (see :class:`LidarConfig`).
        near_sigma, near_range, fraction, sigma: noise parameters (m, m, 1, m).
        below_min: ``"nan"``, ``"inf"`` or ``"-inf"`` for hits closer than ``range_min``.
        faults: dropouts and freezes (all off by default).
    """

    def __init__(self, n_beams: int = 360, range_min: float = 0.12, range_max: float = 3.5,
                 angle_min: float = 0.0, noise: str = "lds01", near_sigma: float = 0.0075,
                 near_range: float = 0.5, fraction: float = 0.025, sigma: float = 0.01,
                 below_min: str = "nan", faults: LidarFaultConfig | None = None) -> None:
        self.n_beams = int(n_beams)
        self.range_min = float(range_min)
        self.range_max = float(range_max)
        angles = (angle_min + np.arange(self.n_beams) * (2.0 * math.pi / self.n_beams)).astype(
            np.float64)
        angles.setflags(write=False)
        self.angles: FloatArray = angles
        self.cos_beam: FloatArray = np.cos(angles)
        """``(N,)`` cosine of each beam's angle (robot frame)."""
        self.sin_beam: FloatArray = np.sin(angles)
        """``(N,)`` sine of each beam's angle (robot frame)."""
        self.kind = NOISE_KINDS[noise]
        self.params = (float(near_sigma), float(near_range), float(fraction), float(sigma))
        self.below_min = float(below_min)
        self.faults = faults or LidarFaultConfig()
        f = self.faults
        self.has_faults = (f.beam_dropout > 0.0 or f.sector_probability > 0.0
                           or f.freeze_probability > 0.0)
        """Whether any fault is switched on."""
        self._normals = np.zeros(self.n_beams)
        self._frozen: FloatArray | None = None
        self._freeze_left = 0

    @classmethod
    def from_config(cls, config: LidarConfig) -> Lidar:
        """Build from a :class:`~pulslam.sims.config.LidarConfig`."""
        return cls(config.n_beams, config.range_min, config.range_max, config.angle_min,
                   config.noise, config.near_sigma, config.near_range, config.fraction,
                   config.sigma, config.below_min, config.faults)

    def reset(self) -> None:
        """Clear the fault state (no freeze in progress)."""
        self._frozen = None
        self._freeze_left = 0

    def noise_params(self) -> tuple[int, float, float, float, float]:
        """``(kind, near_sigma, near_range, fraction, sigma)`` for :func:`simulate_scan`."""
        return (self.kind, *self.params)

    def scan(self, safe: NDArray[np.float32], origin: FloatArray, resolution: float,
             pose: FloatArray, rng: np.random.Generator) -> FloatArray:
        """``(n_beams,) float64`` ranges (m) from world pose ``(x, y, θ)``; a new array."""
        out = np.empty(self.n_beams)
        normals = rng.standard_normal(self.n_beams) if self.kind != 0 else self._normals
        near_sigma, near_range, fraction, sigma = self.params
        simulate_scan(safe, float(origin[0]), float(origin[1]), resolution,
                      float(pose[0]), float(pose[1]), float(pose[2]), self.cos_beam,
                      self.sin_beam,
                      self.range_min, self.range_max, self.kind, near_sigma, near_range,
                      fraction, sigma, normals, self.below_min, out)
        return self.apply_faults(out, rng)

    def apply_faults(self, ranges: FloatArray, rng: np.random.Generator) -> FloatArray:
        """Apply the configured faults to a fresh scan ``ranges (n_beams,)``; returns the
        scan to report (the same array, or a copy of the frozen scan)."""
        f = self.faults
        if self._freeze_left > 0 and self._frozen is not None:
            self._freeze_left -= 1
            return self._frozen.copy()
        if f.beam_dropout > 0.0:
            ranges[rng.random(self.n_beams) < f.beam_dropout] = math.inf
        if f.sector_probability > 0.0 and rng.random() < f.sector_probability:
            start = rng.uniform(0.0, 2.0 * math.pi)
            rel = np.mod(self.angles - start, 2.0 * math.pi)
            ranges[rel < f.sector_width] = math.inf
        if f.freeze_probability > 0.0:
            # a freeze starts after a fresh scan and repeats it for the next freeze_steps
            self._frozen = ranges.copy()
            if rng.random() < f.freeze_probability:
                self._freeze_left = f.freeze_steps
        return ranges

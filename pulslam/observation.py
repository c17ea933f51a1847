"""The agent's lidar observation ``ŝ_t`` (paper eq. 3): N of the 360 ranges, normalised.

Pure functions, shared by the gymnasium environment and the learned-policy explorer.

``ranges`` are metres with ``inf`` = no return (ROS convention) → 1 (nothing within the
maximum range), ``nan`` = invalid reading → 0 and ``−inf`` (REP 117 "too close") → 0. The
simulator reports hits closer than ``range_min`` (0.12 m, i.e. an obstacle touching the
0.105 m footprint) as ``nan``, and ROBOTIS's TurtleBot3 DRL examples map NaN to 0 too.
Finite ranges are divided by ``range_max`` and clipped to [0, 1].

Sampling of ``N`` of ``M`` beams (``N <= M``): sector ``k`` (``k = 0 … N−1``) holds beams
``floor(k·M/N) … floor((k+1)·M/N) − 1``.

- ``"uniform"`` (the paper): the first beam of each sector, i.e. beams ``floor(k·M/N)``; with
  ``M = 360`` and ``N = 24`` every 15th beam, starting with beam 0.
- ``"min"`` (an option the paper does not have): the minimum normalised range over the sector,
  so thin obstacles between sampled beams are not missed.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from pulslam.errors import InvalidArgumentError
from pulslam.types import FloatArray

BeamSampling = Literal["uniform", "min"]
BEAM_SAMPLINGS: tuple[str, ...] = ("uniform", "min")


def normalise_scan(ranges: FloatArray, range_max: float) -> FloatArray:
    """``(M,) float64`` ranges in metres → ``(M,) float64`` in [0, 1]; ``inf`` → 1, ``nan`` → 0."""
    if not (np.isfinite(range_max) and range_max > 0):
        raise InvalidArgumentError(f"range_max must be a finite number > 0, got {range_max!r}")
    out = np.asarray(ranges, dtype=np.float64) / range_max
    # fmax ignores NaN: NaN → 0, −inf → 0; then fmin: inf → 1; finite values clipped to [0, 1]
    np.fmax(out, 0.0, out=out)
    np.fmin(out, 1.0, out=out)
    return out


def sector_starts(n_total: int, n_beams: int) -> np.ndarray:
    """``(N + 1,) int64`` sector boundaries ``floor(k·M/N)``, ``k = 0 … N``."""
    check_n_beams(n_beams, n_total)
    return (np.arange(n_beams + 1, dtype=np.int64) * n_total) // n_beams


def check_n_beams(n_beams: int, n_total: int = 360) -> int:
    """Validate ``1 <= n_beams <= n_total``."""
    if isinstance(n_beams, bool) or int(n_beams) != n_beams or not 1 <= n_beams <= n_total:
        raise InvalidArgumentError(
            f"n_beams must be an integer in [1, {n_total}] (beams of the scan), got {n_beams!r}"
        )
    return int(n_beams)


def check_sampling(sampling: str) -> str:
    """Validate a beam sampling name."""
    if sampling not in BEAM_SAMPLINGS:
        raise InvalidArgumentError(
            f"beam_sampling must be one of {', '.join(BEAM_SAMPLINGS)}; got {sampling!r}"
        )
    return sampling


def sample_beams(
    ranges: FloatArray,
    n_beams: int = 24,
    sampling: str = "uniform",
    range_max: float = 3.5,
) -> FloatArray:
    """``ŝ_t``: ``(N,) float64`` in [0, 1] from ``(M,)`` ranges in metres (see module notes)."""
    check_sampling(sampling)
    r = np.asarray(ranges, dtype=np.float64)
    if r.ndim != 1:
        raise InvalidArgumentError(f"ranges must be a 1-D array, got shape {r.shape}")
    starts = sector_starts(r.size, n_beams)
    if sampling == "uniform":
        return normalise_scan(r[starts[:-1]], range_max)
    return np.minimum.reduceat(normalise_scan(r, range_max), starts[:-1])


class BeamSampler:
    """:func:`sample_beams` with the sector boundaries precomputed, for per-step use.

    Args:
        n_total: beams per scan ``M``.
        n_beams: samples ``N``.
        sampling: ``"uniform"`` | ``"min"``.
        range_max: normalisation range, m.
    """

    def __init__(self, n_total: int, n_beams: int, sampling: str, range_max: float) -> None:
        check_sampling(sampling)
        if not (np.isfinite(range_max) and range_max > 0):
            raise InvalidArgumentError(f"range_max must be a finite number > 0, got {range_max!r}")
        self.n_total = int(n_total)
        self.n_beams = check_n_beams(n_beams, self.n_total)
        self.sampling = sampling
        self.range_max = float(range_max)
        self._starts = sector_starts(self.n_total, self.n_beams)[:-1]

    def __call__(self, ranges: FloatArray) -> FloatArray:
        """``(N,) float64`` in [0, 1] from ``(M,)`` ranges (metres; inf → 1, nan → 0)."""
        r = np.asarray(ranges, dtype=np.float64)
        if r.shape != (self.n_total,):
            raise InvalidArgumentError(
                f"ranges must have shape ({self.n_total},), got {r.shape}"
            )
        if self.sampling == "uniform":
            r = r[self._starts]
        out = r / self.range_max
        # as normalise_scan: NaN → 0, −inf → 0, inf → 1, finite clipped to [0, 1]
        np.fmax(out, 0.0, out=out)
        np.fmin(out, 1.0, out=out)
        if self.sampling == "min":
            return np.minimum.reduceat(out, self._starts)
        return out


def coverage_observation(run: Any, ratio: str) -> float:
    """``c_t`` of the observation for ``env.coverage_ratio`` (``"known"`` | ``"free"``).

    ``"known"`` is the run's ``coverage`` (SLAM known area / world free area, clipped to 1);
    ``"free"`` counts only the SLAM cells marked free, which walls never inflate, so it keeps
    rising until the map is complete (it tops out near ``completeness_free``, 95–97 %).
    """
    if ratio == "known":
        return float(run.last.coverage)
    if ratio != "free":
        raise InvalidArgumentError(f"coverage_ratio must be 'known' or 'free', got {ratio!r}")
    grid = run.backend.grid
    free_area = float(np.count_nonzero(grid.free_mask())) * grid.resolution**2
    return min(free_area / float(run.world.free_area), 1.0)


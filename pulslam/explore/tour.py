"""Short open tours through points given their pairwise distances: nearest neighbour + 2-opt.

The tour starts at a fixed node (the robot) and ends anywhere (the robot need not come back).
:func:`nearest_neighbour_tour` builds it greedily; :func:`two_opt` then reverses segments
while that shortens it (Croes 1958), never making it longer.
"""

from __future__ import annotations

import itertools

import numpy as np

from pulslam.errors import InvalidArgumentError
from pulslam.types import FloatArray


def _check(dist: FloatArray, start: int) -> FloatArray:
    d = np.asarray(dist, dtype=np.float64)
    if d.ndim != 2 or d.shape[0] != d.shape[1] or d.shape[0] == 0:
        raise InvalidArgumentError(f"dist must be a non-empty square matrix, got {d.shape}")
    if not 0 <= start < d.shape[0]:
        raise InvalidArgumentError(f"start {start} is not a node index below {d.shape[0]}")
    return d


def tour_length(tour: list[int], dist: FloatArray) -> float:
    """Sum of ``dist[a, b]`` over consecutive nodes of the open ``tour``."""
    d = np.asarray(dist, dtype=np.float64)
    return float(sum(d[a, b] for a, b in itertools.pairwise(tour)))


def nearest_neighbour_tour(dist: FloatArray, start: int = 0) -> list[int]:
    """Every node once, from ``start``, always to the nearest unvisited node (lowest index on
    ties). ``dist``: ``(N, N)`` distances (``inf`` = unreachable; visited last)."""
    d = _check(dist, start)
    n = d.shape[0]
    left = np.ones(n, dtype=bool)
    left[start] = False
    tour = [start]
    while left.any():
        row = np.where(left, d[tour[-1]], np.inf)
        nxt = int(np.argmin(row)) if np.isfinite(row).any() else int(np.flatnonzero(left)[0])
        tour.append(nxt)
        left[nxt] = False
    return tour


def two_opt(tour: list[int], dist: FloatArray, max_rounds: int = 100) -> list[int]:
    """Improve an open tour by 2-opt moves; its first node stays first.

    Reversing ``tour[i..j]`` replaces the edges ``(t[i−1], t[i])`` and ``(t[j], t[j+1])`` by
    ``(t[i−1], t[j])`` and ``(t[i], t[j+1])`` (no second edge when ``j`` is the end). Moves
    are applied while one shortens the tour by more than 1e-9 (first improvement), for at
    most ``max_rounds`` sweeps. ``dist`` should be symmetric (reversal keeps inner edges'
    lengths only then).
    """
    d = _check(dist, tour[0] if tour else 0)
    t = list(tour)
    n = len(t)
    for _ in range(max_rounds):
        improved = False
        for i in range(1, n - 1):
            for j in range(i + 1, n):
                before = d[t[i - 1], t[i]]
                after = d[t[i - 1], t[j]]
                if j + 1 < n:
                    before += d[t[j], t[j + 1]]
                    after += d[t[i], t[j + 1]]
                if after < before - 1e-9:
                    t[i : j + 1] = t[i : j + 1][::-1]
                    improved = True
        if not improved:
            break
    return t


def short_tour(dist: FloatArray, start: int = 0) -> list[int]:
    """Nearest neighbour then 2-opt from ``start`` over the symmetrised ``dist``."""
    d = _check(dist, start)
    sym = 0.5 * (d + d.T)
    sym[~np.isfinite(sym)] = 1e12  # unreachable pairs: a large finite cost keeps 2-opt sane
    return two_opt(nearest_neighbour_tour(sym, start), sym)

"""Place recognition that does not start from the pose estimate: a 2-D Scan Context.

After hundreds of metres of corridor the estimate may be metres off where the robot really
is, and every search that starts from it (the gate, the window) looks in the wrong place or
finds the next door. A place descriptor compares what the robot sees, wherever the estimate
puts it (Kim & Kim 2018, "Scan Context"; here on a keyframe's local map in the plane):

* **Descriptor**: the points of a keyframe's local map (its scan and the scans of the
  keyframes just before it, in its frame) binned on a polar grid of ``rings`` × ``sectors``
  cells out to ``radius`` m; a cell is 1 when a point falls in it, else 0.
* **Ring key**: the occupied fraction of each ring. Turning the robot only permutes the
  sectors of a ring, so the key does not depend on the heading: the nearest keys in L2 are
  the candidates.
* **Distance and yaw**: for each candidate, the mean cosine distance of corresponding sector
  columns (columns empty in both are skipped), minimised over the cyclic sector shifts; the
  best shift is the heading of the query keyframe relative to the candidate.

A match is only a hypothesis (a corridor's doors look alike): the caller verifies it by
correlative and ICP matching from the yaw it gives, and the consistency of several such
closures (:mod:`pulslam.slam.closure_consistency`) decides whether they enter the graph.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pulslam.errors import InvalidArgumentError
from pulslam.types import FloatArray


def scan_context(points: FloatArray, rings: int, sectors: int, radius: float) -> FloatArray:
    """``(rings, sectors)`` float64 occupancy (0/1) of ``points`` ``(N, 2)`` on a polar grid.

    Sector ``s`` covers bearings ``[−π + s·2π/sectors, −π + (s+1)·2π/sectors)`` in the points'
    frame; ring ``r`` ranges ``[r, r+1) · radius / rings``. Points beyond ``radius`` are ignored.
    """
    if rings < 1 or sectors < 1 or not radius > 0:
        raise InvalidArgumentError(
            f"scan_context needs rings >= 1, sectors >= 1 and radius > 0, got rings={rings}, "
            f"sectors={sectors}, radius={radius}")
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    rng = np.hypot(pts[:, 0], pts[:, 1])
    keep = np.isfinite(rng) & (rng < radius)
    desc = np.zeros((rings, sectors))
    if not np.any(keep):
        return desc
    ring = np.minimum((rng[keep] * (rings / radius)).astype(np.int64), rings - 1)
    bearing = np.arctan2(pts[keep, 1], pts[keep, 0])
    sector = np.floor((bearing + math.pi) * (sectors / (2 * math.pi))).astype(np.int64) % sectors
    desc[ring, sector] = 1.0
    return desc


def ring_key(descriptor: FloatArray) -> FloatArray:
    """``(rings,)`` occupied fraction of each ring: invariant to the heading."""
    return np.asarray(descriptor, dtype=np.float64).mean(axis=1)


def aligned_distance(query: FloatArray, candidate: FloatArray) -> tuple[float, float]:
    """``(distance in [0, 1], yaw rad)`` between two descriptors over all sector shifts.

    The distance is the mean cosine distance ``1 − cos`` of the sector columns of ``query``
    and of ``candidate`` shifted by ``k`` sectors, over the columns occupied in either; yaw is
    ``k · 2π / sectors`` of the best shift, wrapped to (−π, π]: the heading of the query's
    frame minus the candidate's when both are at the same place.
    """
    q = np.asarray(query, dtype=np.float64)
    c = np.asarray(candidate, dtype=np.float64)
    if q.shape != c.shape or q.ndim != 2:
        raise InvalidArgumentError(
            f"descriptors must have the same (rings, sectors) shape, got {q.shape} and {c.shape}")
    sectors = q.shape[1]
    # idx[k, s] = (s + k) % sectors: column s of the query against the candidate turned by k.
    idx = (np.arange(sectors)[None, :] + np.arange(sectors)[:, None]) % sectors
    cols = np.arange(sectors)[None, :]
    dots = (q.T @ c)[cols, idx]  # (shift, sector) column dot products
    nq = np.linalg.norm(q, axis=0)[None, :]
    nc = np.linalg.norm(c, axis=0)[idx]
    norms = nq * nc
    used = (nq > 0) | (nc > 0)
    cos = np.where(norms > 0, dots / np.where(norms > 0, norms, 1.0), 0.0)
    count = used.sum(axis=1)
    dist = np.where(count > 0, (np.where(used, 1.0 - cos, 0.0)).sum(axis=1)
                    / np.maximum(count, 1), 1.0)
    k = int(np.argmin(dist))
    return float(dist[k]), math.remainder(k * 2 * math.pi / sectors, 2 * math.pi)


@dataclass(frozen=True)
class PlaceMatch:
    """An old keyframe whose descriptor resembles the query's.

    Attributes:
        keyframe: its index.
        distance: :func:`aligned_distance` of the descriptors, in [0, 1].
        yaw: heading of the query keyframe relative to it, rad.
    """

    keyframe: int
    distance: float
    yaw: float


class PlaceIndex:
    """Descriptors of keyframes, searched by ring key, then by aligned distance.

    Args:
        rings: rings of the polar grid.
        sectors: sectors of the polar grid.
        radius: its outer radius, m.
    """

    def __init__(self, rings: int, sectors: int, radius: float) -> None:
        scan_context(np.zeros((0, 2)), rings, sectors, radius)  # validates the shape
        self.rings, self.sectors, self.radius = rings, sectors, radius
        self._ids = np.zeros(64, dtype=np.int64)
        self._keys = np.zeros((64, rings))
        self._descs = np.zeros((64, rings, sectors), dtype=np.float32)
        self._n = 0

    def __len__(self) -> int:
        return self._n

    def describe(self, points: FloatArray) -> FloatArray:
        """The descriptor of a local map's ``points`` ``(N, 2)`` (keyframe frame)."""
        return scan_context(points, self.rings, self.sectors, self.radius)

    def add(self, keyframe: int, descriptor: FloatArray) -> None:
        """Store the descriptor of ``keyframe`` (indices must increase)."""
        if self._n == self._ids.shape[0]:
            grow = 2 * self._n
            self._ids = np.resize(self._ids, grow)
            self._keys = np.resize(self._keys, (grow, self.rings))
            self._descs = np.resize(self._descs, (grow, self.rings, self.sectors))
        self._ids[self._n] = keyframe
        self._keys[self._n] = ring_key(descriptor)
        self._descs[self._n] = descriptor
        self._n += 1

    def query(self, descriptor: FloatArray, eligible: FloatArray, count: int,
              max_distance: float) -> list[PlaceMatch]:
        """Up to ``count`` stored keyframes nearest in ring key, kept if within ``max_distance``.

        Args:
            descriptor: the query's ``(rings, sectors)`` descriptor.
            eligible: ``(K,) bool`` over keyframe indices: which may be returned (indices
                beyond it are not).
            count: ring-key neighbours compared in full.
            max_distance: largest :func:`aligned_distance` returned.
        Returns the matches, nearest (aligned distance) first.
        """
        ids = self._ids[: self._n]
        mask = ids < len(eligible)
        mask[mask] = np.asarray(eligible, dtype=bool)[ids[mask]]
        rows = np.flatnonzero(mask)
        if rows.size == 0 or not np.any(descriptor):
            return []
        key = ring_key(descriptor)
        d = np.sum((self._keys[rows] - key) ** 2, axis=1)
        near = rows[np.argsort(d, kind="stable")[:count]]
        out = []
        for r in near:
            dist, yaw = aligned_distance(descriptor, self._descs[r])
            if dist <= max_distance:
                out.append(PlaceMatch(int(ids[r]), dist, yaw))
        return sorted(out, key=lambda m: m.distance)

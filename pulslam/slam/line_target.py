"""Target point sets prepared for point-to-line matching: normals, their side, visibility.

A :class:`LineTarget` holds a scan's points (its own frame, or a submap's combined in one
keyframe's frame by :func:`combine_targets`) with the unit normal of the local line through
each, pointing to the side the surface was seen from. :func:`faces_viewpoint` tells whether a
surface point could be seen from another sensor position, and :func:`visible_neighbour` finds
a source point's nearest target point that faces the source's sensor (the far face of a thin
wall, seen from its other side, is not a match). Used by :mod:`pulslam.slam.matching`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from pulslam.types import FloatArray, Pose


def rotate_vectors(theta: float, vectors: FloatArray) -> FloatArray:
    """``(N, 2)`` vectors rotated by ``theta`` rad."""
    c, s = np.cos(theta), np.sin(theta)
    v = np.asarray(vectors, dtype=np.float64).reshape(-1, 2)
    return np.column_stack((c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]))


def transform_points(pose: Pose, points: FloatArray) -> FloatArray:
    """``(N, 2)`` points mapped from ``pose``'s frame into its parent frame."""
    return rotate_vectors(pose[2], points) + np.asarray(pose[:2], dtype=np.float64)


def clean_points(points: FloatArray, min_range: float, max_range: float) -> FloatArray:
    """The finite rows of ``(N, 2)`` ``points`` whose norm lies in ``[min_range, max_range]``."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    ok = np.all(np.isfinite(pts), axis=1)
    r = np.hypot(pts[:, 0], pts[:, 1])
    ok &= (r >= min_range) & (r <= max_range)
    return pts[ok]


@dataclass(frozen=True)
class LineTarget:
    """A target point set prepared for point-to-line residuals.

    Attributes:
        points: ``(M, 2)`` target points (reference frame), only those with a reliable normal.
        normals: ``(M, 2)`` unit normals of the local line through each point, pointing to the
            side the surface was seen from (its sensor); zero when that side is not known.
        tree: k-d tree over ``points`` (``None`` when empty or not built yet).
        all_points: ``(M', 2)`` every target point, with or without a normal (for ICP).
        all_normals: ``(M', 2)`` the normal of each of ``all_points`` (zero: none), or ``None``.
        oriented: whether the normals point to the side the surface was seen from.
    """

    points: FloatArray
    normals: FloatArray
    tree: Any
    all_points: FloatArray | None = None
    all_normals: FloatArray | None = None
    oriented: bool = False

    def transformed(self, pose: Pose) -> LineTarget:
        """The same target mapped by ``pose`` into its parent frame (no tree)."""
        allp = None if self.all_points is None else transform_points(pose, self.all_points)
        alln = None if self.all_normals is None else rotate_vectors(pose[2], self.all_normals)
        return LineTarget(transform_points(pose, self.points),
                          rotate_vectors(pose[2], self.normals), None, allp, alln, self.oriented)


def faces_viewpoint(points: FloatArray, normals: FloatArray, viewpoint: FloatArray,
                    min_cosine: float) -> FloatArray:
    """``(N,)`` whether each surface point could be seen from ``viewpoint`` ``(2,)``.

    A point whose normal points to the side it was seen from is visible from ``viewpoint``
    when the cosine between the normal and the direction to ``viewpoint`` exceeds
    ``min_cosine``. Points without a normal (zero) always are. The far face of a thin wall,
    seen from its other side, then cannot take a correspondence.
    """
    d = np.asarray(viewpoint, dtype=np.float64)[None, :2] - points
    dot = np.einsum("ij,ij->i", normals, d)
    norm = np.hypot(d[:, 0], d[:, 1]) * np.hypot(normals[:, 0], normals[:, 1])
    return (norm == 0) | (dot > min_cosine * norm)


def combine_targets(parts: list[tuple[Pose, LineTarget]]) -> LineTarget:
    """One :class:`LineTarget` (with its tree) from prepared parts, each at a relative pose.

    Args:
        parts: ``(pose of the part's frame in the combined frame, part)`` pairs.
    """
    moved = [t.transformed(p) for p, t in parts]
    pts = np.vstack([t.points for t in moved]) if moved else np.zeros((0, 2))
    normals = np.vstack([t.normals for t in moved]) if moved else np.zeros((0, 2))
    allp = np.vstack([t.all_points if t.all_points is not None else t.points for t in moved]) \
        if moved else np.zeros((0, 2))
    alln = np.vstack([_all_normals(t) for t in moved]) if moved else np.zeros((0, 2))
    oriented = bool(moved) and all(t.oriented for t in moved)
    return LineTarget(pts, normals, cKDTree(pts) if len(pts) else None, allp, alln, oriented)


def _all_normals(target: LineTarget) -> FloatArray:
    """The normals of ``target.all_points`` (zero where unknown)."""
    if target.all_normals is not None:
        return target.all_normals
    if target.all_points is None:
        return target.normals
    return np.zeros((len(target.all_points), 2))


def prepare_line_target(
    target: FloatArray, *, neighbours: int = 6, radius: float = 0.3, max_flatness: float = 0.3,
    viewpoint: FloatArray | None = (0.0, 0.0),
) -> LineTarget:
    """Estimate a normal for each target point from its neighbours (2×2 PCA).

    A point keeps its normal when at least three neighbours lie within ``radius`` and the
    ratio of the smaller to the larger principal standard deviation is ≤ ``max_flatness``
    (the neighbourhood looks like a line); other points are dropped from ``points``.
    Normals point towards ``viewpoint`` (the sensor that saw the points: a scan's own origin);
    ``None`` leaves their sign arbitrary and marks them unoriented (zero ``all_normals``).
    """
    tree = cKDTree(target)
    k = min(neighbours, len(target))
    dist, idx = tree.query(target, k=k, distance_upper_bound=radius)
    valid = np.isfinite(dist)
    idx = np.where(valid, idx, 0)
    nb = target[idx]  # (M, k, 2)
    w = valid[..., None].astype(np.float64)
    count = valid.sum(axis=1)
    mean = (nb * w).sum(axis=1) / np.maximum(count, 1)[:, None]
    d = (nb - mean[:, None, :]) * w
    sxx = (d[..., 0] ** 2).sum(axis=1)
    syy = (d[..., 1] ** 2).sum(axis=1)
    sxy = (d[..., 0] * d[..., 1]).sum(axis=1)
    phi = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)  # direction of the line
    half_tr = 0.5 * (sxx + syy)
    disc = np.sqrt(np.maximum(0.25 * (sxx - syy) ** 2 + sxy**2, 0.0))
    lam_big, lam_small = half_tr + disc, np.maximum(half_tr - disc, 0.0)
    flat = np.sqrt(lam_small) <= max_flatness * np.sqrt(np.maximum(lam_big, 1e-18))
    keep = (count >= 3) & flat & (lam_big > 0)
    normals = np.column_stack((-np.sin(phi), np.cos(phi)))
    all_normals = np.zeros_like(normals)
    if viewpoint is not None:
        toward = np.asarray(viewpoint, dtype=np.float64)[None, :2] - target
        normals = np.where(np.einsum("ij,ij->i", normals, toward)[:, None] < 0, -normals, normals)
        all_normals = np.where(keep[:, None], normals, 0.0)
    pts = target[keep]
    return LineTarget(points=pts, normals=normals[keep], tree=cKDTree(pts) if len(pts) else None,
                      all_points=target, all_normals=all_normals, oriented=viewpoint is not None)


VISIBLE_NEIGHBOURS = 4
"""Nearest target points searched for one that faces the source's sensor."""


def visible_neighbour(target: LineTarget, moved: FloatArray, pose: Pose,
                       max_correspondence: float, min_cosine: float
                       ) -> tuple[FloatArray, FloatArray]:
    """``(dist, idx)`` of the nearest target point facing the source's sensor (or ``inf``)."""
    k = min(VISIBLE_NEIGHBOURS, len(target.points))
    dist, idx = target.tree.query(moved, k=k, distance_upper_bound=max_correspondence)
    dist, idx = dist.reshape(len(moved), k), idx.reshape(len(moved), k)
    found = np.isfinite(dist)
    safe = np.where(found, idx, 0)
    ok = found & faces_viewpoint(target.points[safe.ravel()], target.normals[safe.ravel()],
                                 np.asarray(pose[:2]), min_cosine).reshape(safe.shape)
    first = np.argmax(ok, axis=1)  # nearest visible (columns are sorted by distance)
    rows = np.arange(len(moved))
    any_ok = ok[rows, first]
    return np.where(any_ok, dist[rows, first], np.inf), np.where(any_ok, safe[rows, first], 0)

"""Correlative scan matching: an exhaustive search of a pose window (Olson 2009).

ICP needs a starting pose within a few decimetres of the answer; after a long drive without
a loop closure the drift is metres. The correlative matcher scores every pose of a window
``±window_xy`` × ``±window_theta`` around the prediction by how well the scan's points fall
on the target map, so it finds the match wherever in the window it is.

* **Target**: a likelihood raster of the target points (candidate frame):
  ``L(cell) = exp(−d² / 2σ²)``, ``d`` the distance from the cell centre to the nearest target
  point (Euclidean distance transform).
* **Score** of a pose: the mean of ``L`` at the transformed source points (in [0, 1]).
* **Two levels**: a coarse raster (``coarse_resolution``, σ = that resolution) searched at its
  own step, then a fine raster (``fine_resolution``) around the best coarse pose (± one coarse
  step and angle step).
* **Ambiguity**: the best coarse score ≥ ``separation`` from the best pose, over the best. In a
  corridor that rival lies along the corridor: the scan fixes the heading and the offset across
  it, not the place along it. The line from the best pose to that rival is the match's
  ``axis``; ``off_axis_ambiguity`` is the same ratio for rivals off that line (a parallel
  corridor, another room), and ``axis_extent`` how far along it the score stays near the best.

The kernel (:func:`_score_window`) is numba-compiled; a 10 m × 10 m × ±0.25 rad window with
150 points costs about 10 ms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.ndimage import distance_transform_edt

from pulslam.types import FloatArray, Pose

RIVAL_SEPARATION = 1.0
"""Default distance beyond which another pose of the window counts as a rival, m."""


@dataclass(frozen=True)
class LikelihoodRaster:
    """``L[row, col]`` over the target.

    Cell ``(row, col)`` is centred at ``origin + (col, row) · resolution``.
    """

    values: FloatArray  # (H, W) float64 in [0, 1]
    origin: FloatArray  # (2,) world position of cell (0, 0)'s centre, m
    resolution: float


def likelihood_raster(points: FloatArray, resolution: float, sigma: float,
                      margin: float) -> LikelihoodRaster:
    """The likelihood raster of ``points`` ``(M, 2)`` (metres), padded by ``margin`` m."""
    pts = np.asarray(points, dtype=np.float64)
    lo = pts.min(axis=0) - margin
    hi = pts.max(axis=0) + margin
    shape = np.ceil((hi - lo) / resolution).astype(int) + 1
    occ = np.ones((shape[1], shape[0]), dtype=bool)  # True = no target point
    idx = np.round((pts - lo) / resolution).astype(int)
    occ[idx[:, 1], idx[:, 0]] = False
    dist = distance_transform_edt(occ) * resolution
    return LikelihoodRaster(np.exp(-0.5 * (dist / sigma) ** 2), lo, float(resolution))


@njit(cache=True)
def _score_window(values: FloatArray, origin_x: float, origin_y: float, res: float,
                  points: FloatArray, cx: float, cy: float, ct: float, n_xy: int, step_xy: float,
                  n_t: int, step_t: float) -> FloatArray:  # pragma: no cover - numba
    """Scores ``(2n_t+1, 2n_xy+1, 2n_xy+1)`` of poses ``(cx + i·step, cy + j·step, ct + k·dt)``."""
    h, w = values.shape
    n = points.shape[0]
    out = np.zeros((2 * n_t + 1, 2 * n_xy + 1, 2 * n_xy + 1))
    rx = np.empty(n)
    ry = np.empty(n)
    inv = 1.0 / res
    for k in range(2 * n_t + 1):
        th = ct + (k - n_t) * step_t
        c, s = math.cos(th), math.sin(th)
        for p in range(n):
            rx[p] = c * points[p, 0] - s * points[p, 1]
            ry[p] = s * points[p, 0] + c * points[p, 1]
        for j in range(2 * n_xy + 1):
            ty = cy + (j - n_xy) * step_xy
            for i in range(2 * n_xy + 1):
                tx = cx + (i - n_xy) * step_xy
                total = 0.0
                for p in range(n):
                    col = math.floor((rx[p] + tx - origin_x) * inv + 0.5)
                    row = math.floor((ry[p] + ty - origin_y) * inv + 0.5)
                    if 0 <= row < h and 0 <= col < w:
                        total += values[row, col]
                out[k, j, i] = total / n
    return out


@dataclass(frozen=True)
class CorrelativeResult:
    """Best pose of a window search.

    Attributes:
        pose: ``(3,)`` the source frame's pose in the target frame.
        score: mean likelihood of the source points at ``pose`` (fine raster), in [0, 1].
        ambiguity: best coarse score at least ``separation`` metres from the best pose,
            divided by the best coarse score: near 1 when another place in the window fits
            as well (a corridor's repeating doors), small for a unique match.
        axis: ``(2,)`` unit vector (target frame) from the best pose to that rival; ``None``
            when the window holds no pose that far.
        off_axis_ambiguity: the ambiguity of the rivals farther than ``separation / 2`` from
            the line through the best pose along ``axis`` (equal to ``ambiguity`` without an
            axis): small when every good rival lies along one line, as in a corridor.
        axis_extent: the largest distance along ``axis`` from the best pose of a pose near
            that line scoring ≥ ``ridge_fraction`` of the best, m (0 without an axis).
    """

    pose: Pose
    score: float
    ambiguity: float
    axis: FloatArray | None = None
    off_axis_ambiguity: float | None = None
    axis_extent: float = 0.0

    @property
    def lateral_ambiguity(self) -> float:
        """``off_axis_ambiguity``, or ``ambiguity`` when it was not computed."""
        return self.ambiguity if self.off_axis_ambiguity is None else self.off_axis_ambiguity


def correlative_match(
    source: FloatArray, target: FloatArray, center: Pose, *, window_xy: float,
    window_theta: float, coarse_resolution: float = 0.2, fine_resolution: float = 0.05,
    angle_step: float = 0.02, max_points: int = 150, separation: float = RIVAL_SEPARATION,
    ridge_fraction: float = 0.8,
) -> CorrelativeResult:
    """Search ``center ± (window_xy, window_xy, window_theta)`` for the best alignment.

    Args:
        source: ``(N, 2)`` scan points in the scan's frame, m.
        target: ``(M, 2)`` target points in the target frame, m.
        center: ``(3,)`` predicted pose of the source frame in the target frame.
        window_xy: half-width of the translation window, m.
        window_theta: half-width of the heading window, rad.
        coarse_resolution: raster cell and search step of the first level, m.
        fine_resolution: raster cell and step of the second level, m.
        angle_step: heading step of the first level, rad (the second uses a quarter).
        max_points: source points used (every k-th, in scan order).
        separation: distance beyond which another pose counts as a rival (ambiguity), m.
        ridge_fraction: fraction of the best score that still counts as the ridge along the
            axis (``axis_extent``).
    """
    src = np.asarray(source, dtype=np.float64)
    if len(src) > max_points:
        src = src[:: math.ceil(len(src) / max_points)]
    src = np.ascontiguousarray(src)
    tgt = np.asarray(target, dtype=np.float64)
    coarse = likelihood_raster(tgt, coarse_resolution, coarse_resolution, coarse_resolution)
    n_xy = max(math.ceil(window_xy / coarse_resolution), 0)
    n_t = max(math.ceil(window_theta / angle_step), 0)
    scores = _score_window(coarse.values, coarse.origin[0], coarse.origin[1], coarse.resolution,
                           src, float(center[0]), float(center[1]), float(center[2]), n_xy,
                           coarse_resolution, n_t, angle_step)
    k, j, i = np.unravel_index(int(np.argmax(scores)), scores.shape)
    top = float(scores[k, j, i])
    cells = np.arange(-n_xy, n_xy + 1) * coarse_resolution
    far = np.hypot(cells[None, :] - cells[i], cells[:, None] - cells[j]) > separation
    spatial = scores.max(axis=0)  # best over the headings, per cell
    rival = float(spatial[far].max()) if np.any(far) else 0.0
    axis, off_rival, extent = _rival_axis(spatial, cells, i, j, far, top, separation,
                                          ridge_fraction)
    best = (center[0] + (i - n_xy) * coarse_resolution, center[1] + (j - n_xy) * coarse_resolution,
            center[2] + (k - n_t) * angle_step)
    fine = likelihood_raster(tgt, fine_resolution, 2 * fine_resolution, fine_resolution)
    m_xy = math.ceil(coarse_resolution / fine_resolution)
    fine_step_t = angle_step / 4
    scores = _score_window(fine.values, fine.origin[0], fine.origin[1], fine.resolution, src,
                           best[0], best[1], best[2], m_xy, fine_resolution, 4, fine_step_t)
    k, j, i = np.unravel_index(int(np.argmax(scores)), scores.shape)
    pose = np.array([best[0] + (i - m_xy) * fine_resolution, best[1] + (j - m_xy) * fine_resolution,
                     math.remainder(best[2] + (k - 4) * fine_step_t, 2 * math.pi)])
    return CorrelativeResult(pose, float(scores[k, j, i]), rival / top if top > 0 else 1.0,
                             axis=axis, off_axis_ambiguity=off_rival / top if top > 0 else 1.0,
                             axis_extent=extent)


def _rival_axis(spatial: FloatArray, cells: FloatArray, i: int, j: int, far: np.ndarray,
                top: float, separation: float, ridge_fraction: float,
                ) -> tuple[FloatArray | None, float, float]:
    """The axis to the best far rival, the best rival off it, and the ridge's extent along it.

    ``spatial`` is the coarse ``(y, x)`` score, best over the headings; ``cells`` the offsets
    of its x / y steps, ``(i, j)`` the best cell, ``far`` the cells at least ``separation``
    from it.
    """
    if not np.any(far) or top <= 0:
        return None, 0.0, 0.0
    masked = np.where(far, spatial, -np.inf)
    jr, ir = np.unravel_index(int(np.argmax(masked)), masked.shape)
    dx = cells[None, :] - cells[i]
    dy = cells[:, None] - cells[j]
    norm = math.hypot(float(cells[ir] - cells[i]), float(cells[jr] - cells[j]))
    axis = np.array([cells[ir] - cells[i], cells[jr] - cells[j]]) / norm
    along = dx * axis[0] + dy * axis[1]
    across = np.abs(dy * axis[0] - dx * axis[1])
    off = far & (across > 0.5 * separation)
    off_rival = float(spatial[off].max()) if np.any(off) else 0.0
    ridge = (across <= 0.5 * separation) & (spatial >= ridge_fraction * top)
    extent = float(np.abs(along[ridge]).max()) if np.any(ridge) else 0.0
    return axis, off_rival, extent

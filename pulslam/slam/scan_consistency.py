"""How scan-consistent is a trajectory? A check that needs no reference.

A trajectory places every scan; two consecutive keyframe scans placed by it should line up.
For each consecutive pair ``(a, b)`` of ``rows``, scan ``b`` is refined onto scan ``a`` by
point-to-line Gauss–Newton (:func:`pulslam.slam.matching.point_to_line_refine`, the
matcher's range-noise model and visible faces) starting from the relative pose the
trajectory gives, ``poses[a]⁻¹ ⊕ poses[b]``. The **pair correction** is how far that
refinement moves the pair (translation m, heading rad): near the matcher's own noise floor
for a scan-consistent trajectory, larger where the trajectory misplaces scans. Along a
corridor's axis two scans do not fix each other, and the refinement drifts there whichever
pose set it starts from; the **correction χ²** ``dᵀ H d`` (``H`` the pair's point-to-line
information, range-noise model) counts each direction by how well the pair fixes it.

The same yardstick applies to any pose set: the SLAM estimate, or a log's reference poses,
which on the CARMEN logs are a particle filter's output, not ground truth. Where the
reference needs larger corrections than the estimate, a consecutive error measured against
it (``evo_rpe``) measures the reference's own inconsistency as much as the estimate's
(``docs/slam.md``). The refinement is a different method from the SLAM's (KISS-ICP
point-to-point, fused with odometry in the graph), so the check does not merely replay it.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pulslam.errors import InvalidArgumentError
from pulslam.slam.config import MatcherConfig
from pulslam.slam.line_target import clean_points, combine_targets
from pulslam.slam.matching import KissIcpMatcher, point_to_line_refine
from pulslam.types import FloatArray, between

REFINE_ITERATIONS = 15
"""Gauss–Newton steps of each pair refinement (it stops earlier once a step is negligible)."""


@dataclass(frozen=True)
class PairCorrections:
    """Per consecutive pair of rows: what the refinement changed and how well the pair fits.

    Attributes:
        pairs: ``(P, 2)`` row indices ``(a, b)`` of each pair.
        translation: ``(P,)`` translation of the correction, m (NaN: too few points).
        rotation: ``(P,)`` absolute heading of the correction, rad (NaN likewise).
        residual: ``(P,)`` RMS point-to-line residual of the inliers at the given pose, m.
        chi2: ``(P,)`` the correction weighed by the pair's information, ``dᵀ H d``.
    """

    pairs: np.ndarray
    translation: FloatArray
    rotation: FloatArray
    residual: FloatArray
    chi2: FloatArray

    def summary(self) -> dict[str, Any]:
        """Means and medians over the pairs that could be refined (JSON-ready)."""
        ok = np.isfinite(self.translation)
        t, r, res, chi = (self.translation[ok], self.rotation[ok], self.residual[ok],
                          self.chi2[ok])
        if not ok.any():
            return {"pairs": len(self.pairs), "refined": 0}
        return {
            "pairs": len(self.pairs), "refined": int(ok.sum()),
            "correction_mean_m": float(np.mean(t)), "correction_median_m": float(np.median(t)),
            "correction_p90_m": float(np.percentile(t, 90)),
            "heading_correction_mean_rad": float(np.mean(r)),
            "residual_rms_mean_m": float(np.mean(res)),
            "correction_chi2_mean": float(np.mean(chi)),
            "correction_chi2_median": float(np.median(chi)),
        }


def pair_corrections(
    poses: FloatArray, points: Sequence[FloatArray], rows: Sequence[int] | np.ndarray,
    config: MatcherConfig | None = None,
) -> PairCorrections:
    """Refine every consecutive pair of ``rows`` from the relative pose ``poses`` gives it.

    Args:
        poses: ``(K, 3)`` the trajectory (one pose per scan).
        points: ``K`` scans as ``(N, 2)`` points in their own frames (``Scan.points()``).
        rows: increasing indices of the scans to check (e.g. the keyframe rows), ≥ 2.
        config: the matcher settings whose noise model, ranges and visibility rule are used
            (default: the default matcher's).

    Raises:
        InvalidArgumentError: shapes that do not pair, fewer than 2 rows, rows out of range
            or not increasing, non-finite poses.
    """
    cfg = config if config is not None else MatcherConfig()
    pose_arr = np.asarray(poses, dtype=np.float64)
    idx = np.asarray(rows, dtype=np.int64)
    if pose_arr.ndim != 2 or pose_arr.shape[1] != 3 or len(pose_arr) != len(points):
        raise InvalidArgumentError(
            f"poses must be (K, 3) with one per scan: got {pose_arr.shape} for "
            f"{len(points)} scans")
    if idx.ndim != 1 or len(idx) < 2:
        raise InvalidArgumentError(f"need at least 2 rows, got {idx.tolist()!r}")
    if idx.min() < 0 or idx.max() >= len(pose_arr) or np.any(np.diff(idx) <= 0):
        raise InvalidArgumentError(
            f"rows must increase within [0, {len(pose_arr) - 1}]: got {idx[0]}…{idx[-1]}")
    if not np.all(np.isfinite(pose_arr[idx])):
        raise InvalidArgumentError("poses at the checked rows must be finite")
    matcher = KissIcpMatcher(cfg)
    min_cosine = cfg.visibility_cosine if cfg.visible_faces else None
    clean = {int(k): clean_points(np.asarray(points[k], dtype=np.float64), cfg.min_range,
                                  cfg.max_range) for k in idx}
    out_t: list[float] = []
    out_r: list[float] = []
    out_res: list[float] = []
    out_chi: list[float] = []
    for a, b in itertools.pairwise(idx.tolist()):
        src, tgt_pts = clean[b], clean[a]
        if len(src) < cfg.min_points or len(tgt_pts) < cfg.min_points:
            for column in (out_t, out_r, out_res, out_chi):
                column.append(np.nan)
            continue
        target = combine_targets([(np.zeros(3), matcher.prepare(tgt_pts))])
        rel = between(pose_arr[a], pose_arr[b])
        rng = np.hypot(src[:, 0], src[:, 1])
        # Both scans see a wall with the range noise of the source point's range: √2 σ(r).
        sigma = np.sqrt(2.0 * (cfg.range_sigma_floor**2 + (cfg.range_sigma_fraction * rng) ** 2))
        kw = {"max_correspondence": cfg.max_correspondence,
              "inlier_distance": cfg.inlier_distance, "sigma": sigma, "min_cosine": min_cosine}
        start = point_to_line_refine(src, target, rel, iterations=0, **kw)
        fit = point_to_line_refine(src, target, rel, iterations=REFINE_ITERATIONS, **kw)
        if fit.n_inliers < max(3, cfg.min_points // 2) or not np.all(np.isfinite(fit.pose)):
            for column in (out_t, out_r, out_res, out_chi):
                column.append(np.nan)
            continue
        d = between(rel, fit.pose)
        out_t.append(float(np.hypot(d[0], d[1])))
        out_r.append(abs(float(d[2])))
        out_res.append(start.rmse)
        out_chi.append(float(d @ fit.hessian @ d))
    return PairCorrections(np.column_stack([idx[:-1], idx[1:]]), np.asarray(out_t),
                           np.asarray(out_r), np.asarray(out_res), np.asarray(out_chi))

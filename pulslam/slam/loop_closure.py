"""Loop-closure candidates among older keyframes and their verification by scan matching.

A candidate is an older keyframe ``j`` (at least ``min_separation`` keyframes before the
current one, ``c``) that is near the current estimate in two senses:

* Euclidean: ``‖p_j − p_c‖ ≤ search_radius`` (world frame, metres), and
* Mahalanobis: ``dᵀ (R Σ_c,xy Rᵀ + σ_o² I)⁻¹ d ≤ mahalanobis_gate`` with ``d = p_j − p_c``,
  ``Σ_c`` the current keyframe's marginal covariance (local frame, rotated by its heading
  ``R``) and ``σ_o = search_radius / 3`` the spread of poses whose scans still overlap. A
  confident estimate thus searches about a scan's overlap radius, an uncertain one further.

Candidates passing the gate are ranked by Mahalanobis distance (``prefer="nearest"``, the
default: near closures are verified most reliably by noisy scans) or oldest first
(``prefer="oldest"``: the longest loop). Verification matches the current scan to
the candidate's local map starting from the predicted relative pose and accepts a closure
when the match converged with fitness ≥ ``min_fitness``, RMSE ≤ ``max_rmse`` and the
correction to the prediction is ≤ ``max_correction`` metres. Accepted closures enter the pose
graph with a robust (Cauchy by default) noise model, so a wrong one that passes has bounded
influence.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pulslam.slam.config import LoopClosureConfig
from pulslam.slam.matching import MatchResult
from pulslam.types import FloatArray, Pose, between


@dataclass(frozen=True)
class Candidate:
    """An older keyframe worth verifying.

    Attributes:
        index: keyframe index ``j``.
        distance: Euclidean distance to the current estimate, m.
        mahalanobis: squared Mahalanobis distance of the gate.
    """

    index: int
    distance: float
    mahalanobis: float


@dataclass(frozen=True)
class Verdict:
    """Verification of one candidate.

    Attributes:
        accepted: whether the closure passes all checks.
        reason: ``"ok"`` or the first failed check (``"match_failed"``, ``"fitness"``,
            ``"rmse"``, ``"correction"``).
        correction: translation between the predicted and the matched relative pose, m.
    """

    accepted: bool
    reason: str
    correction: float


class LoopClosureDetector:
    """Candidate search and verification (no state besides the settings).

    Args:
        config: thresholds; see :class:`pulslam.slam.config.LoopClosureConfig`.
    """

    def __init__(self, config: LoopClosureConfig | None = None) -> None:
        self.config = config or LoopClosureConfig()

    def candidates(
        self, current: int, current_pose: Pose, current_cov: FloatArray, poses: FloatArray,
        eligible: FloatArray | None = None,
    ) -> list[Candidate]:
        """Older keyframes near ``current_pose``, best first (at most ``max_candidates``).

        "Best" is the oldest or the nearest in Mahalanobis distance (``config.prefer``).

        Args:
            current: index ``c`` of the current keyframe.
            current_pose: ``(3,)`` its world pose estimate.
            current_cov: ``(3, 3)`` its marginal covariance (local frame).
            poses: ``(K, 3)`` world pose estimates of keyframes ``0 … K−1`` (K ≥ c).
            eligible: optional ``(K,) bool`` mask of keyframes that may be candidates (e.g.
                those with a usable scan).
        """
        cfg = self.config
        last = current - cfg.min_separation
        if last < 0:
            return []
        older = poses[: last + 1, :2]
        d = older - current_pose[:2]
        dist = np.hypot(d[:, 0], d[:, 1])
        near = dist <= cfg.search_radius
        if eligible is not None:
            near &= eligible[: last + 1]
        if not np.any(near):
            return []
        idx = np.flatnonzero(near)
        c, s = np.cos(current_pose[2]), np.sin(current_pose[2])
        rot = np.array([[c, -s], [s, c]])
        sigma_o = cfg.search_radius / 3.0
        gate = rot @ current_cov[:2, :2] @ rot.T + sigma_o**2 * np.eye(2)
        info = np.linalg.inv(gate)
        dd = d[idx]
        m2 = np.einsum("ni,ij,nj->n", dd, info, dd)
        ok = m2 <= cfg.mahalanobis_gate
        idx, m2 = idx[ok], m2[ok]
        if cfg.prefer == "oldest":
            order = np.arange(len(idx))[: cfg.max_candidates]  # idx is ascending
        else:
            order = np.argsort(m2, kind="stable")[: cfg.max_candidates]
        return [Candidate(int(idx[k]), float(dist[idx[k]]), float(m2[k])) for k in order]

    def verify(self, result: MatchResult, predicted: Pose) -> Verdict:
        """Accept or reject a match of the current scan to a candidate's map.

        Args:
            result: the match (relative pose of the current keyframe in the candidate's frame).
            predicted: ``(3,)`` the relative pose the current estimates predict.
        """
        cfg = self.config
        corr = between(predicted, result.delta)
        correction = float(np.hypot(corr[0], corr[1]))
        if result.status in ("too_few_points", "diverged"):
            return Verdict(False, "match_failed", correction)
        if result.fitness < cfg.min_fitness:
            return Verdict(False, "fitness", correction)
        if result.rmse > cfg.max_rmse:
            return Verdict(False, "rmse", correction)
        if correction > cfg.max_correction:
            return Verdict(False, "correction", correction)
        return Verdict(True, "ok", correction)

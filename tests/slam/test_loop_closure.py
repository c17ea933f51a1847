"""Loop-closure candidate gating and verification."""

from __future__ import annotations

import numpy as np
from _slam_scans import cast, room

from pulslam.slam.config import LoopClosureConfig
from pulslam.slam.loop_closure import LoopClosureDetector
from pulslam.slam.matching import KissIcpMatcher, MatchResult
from pulslam.types import between, compose


def _poses(n: int) -> np.ndarray:
    """Keyframes on a line far away from the origin, plus the tested ones filled in later."""
    p = np.zeros((n, 3))
    p[:, 0] = 100.0 + np.arange(n)
    return p


def test_candidates_respect_radius_separation_and_mask() -> None:
    det = LoopClosureDetector(LoopClosureConfig(search_radius=3.0, min_separation=5,
                                                max_candidates=3))
    poses = _poses(30)
    poses[2, :2] = (0.5, 0.0)  # near and old → candidate
    poses[4, :2] = (1.5, 0.5)  # near and old → candidate, farther
    poses[10, :2] = (5.0, 0.0)  # old but out of the radius
    poses[27, :2] = (0.2, 0.0)  # near but too recent (27 > 29 − 5)
    current = np.zeros(3)
    cov = np.diag([1e-4, 1e-4, 1e-5])
    cands = det.candidates(29, current, cov, poses)
    assert [c.index for c in cands] == [2, 4]
    assert cands[0].distance == 0.5
    # σ_o = radius/3 = 1 m dominates the tiny covariance: m² ≈ d².
    assert abs(cands[0].mahalanobis - 0.25) < 1e-3
    eligible = np.ones(30, dtype=bool)
    eligible[2] = False
    assert [c.index for c in det.candidates(29, current, cov, poses, eligible)] == [4]
    assert det.candidates(3, current, cov, poses) == []


def test_mahalanobis_gate_follows_the_uncertain_axis() -> None:
    det = LoopClosureDetector(LoopClosureConfig(search_radius=3.0, mahalanobis_gate=4.0,
                                                min_separation=1, max_candidates=5))
    poses = _poses(10)
    poses[0, :2] = (2.9, 0.0)  # along the robot's x axis
    poses[1, :2] = (0.0, 2.9)  # along its y axis
    cov = np.diag([9.0, 1e-4, 1e-4])  # local frame: very uncertain along x
    heading0 = det.candidates(9, np.zeros(3), cov, poses)
    assert [c.index for c in heading0] == [0]
    # Turn the robot by 90°: its x axis now points along world y.
    heading90 = det.candidates(9, np.array([0.0, 0.0, np.pi / 2]), cov, poses)
    assert [c.index for c in heading90] == [1]


def test_verify_accepts_a_true_match_and_rejects_bad_ones() -> None:
    det = LoopClosureDetector(LoopClosureConfig())
    a = np.array([3.0, 2.0, 0.2])
    b = compose(a, np.array([0.4, -0.3, 0.3]))
    predicted = between(a, b) + np.array([0.1, 0.08, -0.05])  # drifted prediction
    result = KissIcpMatcher().match(cast(room(), b).points(), cast(room(), a).points(),
                                    predicted)
    verdict = det.verify(result, predicted)
    assert verdict.accepted and verdict.reason == "ok"
    assert 0.05 < verdict.correction < 0.2

    def fake(fitness: float, rmse: float, delta: np.ndarray, status: str = "ok") -> MatchResult:
        return MatchResult(delta=delta, covariance=np.eye(3) * 1e-4, fitness=fitness,
                           rmse=rmse, n_inliers=100, converged=status == "ok", status=status)

    p = np.zeros(3)
    assert det.verify(fake(0.1, 0.01, p), p).reason == "fitness"
    assert det.verify(fake(0.9, 0.5, p), p).reason == "rmse"
    assert det.verify(fake(0.9, 0.01, np.array([2.0, 0.0, 0.0])), p).reason == "correction"
    assert det.verify(fake(0.0, np.inf, p, "diverged"), p).reason == "match_failed"

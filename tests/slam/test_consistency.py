"""NEES of poses and pose-graph factors, computed by hand on tiny cases."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import chi2

from pulslam.errors import InvalidArgumentError
from pulslam.slam.consistency import CHI2_95_3DOF, factor_nees, nees_stats, pose_nees
from pulslam.slam.pose_graph import Edge


def test_pose_nees_in_the_estimates_local_frame() -> None:
    # Estimate at (1, 2, π/2); the truth 0.1 m ahead of it (local x) and 0.02 rad more.
    est = np.array([1.0, 2.0, math.pi / 2])
    truth = np.array([1.0, 2.1, math.pi / 2 + 0.02])
    cov = np.diag([0.05**2, 0.01**2, 0.01**2])
    # ξ = (0.1, 0, 0.02): (0.1/0.05)² + (0.02/0.01)² = 4 + 4.
    assert pose_nees(est, cov, truth) == pytest.approx(8.0, rel=1e-9)
    # Correlated covariance: ξᵀ Σ⁻¹ ξ with Σ = [[a, c], [c, b]] in (x, θ).
    cov2 = np.array([[4e-3, 0.0, 1e-4], [0.0, 1e-4, 0.0], [1e-4, 0.0, 1e-4]])
    x, t = 0.1, 0.02
    det = 4e-3 * 1e-4 - 1e-4**2
    by_hand = (1e-4 * x * x - 2 * 1e-4 * x * t + 4e-3 * t * t) / det
    assert pose_nees(est, cov2, truth) == pytest.approx(by_hand, rel=1e-9)


def test_pose_nees_refuses_a_bad_covariance() -> None:
    with pytest.raises(InvalidArgumentError, match="3×3"):
        pose_nees(np.zeros(3), np.eye(2), np.zeros(3))
    with pytest.raises(InvalidArgumentError, match="singular"):
        pose_nees(np.zeros(3), np.zeros((3, 3)), np.zeros(3))


def test_nees_stats() -> None:
    s = nees_stats([1.0, 2.0, 9.0, 12.0])
    assert s == {"n": 4, "mean": 6.0, "median": 5.5, "beyond_95": 0.5}
    assert abs(CHI2_95_3DOF - chi2.ppf(0.95, 3)) < 1e-9
    empty = nees_stats([])
    assert empty["n"] == 0 and math.isnan(empty["mean"])


def test_factor_nees_against_true_relative_poses() -> None:
    truth = np.array([[0.0, 0.0, 0.0], [9.0, 9.0, 0.0], [1.0, 0.0, math.pi / 2],
                      [1.0, 1.0, math.pi / 2]])
    rows = np.array([0, 2, 3])  # keyframe k's true pose is truth[rows[k]]
    info = np.diag([1 / 0.1**2, 1 / 0.1**2, 1 / 0.01**2])
    edges = [
        # true 0→1: (1, 0, π/2); measured 0.1 m short in x, which the measured frame
        # (turned by π/2) sees as −0.1 m in its y: NEES 1
        Edge(0, 1, np.array([0.9, 0.0, math.pi / 2]), info, "odometry"),
        # true 1→2: (1, 0, 0); measured 0.02 rad off: NEES 4
        Edge(1, 2, np.array([1.0, 0.0, -0.02]), info, "match"),
        # true 0→2: (1, 1, π/2); exact
        Edge(0, 2, np.array([1.0, 1.0, math.pi / 2]), info, "match"),
    ]
    out = factor_nees(edges, rows, truth)
    assert out["odometry"]["mean"] == pytest.approx(1.0, rel=1e-9)
    assert out["odometry"]["axis_mean"] == pytest.approx([0.0, 1.0, 0.0], abs=1e-9)
    assert out["match"]["n"] == 2
    assert out["match"]["mean"] == pytest.approx(2.0, rel=1e-9)
    assert out["match"]["axis_mean"] == pytest.approx([0.0, 0.0, 2.0], abs=1e-9)
    with pytest.raises(InvalidArgumentError, match="without a true pose"):
        factor_nees(edges, rows[:2], truth)

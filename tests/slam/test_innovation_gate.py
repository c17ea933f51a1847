"""The closure innovation gate: relative covariance from a joint marginal, and the χ² test."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pulslam.errors import InvalidArgumentError
from pulslam.slam.consistency import innovation_nis, relative_covariance
from pulslam.slam.pose_graph import PoseGraph


def _chain(factor_cov: np.ndarray, delta: np.ndarray, parallel: int = 1) -> PoseGraph:
    """x0 (tight prior) joined to x1 by ``parallel`` equal between factors."""
    g = PoseGraph()
    g.add_pose(0, np.zeros(3))
    g.add_prior(0, np.zeros(3), np.diag([1e-4, 1e-4, 1e-5]))
    g.add_pose(1, delta)
    for _ in range(parallel):
        g.add_between(0, 1, delta, factor_cov)
    g.update()
    return g


def test_relative_covariance_of_one_factor_is_that_factor() -> None:
    # Whatever the prior, x0⁻¹ x1's covariance is the factor's: the prior cancels.
    cov = np.array([[4e-3, 1e-3, 2e-4], [1e-3, 9e-3, -3e-4], [2e-4, -3e-4, 2.5e-3]])
    delta = np.array([1.0, 0.5, 0.7])
    g = _chain(cov, delta)
    rel = relative_covariance(g.estimate(0), g.estimate(1), g.pair_marginal_covariance(0, 1))
    np.testing.assert_allclose(rel, cov, atol=1e-9)


def test_two_parallel_factors_halve_the_relative_covariance() -> None:
    cov = np.diag([0.02, 0.01, 0.004])
    g = _chain(cov, np.array([2.0, -1.0, -1.2]), parallel=2)
    rel = relative_covariance(g.estimate(0), g.estimate(1), g.pair_marginal_covariance(0, 1))
    np.testing.assert_allclose(rel, cov / 2, atol=1e-9)


def test_relative_covariance_by_hand_for_a_pure_rotation_of_x0() -> None:
    # x0 uncertain in heading only (σ²), x1 = x0 ⊕ (1, 0, 0) rigidly (no own noise): turning x0
    # by ξθ moves r = x0⁻¹ x1 by −Ad(r⁻¹)(0, 0, ξθ) = −(y_r⁻¹ stuff): r⁻¹ = (−1, 0, 0), so
    # Ad(r⁻¹) = [[1, 0, 0], [0, 1, 1], [0, 0, 1]] and the relative error is (0, −ξθ, −ξθ) + ξ1.
    # With ξ1 = Ad(r⁻¹) ξ0 (rigid), the relative covariance is zero.
    s2 = 0.01
    ad = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 1.0], [0.0, 0.0, 1.0]])
    c0 = np.diag([0.0, 0.0, s2])
    joint = np.block([[c0, c0 @ ad.T], [ad @ c0, ad @ c0 @ ad.T]])
    rel = relative_covariance(np.zeros(3), np.array([1.0, 0.0, 0.0]), joint)
    np.testing.assert_allclose(rel, np.zeros((3, 3)), atol=1e-15)
    # Independent instead (x1 certain): the relative error is −Ad(r⁻¹) ξ0 = (0, −ξθ, −ξθ).
    joint_ind = np.zeros((6, 6))
    joint_ind[:3, :3] = c0
    rel_ind = relative_covariance(np.zeros(3), np.array([1.0, 0.0, 0.0]), joint_ind)
    np.testing.assert_allclose(rel_ind, s2 * np.array([[0, 0, 0], [0, 1, 1], [0, 1, 1.0]]),
                               atol=1e-15)


def test_innovation_nis_by_hand() -> None:
    # Predicted (0, 0, 0), measured 0.3 m ahead and 0.1 rad turned; S = diag(0.02, 0.02, 0.01).
    nis = innovation_nis(np.zeros(3), np.array([0.3, 0.0, 0.1]), np.diag([0.01, 0.01, 0.005]),
                         np.diag([0.01, 0.01, 0.005]))
    assert nis == pytest.approx(0.09 / 0.02 + 0.01 / 0.01, rel=1e-12)
    # In the predicted pose's local frame: predicted turned by π/2, the measurement 0.3 m
    # further along world y is 0.3 m along the predicted pose's x.
    nis_rot = innovation_nis(np.array([1.0, 1.0, math.pi / 2]),
                             np.array([1.0, 1.3, math.pi / 2]), np.diag([0.01, 0.04, 1.0]),
                             np.diag([0.01, 0.04, 1.0]))
    assert nis_rot == pytest.approx(0.09 / 0.02, rel=1e-9)


def test_bad_covariances_are_named() -> None:
    with pytest.raises(InvalidArgumentError, match="joint covariance"):
        relative_covariance(np.zeros(3), np.ones(3), np.eye(3))
    with pytest.raises(InvalidArgumentError, match="singular"):
        innovation_nis(np.zeros(3), np.ones(3), np.zeros((3, 3)), np.zeros((3, 3)))

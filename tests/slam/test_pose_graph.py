"""PoseGraph (GTSAM iSAM2 wrapper): exact recovery, marginals, log-det, failure handling."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest

from pulslam.errors import InvalidArgumentError, SlamError
from pulslam.slam.pose_graph import PoseGraph, key
from pulslam.types import between, compose

ODO_COV = np.diag([0.05**2, 0.03**2, 0.02**2])
LOOP_COV = np.diag([0.02**2, 0.02**2, 0.01**2])
PRIOR_COV = np.diag([1e-3**2, 1e-3**2, 1e-3**2])


def _square_loop(n_side: int = 4) -> np.ndarray:
    """True poses around a 4 m square, ``4 * n_side`` poses, heading along the path."""
    poses = [np.zeros(3)]
    step = np.array([1.0, 0.0, 0.0])
    turn = np.array([0.0, 0.0, np.pi / 2])
    for side in range(4):
        for k in range(n_side):
            last = poses[-1]
            nxt = compose(last, step)
            if k == n_side - 1 and side < 3:
                nxt = compose(nxt, turn)
            poses.append(nxt)
    return np.array(poses[:-1])  # the last would coincide with the first


def _build(poses: np.ndarray, rng: np.random.Generator) -> PoseGraph:
    graph = PoseGraph()
    graph.add_pose(0, poses[0])
    graph.add_prior(0, poses[0], PRIOR_COV)
    for i in range(1, len(poses)):
        guess = poses[i] + rng.normal(0, [0.2, 0.2, 0.1])
        graph.add_pose(i, guess)
        graph.add_between(i - 1, i, between(poses[i - 1], poses[i]), ODO_COV)
    graph.add_between(len(poses) - 1, 0, between(poses[-1], poses[0]), LOOP_COV, kind="loop")
    graph.update(extra_iterations=5)
    return graph


def _reference(poses: np.ndarray) -> tuple[gtsam.NonlinearFactorGraph, gtsam.Values]:
    """The same graph built with plain GTSAM and solved by Levenberg–Marquardt."""
    g = gtsam.NonlinearFactorGraph()
    v = gtsam.Values()
    g.add(gtsam.PriorFactorPose2(key(0), gtsam.Pose2(*poses[0]),
                                 gtsam.noiseModel.Gaussian.Covariance(PRIOR_COV)))
    for i in range(len(poses)):
        v.insert(key(i), gtsam.Pose2(*poses[i]))
    for i in range(1, len(poses)):
        g.add(gtsam.BetweenFactorPose2(key(i - 1), key(i), gtsam.Pose2(*between(poses[i - 1],
              poses[i])), gtsam.noiseModel.Gaussian.Covariance(ODO_COV)))
    loop = gtsam.Pose2(*between(poses[-1], poses[0]))
    g.add(gtsam.BetweenFactorPose2(key(len(poses) - 1), key(0), loop,
                                   gtsam.noiseModel.Gaussian.Covariance(LOOP_COV)))
    return g, gtsam.LevenbergMarquardtOptimizer(g, v).optimize()


def test_chain_with_loop_recovered_exactly() -> None:
    poses = _square_loop()
    graph = _build(poses, np.random.default_rng(0))
    est = graph.estimates()
    assert est.shape == poses.shape
    np.testing.assert_allclose(est[:, :2], poses[:, :2], atol=1e-6)
    dth = np.angle(np.exp(1j * (est[:, 2] - poses[:, 2])))
    np.testing.assert_allclose(dth, 0.0, atol=1e-6)
    assert graph.error() < 1e-10
    assert len(graph.edges) == len(poses)
    assert graph.edges[-1].kind == "loop"


def test_marginals_equal_gtsam_marginals() -> None:
    poses = _square_loop()
    graph = _build(poses, np.random.default_rng(1))
    g, values = _reference(poses)
    marginals = gtsam.Marginals(g, values)
    for i in (0, 3, 7, len(poses) - 1):
        np.testing.assert_allclose(graph.marginal_covariance(i),
                                   marginals.marginalCovariance(key(i)), rtol=1e-6, atol=1e-12)
    # The loop makes the far corner less uncertain than an open chain would: sanity on values.
    assert graph.marginal_covariance(8)[0, 0] > graph.marginal_covariance(1)[0, 0]
    joint = graph.joint_marginal_covariance([2, 5])
    ref = marginals.jointMarginalCovariance(gtsam.KeyVector([key(2), key(5)])).fullMatrix()
    np.testing.assert_allclose(joint, ref, rtol=1e-6, atol=1e-12)


def test_log_det_information_matches_dense_hessian() -> None:
    poses = _square_loop(3)
    graph = _build(poses, np.random.default_rng(2))
    g, values = _reference(poses)
    hessian = np.asarray(g.linearize(values).hessian()[0])
    sign, logdet = np.linalg.slogdet(hessian)
    assert sign > 0
    assert graph.log_det_information() == pytest.approx(logdet, rel=1e-9)
    # An extra independent measurement adds information: log det increases.
    before = graph.log_det_information()
    graph.add_between(0, 6, between(poses[0], poses[6]), LOOP_COV, kind="loop")
    graph.update()
    assert graph.log_det_information() > before


def test_robust_loop_closure_limits_an_outlier() -> None:
    poses = _square_loop()
    graph = PoseGraph()
    graph.add_pose(0, poses[0])
    graph.add_prior(0, poses[0], PRIOR_COV)
    for i in range(1, len(poses)):
        graph.add_pose(i, poses[i])
        graph.add_between(i - 1, i, between(poses[i - 1], poses[i]), ODO_COV)
    wrong = between(poses[-1], poses[0]) + np.array([2.0, -1.5, 0.8])
    graph.add_between(len(poses) - 1, 0, wrong, LOOP_COV, kind="loop", robust="cauchy")
    graph.update(extra_iterations=10)
    err = np.hypot(*(graph.estimates()[:, :2] - poses[:, :2]).T)
    # A Gaussian factor would drag the poses by metres; the Cauchy kernel keeps them close.
    assert err.max() < 0.1


def test_indeterminant_system_raises_and_graph_stays_usable() -> None:
    graph = PoseGraph()
    graph.add_pose(0, np.zeros(3))
    graph.add_prior(0, np.zeros(3), PRIOR_COV)
    graph.update()
    graph.add_pose(1, np.array([1.0, 0.0, 0.0]))
    graph.add_between(0, 1, np.array([1.0, 0.0, 0.0]), information=np.diag([1.0, 1.0, 0.0]))
    with pytest.raises(SlamError, match="iSAM2 update failed"):
        graph.update()
    assert graph.n_nodes == 1
    graph.add_pose(1, np.array([1.0, 0.0, 0.0]))
    graph.add_between(0, 1, np.array([1.0, 0.0, 0.0]), ODO_COV)
    graph.update()
    np.testing.assert_allclose(graph.estimate(1), [1.0, 0.0, 0.0], atol=1e-9)
    # The dropped factor left no trace: the marginal is prior + one odometry factor.
    np.testing.assert_allclose(np.diag(graph.marginal_covariance(1))[2],
                               PRIOR_COV[2, 2] + ODO_COV[2, 2], rtol=1e-6)


def test_bad_arguments_are_refused() -> None:
    graph = PoseGraph()
    with pytest.raises(InvalidArgumentError, match="consecutive"):
        graph.add_pose(3, np.zeros(3))
    graph.add_pose(0, np.zeros(3))
    with pytest.raises(InvalidArgumentError, match="positive definite"):
        graph.add_prior(0, np.zeros(3), np.diag([1.0, -1.0, 1.0]))
    with pytest.raises(InvalidArgumentError, match="finite"):
        graph.add_between(0, 1, np.array([np.nan, 0, 0]), ODO_COV)
    with pytest.raises(SlamError, match="empty"):
        PoseGraph().log_det_information()


def _chain_then_pull(graph: PoseGraph) -> tuple[np.ndarray, np.ndarray]:
    """Estimates of a 30-pose chain in ``graph`` before and after a prior that pulls its last
    pose."""
    graph.add_pose(0, np.zeros(3))
    graph.add_prior(0, np.zeros(3), PRIOR_COV)
    step = np.array([1.0, 0.0, 0.0])
    for i in range(1, 30):
        graph.add_pose(i, step * i)
        graph.add_between(i - 1, i, step, ODO_COV)
    graph.update()
    before = graph.estimates()
    # The prior touches only the newest pose (the root of the Bayes tree), but the least-
    # squares solution moves every pose after x0 a little.
    graph.add_prior(29, np.array([29.3, 0.0, 0.0]), LOOP_COV)
    graph.update()
    return before, graph.estimates()


def test_wildfire_threshold_reaches_isam2() -> None:
    """A huge wildfire threshold stops back-substitution at the re-eliminated cliques."""
    before, exact = _chain_then_pull(PoseGraph(wildfire_threshold=1e-9))
    _, lazy = _chain_then_pull(PoseGraph(wildfire_threshold=1e9))
    moved = np.abs(exact - before).max(axis=1)
    assert moved[29] > 0.1 and np.all(moved[1:29] > 1e-4)
    stale = np.abs(lazy - before).max(axis=1)
    assert stale[29] == pytest.approx(moved[29])  # re-eliminated: solved
    assert np.count_nonzero(stale[1:29] == 0.0) > 20  # back-substitution stopped


def test_large_graph_switches_thresholds_once_it_holds_enough_nodes() -> None:
    """``large_graph_nodes``: a batch re-solve with the large-graph thresholds, kept after."""
    graph = PoseGraph(large_graph_nodes=20, large_thresholds=(0.05, 1e9))
    graph.add_pose(0, np.zeros(3))
    graph.add_prior(0, np.zeros(3), PRIOR_COV)
    graph.update()
    for i in range(1, 19):
        graph.add_pose(i, np.array([1.0 * i, 0.0, 0.0]))
        graph.add_between(i - 1, i, np.array([1.0, 0.0, 0.0]), ODO_COV)
        graph.update()
    assert not graph.large  # 19 nodes
    graph.add_pose(19, np.array([19.0, 0.0, 0.0]))
    graph.add_between(18, 19, np.array([1.0, 0.0, 0.0]), ODO_COV)
    graph.update()
    assert graph.large
    np.testing.assert_allclose(graph.estimates()[:, 0], np.arange(20.0), atol=1e-9)
    # The (huge) large-graph wildfire threshold now stops back-substitution as above.
    exact_before, exact = _chain_then_pull(PoseGraph(wildfire_threshold=1e-9))
    _, lazy = _chain_then_pull(PoseGraph(large_graph_nodes=20, large_thresholds=(0.05, 1e9)))
    stale = np.abs(lazy - exact_before).max(axis=1)
    assert np.abs(exact - exact_before).max(axis=1)[1:29].min() > 1e-4
    assert np.count_nonzero(stale[1:29] == 0.0) > 20
    # Off (0): never switches.
    assert not PoseGraph(large_graph_nodes=0).large

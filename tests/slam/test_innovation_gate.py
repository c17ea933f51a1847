"""The closure innovation gate: relative covariance from a joint marginal, and the χ² test."""

from __future__ import annotations

import math
from typing import Any, cast

import numpy as np
import pytest

from pulslam.errors import InvalidArgumentError
from pulslam.sims.drive import scripted_drive
from pulslam.slam.config import SlamConfig
from pulslam.slam.consistency import innovation_nis, relative_covariance
from pulslam.slam.gtsam_backend import GtsamBackend
from pulslam.slam.pose_graph import PoseGraph
from pulslam.slam.uncertainty import se2_adjoint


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


def test_relative_covariance_by_hand_for_a_heading_error_of_x0() -> None:
    # x0 uncertain in heading only (variance s2); r = x0⁻¹ x1 = (1, 0, 0), r⁻¹ = (−1, 0, 0),
    # Ad(r⁻¹) = [[1, 0, 0], [0, 1, 1], [0, 0, 1]]: turning x0 by ξθ moves r by (0, −ξθ, −ξθ).
    s2 = 0.01
    ad = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 1.0], [0.0, 0.0, 1.0]])
    c0 = np.diag([0.0, 0.0, s2])
    one = np.array([1.0, 0.0, 0.0])
    # x1 rigidly attached to x0 (ξ1 = Ad(r⁻¹) ξ0): the relative pose is certain.
    rigid = np.block([[c0, c0 @ ad.T], [ad @ c0, ad @ c0 @ ad.T]])
    np.testing.assert_allclose(relative_covariance(np.zeros(3), one, rigid), np.zeros((3, 3)),
                               atol=1e-15)
    # x1 certain instead: the relative error is (0, −ξθ, −ξθ).
    free = np.zeros((6, 6))
    free[:3, :3] = c0
    np.testing.assert_allclose(relative_covariance(np.zeros(3), one, free),
                               s2 * np.array([[0, 0, 0], [0, 1, 1], [0, 1, 1.0]]), atol=1e-15)


def test_pair_marginal_follows_the_order_asked() -> None:
    cov = np.diag([0.04, 0.01, 0.0025])
    g = _chain(cov, np.array([1.0, 0.0, 0.5]))
    forward, backward = g.pair_marginal_covariance(0, 1), g.pair_marginal_covariance(1, 0)
    np.testing.assert_allclose(backward[:3, :3], forward[3:, 3:], atol=1e-12)
    np.testing.assert_allclose(backward[:3, 3:], forward[3:, :3], atol=1e-12)
    # x1⁻¹ x0's covariance is the factor's seen from x1: Ad(δ) Σ Ad(δ)ᵀ.
    rel = relative_covariance(g.estimate(1), g.estimate(0), backward)
    ad = se2_adjoint(np.array([1.0, 0.0, 0.5]))
    np.testing.assert_allclose(rel, ad @ cov @ ad.T, atol=1e-9)


def test_a_refused_closure_refuses_its_run() -> None:
    b = GtsamBackend()  # closure_spacing 1 m
    assert not b._in_contradicted_run(5.0)  # nothing refused yet
    b._contradicted = [9.0, 10.2]
    assert b._in_contradicted_run(10.9)  # 10.2 is 0.7 m back
    assert not b._in_contradicted_run(11.3)  # both > 1 m back: the run has ended
    assert b._contradicted == []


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


def _records(b: GtsamBackend) -> list[dict[str, Any]]:
    return cast(list[dict[str, Any]], b.closure_records()["records"])


def _gated_drive(gate: float, steps: int = 500, **pose_graph: object) -> tuple[
        GtsamBackend, list[dict[str, Any]], float]:
    """The scripted env4 drive with ``innovation_gate`` = ``gate``: backend, gated records
    that carry a NIS, and the ATE (m)."""
    start, sim_steps = scripted_drive("env4", 500, 0)
    base = SlamConfig()
    config = base.model_copy(update={
        "loop_closure": base.loop_closure.model_copy(update={"innovation_gate": gate}),
        "pose_graph": base.pose_graph.model_copy(update=pose_graph)})
    b = GtsamBackend(config)
    b.reset(start.true_pose)
    for st in sim_steps[:steps]:
        b.update(st.scan, st.odometry)
    recs = [r for r in _records(b) if r["source"] == "gate" and "nis" in r]
    truth = np.array([start.true_pose] + [st.true_pose for st in sim_steps[:steps]])
    err = b.trajectory()[:, :2] - truth[:, :2]
    return b, recs, float(np.sqrt(np.mean(np.sum(err**2, axis=1))))


def test_gated_drive_keeps_its_closures_and_logs_their_chi_square() -> None:
    """Scripted env4 drive: every accepted gated closure passed the gate; accuracy holds."""
    _, recs, ate = _gated_drive(7.81)
    accepted = [r for r in recs if r["outcome"] == "accepted"]
    assert accepted and all(0.0 <= float(r["nis"]) <= 7.81 for r in accepted)
    assert all(r["reason"] == "innovation" for r in recs
               if r["outcome"] == "rejected" and float(r["nis"]) > 7.81)
    # Off (the default), nothing is computed or logged; the gate costs no accuracy here.
    off, recs_off, ate_off = _gated_drive(0.0)
    assert recs_off == []
    assert ate <= 1.1 * ate_off
    assert all("nis" not in r for r in _records(off))


def test_a_gate_nothing_passes_refuses_every_gated_closure() -> None:
    b, gated, _ = _gated_drive(1e-9, reuse_keyframes=False)
    # Every verified match is over the gate (none inside a run: the gate itself refuses it).
    assert gated and all(r["outcome"] == "rejected" and r["reason"] == "innovation"
                         and float(r["nis"]) > 0.0 for r in gated)
    assert not [r for r in _records(b) if r["source"] == "gate" and r["outcome"] == "accepted"]

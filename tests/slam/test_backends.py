"""Backends: protocol conformance of every registered backend, odometry and oracle values."""

from __future__ import annotations

import math

import gtsam
import numpy as np
import pytest
from _slam_scans import cast, room

from pulslam.errors import DuplicateNameError, InvalidArgumentError, SlamError, UnknownNameError
from pulslam.slam.backends import OdometryBackend, OracleBackend, propagate_covariance
from pulslam.slam.base import (
    SlamBackend,
    backend_names,
    check_backend,
    make_backend,
    register_backend,
)
from pulslam.slam.config import OracleBackendConfig, SlamConfig
from pulslam.slam.grid import OccupancyGrid
from pulslam.types import Odometry, Scan, compose

START = np.array([2.0, 1.5, 0.3])


def drive(
    n: int = 30, step: float = 0.05, turn: float = 0.03
) -> list[tuple[Scan, Odometry, np.ndarray]]:
    """Exact (scan, odometry, true pose) triples of a gentle arc through the hand-made room."""
    walls = room()
    q = np.diag([1e-4, 1e-4, 1e-4])
    pose = START.copy()
    out = []
    for k in range(n):
        delta = np.array([step, 0.0, turn])
        pose = compose(pose, delta)
        out.append((cast(walls, pose, time=0.1 * (k + 1)), Odometry(delta, q, 0.1 * (k + 1)), pose))
    return out


def empty_scan() -> Scan:
    return Scan(np.zeros(0), np.zeros(0))


def test_the_three_builtin_backends_are_registered() -> None:
    names = backend_names()
    assert {"gtsam", "odometry", "oracle"} <= set(names)
    assert names == sorted(names)


@pytest.mark.parametrize("name", backend_names())
def test_every_registered_backend_satisfies_the_protocol(name: str) -> None:
    backend = make_backend(name, SlamConfig(), rng=np.random.default_rng(0))
    assert isinstance(backend, SlamBackend)
    check_backend(backend, START, drive())  # raises SlamError listing any violation


def test_check_backend_reports_violations() -> None:
    class Broken(OdometryBackend):
        def d_optimality(self) -> float:
            return 1.0

    with pytest.raises(SlamError, match="d_optimality"):
        check_backend(Broken(), START, drive(3))


def test_registry_refuses_duplicates_and_lists_known_names() -> None:
    with pytest.raises(DuplicateNameError, match="odometry"):
        register_backend("odometry")(OdometryBackend)
    with pytest.raises(UnknownNameError, match=r"built in: .*odometry.*oracle"):
        make_backend("no-such-backend")


def test_dead_reckoning_pose_and_covariance_by_hand() -> None:
    s, a, b, c = 1e-6, 0.01, 0.02, 0.03
    cfg = SlamConfig.model_validate(
        {"odometry": {"initial_sigma_xy": 1e-3, "initial_sigma_theta": 1e-3}}
    )
    backend = OdometryBackend(cfg)
    backend.reset(np.zeros(3))
    q = np.diag([a, b, c])
    est = None
    for _ in range(2):
        est = backend.update(empty_scan(), Odometry(np.array([1.0, 0.0, 0.0]), q))
    assert est is not None
    np.testing.assert_allclose(est.pose, [2.0, 0.0, 0.0], atol=1e-15)
    # F = Ad((1,0,0)⁻¹) = [[1,0,0],[0,1,1],[0,0,1]]; Σ2 = F(FΣ0Fᵀ + Q)Fᵀ + Q.
    expected = s * np.array([[1, 0, 0], [0, 5, 2], [0, 2, 1]]) + np.array(
        [[2 * a, 0, 0], [0, 2 * b + c, c], [0, c, 2 * c]]
    )
    np.testing.assert_allclose(est.covariance, expected, rtol=1e-12, atol=1e-18)
    assert backend.d_optimality() == pytest.approx(np.linalg.det(expected) ** (1 / 3), rel=1e-12)
    # Three quarter turns of 1 m: (1,0,π/2) → (1,1,π) → (0,1,−π/2).
    backend.reset(np.zeros(3))
    for _ in range(3):
        est = backend.update(empty_scan(), Odometry(np.array([1.0, 0.0, math.pi / 2]), q))
    np.testing.assert_allclose(est.pose, [0.0, 1.0, -math.pi / 2], atol=1e-12)
    np.testing.assert_allclose(
        backend.trajectory(),
        [[0, 0, 0], [1, 0, math.pi / 2], [1, 1, math.pi], [0, 1, -math.pi / 2]],
        atol=1e-12,
    )


def test_dead_reckoning_covariance_equals_gtsam_chain_marginal() -> None:
    rng = np.random.default_rng(1)
    backend = OdometryBackend()
    p0 = np.array([1.0, 2.0, 0.3])
    backend.reset(p0)
    graph, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
    prior = np.diag([1e-6, 1e-6, 1e-6])  # the default initial σ = 1 mm, 1 mrad
    graph.add(
        gtsam.PriorFactorPose2(0, gtsam.Pose2(*p0), gtsam.noiseModel.Gaussian.Covariance(prior))
    )
    values.insert(0, gtsam.Pose2(*p0))
    current = gtsam.Pose2(*p0)
    for k in range(25):
        delta = np.array([0.3, 0.05, 0.2]) + rng.normal(0, 0.05, 3)
        m = rng.normal(size=(3, 3))
        q = m @ m.T * 1e-3 + 1e-4 * np.eye(3)
        est = backend.update(empty_scan(), Odometry(delta, q))
        u = gtsam.Pose2(*delta)
        graph.add(gtsam.BetweenFactorPose2(k, k + 1, u, gtsam.noiseModel.Gaussian.Covariance(q)))
        current = current.compose(u)
        values.insert(k + 1, current)
    marginal = gtsam.Marginals(graph, values).marginalCovariance(25)
    np.testing.assert_allclose(est.covariance, marginal, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(est.pose, [current.x(), current.y(), current.theta()], atol=1e-12)


def test_propagate_covariance_of_a_pure_rotation_keeps_position_variance() -> None:
    cov = np.diag([0.04, 0.01, 0.0])
    # Ad((0,0,π/2)⁻¹) rotates the local axes by −π/2: x and y variances swap.
    out = propagate_covariance(cov, np.array([0.0, 0.0, math.pi / 2]), np.zeros((3, 3)))
    np.testing.assert_allclose(out, np.diag([0.01, 0.04, 0.0]), atol=1e-15)


def test_invalid_odometry_is_replaced_by_an_inflated_no_motion() -> None:
    backend = OdometryBackend()
    backend.reset(np.zeros(3))
    q = np.diag([1e-4, 2e-4, 3e-4])
    good = backend.update(empty_scan(), Odometry(np.array([0.1, 0.0, 0.0]), q))
    assert not good.degraded and good.status == "ok"
    bad = backend.update(empty_scan(), Odometry(np.array([np.nan, 0.0, 0.0]), q))
    assert bad.degraded and bad.status == "odometry_invalid"
    np.testing.assert_array_equal(bad.pose, good.pose)
    np.testing.assert_allclose(bad.covariance, good.covariance + 10.0 * q, rtol=1e-12)
    bad_cov = backend.update(empty_scan(), Odometry(np.array([0.1, 0.0, 0.0]), -q))
    assert bad_cov.degraded


def test_oracle_reports_the_true_pose_and_a_constant_covariance() -> None:
    backend = OracleBackend()
    backend.reset(START)
    steps = drive(5)
    for scan, odom, truth in steps:
        est = backend.update(scan, odom, truth)
        np.testing.assert_array_equal(est.pose, truth)
        np.testing.assert_array_equal(est.covariance, np.diag([1e-4, 1e-4, 1e-4]))
        assert backend.d_optimality() == pytest.approx(1e-4, rel=1e-12)  # (σ_xy⁴σ_θ²)^(1/3)
    with pytest.raises(InvalidArgumentError, match="true pose"):
        backend.update(*steps[0][:2])


def test_oracle_odometry_covariance_mode_matches_dead_reckoning() -> None:
    oracle = OracleBackend(SlamConfig(oracle=OracleBackendConfig(covariance="odometry")))
    odometry = OdometryBackend()
    oracle.reset(START)
    odometry.reset(START)
    for scan, odom, truth in drive(5):
        a = oracle.update(scan, odom, truth + np.array([0.01, 0.0, 0.0]))
        b = odometry.update(scan, odom)
        np.testing.assert_array_equal(a.covariance, b.covariance)
        np.testing.assert_allclose(a.pose, b.pose + np.array([0.01, 0.0, 0.0]), atol=1e-12)


def test_backends_build_the_same_grid_from_the_same_poses() -> None:
    steps = drive(20)
    oracle, odometry = OracleBackend(), OdometryBackend()
    oracle.reset(START, scan=cast(room(), START))
    odometry.reset(START, scan=cast(room(), START))
    reference = OccupancyGrid.from_config(SlamConfig().grid, START[:2])
    reference.integrate(cast(room(), START), START)
    areas = []
    for scan, odom, truth in steps:
        areas.append(oracle.update(scan, odom, truth).extras["new_area"])
        odometry.update(scan, odom)  # exact odometry: the same poses, composed the same way
        reference.integrate(scan, truth)
    np.testing.assert_array_equal(oracle.grid.log_odds, reference.log_odds)
    np.testing.assert_array_equal(odometry.grid.log_odds, reference.log_odds)
    assert oracle.grid.known_area == pytest.approx(reference.known_area)
    assert oracle.estimate.extras["known_area"] == pytest.approx(reference.known_area)
    # new_area of every update adds up to what the map knows beyond the first scan.
    first = OccupancyGrid.from_config(SlamConfig().grid, START[:2])
    first.integrate(cast(room(), START), START)
    assert sum(areas) == pytest.approx(reference.known_area - first.known_area)


def test_reset_starts_over_and_update_needs_reset() -> None:
    backend = OdometryBackend()
    with pytest.raises(SlamError, match="before reset"):
        backend.update(empty_scan(), Odometry(np.zeros(3)))
    backend.reset(START)
    for scan, odom, _ in drive(3):
        backend.update(scan, odom)
    assert backend.trajectory().shape == (4, 3) and backend.grid.known_area > 0
    est = backend.reset(np.array([0.0, 0.0, 4.0]))  # θ is wrapped
    assert est.pose[2] == pytest.approx(4.0 - 2 * math.pi)
    assert backend.trajectory().shape == (1, 3) and backend.grid.known_area == 0.0
    np.testing.assert_allclose(backend.grid.origin, [-10.0, -10.0])  # centred on the new pose
    with pytest.raises(InvalidArgumentError, match="reset pose"):
        backend.reset(np.array([np.nan, 0.0, 0.0]))


def test_long_trajectory_keeps_every_pose() -> None:
    backend = OdometryBackend()
    backend.reset(np.zeros(3))
    q = np.diag([1e-6, 1e-6, 1e-6])
    for _ in range(2500):
        backend.update(empty_scan(), Odometry(np.array([0.01, 0.0, 0.0]), q))
    traj = backend.trajectory()
    assert traj.shape == (2501, 3)
    np.testing.assert_allclose(traj[:, 0], 0.01 * np.arange(2501), atol=1e-9)


def test_rebuild_grid_reintegrates_at_new_poses() -> None:
    steps = drive(5)
    backend = OracleBackend()
    backend.reset(START)
    for scan, odom, truth in steps:
        backend.update(scan, odom, truth)
    shifted = np.array([t for _, _, t in steps]) + np.array([0.5, 0.0, 0.0])
    known = backend.rebuild_grid([s for s, _, _ in steps], shifted)
    reference = OccupancyGrid.from_config(SlamConfig().grid, START[:2])
    reference.integrate_many([s for s, _, _ in steps], shifted)
    np.testing.assert_array_equal(backend.grid.log_odds, reference.log_odds)
    assert known == pytest.approx(reference.known_area)


def test_seeded_runs_are_identical() -> None:
    def run() -> tuple[np.ndarray, np.ndarray]:
        backend = make_backend("odometry", rng=np.random.default_rng(5))
        backend.reset(START)
        for scan, odom, _ in drive(10):
            est = backend.update(scan, odom)
        return backend.trajectory(), est.covariance

    (t1, c1), (t2, c2) = run(), run()
    np.testing.assert_array_equal(t1, t2)
    np.testing.assert_array_equal(c1, c2)


def test_dead_reckoning_d_optimality_never_decreases_on_a_simulated_drive() -> None:
    # det Ad = 1 and Q ⪰ 0, so det Σ' ≥ det Σ: dead-reckoning uncertainty only grows.
    from pulslam.sims import Simulator, load_world

    sim = Simulator(load_world("env1"), seed=3)
    first = sim.reset()
    odometry, oracle = OdometryBackend(), OracleBackend()
    odometry.reset(first.true_pose, scan=first.scan)
    oracle.reset(first.true_pose, scan=first.scan)
    d_start = d_prev = odometry.d_optimality()
    assert d_start == pytest.approx(1e-6, rel=1e-9)  # (σ_xy⁴ σ_θ²)^(1/3), σ = 1e-3
    errors = []
    for k in range(60):
        step = sim.step(0.2, 0.3 if k < 30 else -0.3)
        est = odometry.update(step.scan, step.odometry)
        truth = oracle.update(step.scan, step.odometry, step.true_pose)
        assert not est.degraded
        assert odometry.d_optimality() >= d_prev * (1 - 1e-12)
        d_prev = odometry.d_optimality()
        errors.append(float(np.hypot(*(est.pose[:2] - truth.pose[:2]))))
    assert d_prev > 10 * d_start
    np.testing.assert_array_equal(oracle.trajectory()[-1], step.true_pose)
    assert max(errors) > 0.0  # the simulator's odometry is noisy: dead reckoning drifts


@pytest.mark.parametrize("name", ["odometry", "oracle"])
def test_bad_scans_only_affect_the_map(name: str) -> None:
    backend = make_backend(name)
    backend.reset(np.zeros(3))
    q = np.diag([1e-4, 1e-4, 1e-4])
    odom = Odometry(np.array([0.1, 0.0, 0.0]), q)
    angles = np.linspace(-math.pi, math.pi, 360, endpoint=False)
    bad = [
        Scan(np.full(360, np.nan), angles),  # all invalid: nothing mapped
        Scan(np.array([np.nan, 1.0, 0.01]), np.array([0.0, 0.0, 1.0])),  # one usable return
        Scan(np.zeros(0), np.zeros(0)),  # no beams
    ]
    new_areas = []
    for k, scan in enumerate(bad):
        est = backend.update(scan, odom, np.array([0.1 * (k + 1), 0.0, 0.0]))
        assert not est.degraded and est.status == "ok"
        new_areas.append(est.extras["new_area"])
    np.testing.assert_allclose(backend.trajectory()[:, 0], [0.0, 0.1, 0.2, 0.3], atol=1e-12)
    # One return 1 m ahead of x = 0.2: 20 free cells + 1 occupied (of 0.05 m), nothing else.
    assert new_areas == pytest.approx([0.0, 21 * 0.05**2, 0.0])
    with pytest.raises(InvalidArgumentError, match="ranges"):
        backend.update(Scan(np.ones(3), np.zeros(2)), odom, np.zeros(3))
    assert backend.trajectory().shape == (4, 3)  # the refused update changed nothing
    est = backend.update(bad[2], odom, np.array([0.4, 0.0, 0.0]))
    assert est.pose[0] == pytest.approx(0.4)

"""GTSAM failures: false indeterminant reports, genuine ones, and the escape path of update()."""

from __future__ import annotations

import itertools

import gtsam
import numpy as np
import pytest

from pulslam.errors import SlamError
from pulslam.sims import SimStep
from pulslam.sims.drive import scripted_drive
from pulslam.slam.gtsam_backend import GtsamBackend
from pulslam.slam.pose_graph import PoseGraph, key
from pulslam.types import between, compose

LOOSE_PRIOR = np.diag([1.0, 1.0, 1.0])  # metres of absolute uncertainty …
TIGHT_ODO = np.diag([1e-8, 1e-8, 1e-8])  # … and 0.1 mm between consecutive poses
STEP = np.array([0.3, 0.0, 0.05])


def _gtsam_indeterminant_error() -> RuntimeError:
    """The exception GTSAM's Python binding raises for an indeterminant system."""
    isam = gtsam.ISAM2()
    graph, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
    graph.add(gtsam.PriorFactorPose2(key(0), gtsam.Pose2(),
                                     gtsam.noiseModel.Isotropic.Sigma(3, 1e-3)))
    graph.add(gtsam.BetweenFactorPose2(key(0), key(1), gtsam.Pose2(1.0, 0.0, 0.0),
                                       gtsam.noiseModel.Gaussian.Information(
                                           np.diag([1.0, 1.0, 0.0]))))
    values.insert(key(0), gtsam.Pose2())
    values.insert(key(1), gtsam.Pose2(1.0, 0.0, 0.0))
    try:
        isam.update(graph, values)
    except RuntimeError as err:
        assert "Indeterminant" in str(err) or "Indeterminate" in str(err)
        return err
    raise AssertionError("GTSAM solved an indeterminant system")


def test_well_posed_but_ill_conditioned_chain_is_solved() -> None:
    """Root cause of the corridor crash, in three poses.

    Tight consecutive constraints on poses metres uncertain in absolute terms make the
    iSAM2 root clique's Hessian ill-conditioned (≈ 1e8); GTSAM 4.3's Cholesky calls that
    indeterminant. The graph is well-posed: the retry with QR must solve it.
    """
    raw = gtsam.ISAM2()
    graph, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
    graph.add(gtsam.PriorFactorPose2(key(0), gtsam.Pose2(),
                                     gtsam.noiseModel.Gaussian.Covariance(LOOSE_PRIOR)))
    graph.add(gtsam.BetweenFactorPose2(key(0), key(1), gtsam.Pose2(*STEP),
                                       gtsam.noiseModel.Gaussian.Covariance(TIGHT_ODO)))
    values.insert(key(0), gtsam.Pose2())
    values.insert(key(1), gtsam.Pose2(*STEP))
    with pytest.raises(RuntimeError, match="ndetermin"):
        raw.update(graph, values)  # plain Cholesky iSAM2: the false report

    pg = PoseGraph()
    pg.add_pose(0, np.zeros(3))
    pg.add_prior(0, np.zeros(3), LOOSE_PRIOR)
    pg.update()
    pose = np.zeros(3)
    for i in (1, 2):
        pose = compose(pose, STEP)
        pg.add_pose(i, pose)
        pg.add_between(i - 1, i, STEP, TIGHT_ODO)
        pg.update()
    assert pg.factorization == "QR"
    np.testing.assert_allclose(pg.estimate(2), pose, atol=1e-9)
    cov = pg.marginal_covariance(2)
    assert np.all(np.isfinite(cov)) and 0.9 < cov[2, 2] < 1.1  # the prior's, plus a bit

    # QR does not flag singular systems itself; a genuine one must still be refused.
    pg.add_pose(3, compose(pose, STEP))
    pg.add_between(2, 3, STEP, information=np.diag([1e4, 1e4, 0.0]))
    with pytest.raises(SlamError, match="iSAM2 update failed"):
        pg.update()
    assert pg.n_nodes == 3 and not pg.broken


@pytest.fixture(scope="module")
def drive() -> tuple[SimStep, list[SimStep]]:
    return scripted_drive("env4", 160, 0)


def test_update_never_lets_a_gtsam_error_escape(
    drive: tuple[SimStep, list[SimStep]], monkeypatch: pytest.MonkeyPatch
) -> None:
    """iSAM2 update, QR retry, rebuild and restart all raise: dead reckoning, then recovery."""
    start, steps = drive
    b = GtsamBackend()
    b.reset(start.true_pose, scan=start.scan)
    for st in steps[:40]:
        b.update(st.scan, st.odometry)
    err = _gtsam_indeterminant_error()

    def fail(*args: object, **kwargs: object) -> None:
        raise err

    monkeypatch.setattr(PoseGraph, "_submit", fail)
    lost = [b.update(st.scan, st.odometry) for st in steps[40:70]]
    assert b.pose_graph.broken
    first = next(k for k, e in enumerate(lost) if e.degraded)
    assert first < 10  # the first keyframe attempt fails
    dead = lost[first:]
    assert all(e.degraded and e.status == "optimizer_failed" and not e.is_keyframe
               for e in dead)
    # Dead reckoning: each update moves the estimate by exactly its odometry increment …
    for k in range(first + 1, len(lost)):
        np.testing.assert_allclose(between(lost[k - 1].pose, lost[k].pose),
                                   steps[40 + k].odometry.delta, atol=1e-9)
    # … and the uncertainty only grows.
    traces = [float(np.trace(e.covariance)) for e in dead]
    assert all(b2 >= a for a, b2 in itertools.pairwise(traces))
    assert np.allclose(b.trajectory()[-1], dead[-1].pose)

    monkeypatch.undo()
    kf_before = b.n_keyframes
    back = [b.update(st.scan, st.odometry) for st in steps[70:160]]
    assert back[0].is_keyframe and back[0].degraded  # the restart keyframe
    assert back[0].extras["graph_restarts"] == 1.0
    assert b.pose_graph.first_index == kf_before and not b.pose_graph.broken
    assert not back[-1].degraded and back[-1].status == "ok"
    assert b.n_keyframes > kf_before + 5
    traj = b.trajectory()
    assert traj.shape == (161, 3)
    truth = np.array([start.true_pose] + [st.true_pose for st in steps])
    err_xy = np.hypot(*(traj[:, :2] - truth[:, :2]).T)
    assert err_xy.max() < 0.15  # SLAM resumed from the dead-reckoned pose
    np.testing.assert_allclose(b.keyframe_poses(), b.pose_graph.estimates(), atol=1e-6)


def _chain(pg: PoseGraph, start: int, n: int) -> None:
    """Poses ``start+1 … start+n`` on a 0.3 m / 0.05 rad chain, one update each."""
    for i in range(start + 1, start + n + 1):
        pg.add_pose(i, compose(pg.estimate(i - 1), STEP))
        pg.add_between(i - 1, i, STEP, np.diag([1e-4, 1e-4, 1e-5]))
        pg.update()


def test_incremental_cholesky_failures_are_re_solved_in_batch_and_qr_is_left_again(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Fault injection: the incremental iSAM2 update raises GTSAM's indeterminant error."""
    from pulslam.slam import pose_graph as pgmod

    pg = PoseGraph()
    pg.add_pose(0, np.zeros(3))
    pg.add_prior(0, np.zeros(3), np.diag([1e-6, 1e-6, 1e-6]))
    pg.update()
    _chain(pg, 0, 5)
    incremental = pg._isam
    real_submit = PoseGraph._submit
    failures = {"left": 1}

    def flaky(self: PoseGraph, isam: gtsam.ISAM2, *args: object) -> None:
        if isam is self._isam and failures["left"] > 0:  # the incremental one, not a batch
            failures["left"] -= 1
            raise _gtsam_indeterminant_error()
        real_submit(self, isam, *args)

    monkeypatch.setattr(PoseGraph, "_submit", flaky)
    _chain(pg, 5, 1)  # first failure: a batch Cholesky re-solve takes over
    assert pg.factorization == "CHOLESKY" and pg.cholesky_rebuilds == 1
    assert pg._isam is not incremental
    failures["left"] = 1
    _chain(pg, 6, 1)  # again within CHOLESKY_RETRY_EVERY updates: QR
    assert pg.factorization == "QR"
    expected = np.zeros(3)
    for _ in range(7):
        expected = compose(expected, STEP)
    np.testing.assert_allclose(pg.estimate(7), expected, atol=1e-6)

    _chain(pg, 7, pgmod.CHOLESKY_RETRY_EVERY)  # QR for a while, then back to Cholesky
    assert pg.factorization == "CHOLESKY" and pg.cholesky_rebuilds == 2
    for _ in range(pgmod.CHOLESKY_RETRY_EVERY):
        expected = compose(expected, STEP)
    n = 7 + pgmod.CHOLESKY_RETRY_EVERY
    np.testing.assert_allclose(pg.estimate(n), expected, atol=1e-5)
    cov = pg.marginal_covariance(n)
    assert np.all(np.isfinite(cov)) and np.all(np.linalg.eigvalsh(cov) > 0)
    assert pg.n_nodes == n + 1

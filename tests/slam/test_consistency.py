"""NEES of poses and graph factors by hand on tiny cases; the overruling match's covariance."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import chi2

from pulslam.errors import InvalidArgumentError
from pulslam.sims import Simulator, load_world
from pulslam.sims.drive import ReactiveDriver
from pulslam.slam.config import SlamConfig
from pulslam.slam.consistency import CHI2_95_3DOF, factor_nees, nees_stats, pose_nees
from pulslam.slam.gtsam_backend import GtsamBackend
from pulslam.slam.gtsam_graph import overruled_match_covariance
from pulslam.slam.pose_graph import Edge
from pulslam.types import Odometry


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


def test_an_overruling_match_keeps_the_disagreement_in_its_covariance() -> None:
    cov = np.diag([1e-4, 4e-4, 1e-6])
    d = np.array([0.06, -0.02, 0.004])  # match − odometry prediction
    out = overruled_match_covariance(cov, d)
    assert out == pytest.approx(cov + 0.25 * np.outer(d, d), abs=1e-15)
    # Along d the variance grows by |d|²/4: a match that was the wrong one, off by d from the
    # truth (the odometry), has NEES at most 4 in that direction (the mixture bound).
    assert d @ np.linalg.solve(out, d) < 4.0
    assert d @ np.linalg.solve(cov, d) > 40.0  # without it: about 7σ
    # Perpendicular to d nothing changes.
    perp = np.array([0.02, 0.06, 0.0])
    assert perp @ out @ perp == pytest.approx(perp @ cov @ perp + 0.25 * (perp @ d) ** 2)


def _first_overruled_match_cov(keep: bool) -> np.ndarray:
    """Covariance of the first match factor that overrules slipping odometry (env4)."""
    base = SlamConfig()
    config = base.model_copy(update={"pose_graph": base.pose_graph.model_copy(
        update={"overrule_keeps_disagreement": keep})})
    sim = Simulator(load_world("env4"), seed=1)
    st = sim.reset()
    b = GtsamBackend(config)
    b.reset(st.true_pose, scan=st.scan)
    driver = ReactiveDriver()
    for k in range(100):
        st = sim.step(*driver.command(st.scan))
        odo = st.odometry
        if k >= 40:  # the encoders count twice the motion
            odo = Odometry(delta=2.0 * np.asarray(odo.delta), covariance=odo.covariance,
                           time=odo.time)
        e = b.update(st.scan, odo)
        if e.extras.get("odometry_overruled"):
            j = e.keyframe_id
            edge = next(x for x in b.pose_graph.edges if x.kind == "match" and x.j == j)
            return np.linalg.inv(edge.information)
    raise AssertionError("no match overruled the odometry")


def test_the_option_widens_only_the_overruling_match_along_the_disagreement() -> None:
    off = _first_overruled_match_cov(False)
    on = _first_overruled_match_cov(True)
    lam = np.linalg.eigvalsh(on - off)  # ¼ d dᵀ: rank one, positive semi-definite
    assert lam[:2] == pytest.approx([0.0, 0.0], abs=1e-9)
    # The encoders claimed twice a keyframe's 0.25 m: d is about 0.1–0.3 m long.
    assert 0.25 * 0.1**2 <= lam[2] <= 0.25 * 0.35**2

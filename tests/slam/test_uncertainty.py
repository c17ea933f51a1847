"""D/A/E-optimality against hand-computed matrices; whole-graph D-opt; frame helpers."""

from __future__ import annotations

import math

import gtsam
import numpy as np
import pytest

from pulslam.errors import InvalidArgumentError
from pulslam.slam.uncertainty import (
    a_optimality,
    d_optimality,
    e_optimality,
    graph_d_optimality,
    local_to_world_covariance,
    se2_adjoint,
)


def rot3(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_diagonal_matrix() -> None:
    cov = np.diag([1.0, 4.0, 16.0])
    assert d_optimality(cov) == pytest.approx(4.0, rel=1e-12)  # (1·4·16)^(1/3)
    assert a_optimality(cov) == pytest.approx(7.0, rel=1e-12)  # 21 / 3
    assert e_optimality(cov) == pytest.approx(16.0, rel=1e-12)


def test_full_2x2_matrix() -> None:
    cov = np.array([[2.0, 1.0], [1.0, 2.0]])  # eigenvalues 1 and 3
    assert d_optimality(cov) == pytest.approx(math.sqrt(3.0), rel=1e-12)
    assert a_optimality(cov) == pytest.approx(2.0, rel=1e-12)
    assert e_optimality(cov) == pytest.approx(3.0, rel=1e-12)


def test_full_3x3_matrix() -> None:
    # [[4,2,0],[2,4,0],[0,0,9]]: eigenvalues 2, 6, 9; det 108.
    cov = np.array([[4.0, 2.0, 0.0], [2.0, 4.0, 0.0], [0.0, 0.0, 9.0]])
    assert d_optimality(cov) == pytest.approx(108.0 ** (1 / 3), rel=1e-12)
    assert a_optimality(cov) == pytest.approx(17.0 / 3.0, rel=1e-12)
    assert e_optimality(cov) == pytest.approx(9.0, rel=1e-12)


def test_criteria_are_invariant_to_a_rotation_of_the_frame() -> None:
    cov = np.diag([0.04, 0.01, 0.0025])
    pose = np.array([3.0, -1.0, 0.7])
    world = local_to_world_covariance(pose, cov)
    np.testing.assert_allclose(world, rot3(0.7) @ cov @ rot3(0.7).T)
    assert world[0, 1] != 0.0  # really rotated
    for f in (d_optimality, a_optimality, e_optimality):
        assert f(world) == pytest.approx(f(cov), rel=1e-12)


def test_tiny_asymmetry_is_symmetrised() -> None:
    cov = np.diag([1.0, 4.0, 16.0])
    cov[0, 1] = 1e-12
    assert d_optimality(cov) == pytest.approx(4.0, rel=1e-9)


@pytest.mark.parametrize(
    ("cov", "message"),
    [
        (np.array([[1.0, np.nan], [np.nan, 1.0]]), "NaN"),
        (np.array([[1.0, 0.0], [0.0, np.inf]]), "NaN or inf"),
        (np.array([[1.0, 2.0], [2.0, 1.0]]), "not positive definite"),  # eigenvalues −1, 3
        (np.diag([1.0, 0.0, 1.0]), "not positive definite"),
        (np.array([[1.0, 0.5], [0.0, 1.0]]), "not symmetric"),
        (np.ones((2, 3)), "square"),
        (np.ones(3), "square"),
    ],
)
def test_invalid_matrices_raise(cov: np.ndarray, message: str) -> None:
    for f in (d_optimality, a_optimality, e_optimality):
        with pytest.raises(InvalidArgumentError, match=message):
            f(cov)


def test_graph_d_optimality_equals_d_optimality_of_the_joint_covariance() -> None:
    info = np.diag([4.0, 4.0, 4.0, 1.0, 1.0, 1.0])  # two poses
    log_det = float(np.linalg.slogdet(info)[1])
    assert graph_d_optimality(log_det, n_poses=2) == pytest.approx(0.5, rel=1e-12)
    rng = np.random.default_rng(3)
    a = rng.normal(size=(9, 9))
    info = a @ a.T + 9 * np.eye(9)
    got = graph_d_optimality(float(np.linalg.slogdet(info)[1]), n_poses=3, dim=3)
    assert got == pytest.approx(d_optimality(np.linalg.inv(info)), rel=1e-10)


def test_graph_d_optimality_rejects_bad_input() -> None:
    with pytest.raises(InvalidArgumentError, match="finite"):
        graph_d_optimality(math.nan, 3)
    with pytest.raises(InvalidArgumentError, match="n_poses"):
        graph_d_optimality(1.0, 0)


def test_se2_adjoint_matches_gtsam() -> None:
    for pose in ([0.0, 0.0, 0.0], [1.5, -2.0, 0.8], [-0.3, 0.7, -3.0]):
        np.testing.assert_allclose(
            se2_adjoint(np.array(pose)), gtsam.Pose2(*pose).AdjointMap(), atol=1e-15
        )


def test_is_spd() -> None:
    from pulslam.slam.uncertainty import is_spd

    assert is_spd(np.diag([1.0, 2.0, 3.0]))
    assert is_spd(np.array([[2.0, 1.0], [1.0, 2.0]]))
    assert not is_spd(np.array([[1.0, 2.0], [2.0, 1.0]]))
    assert not is_spd(np.diag([1.0, 0.0, 1.0]))
    assert not is_spd(np.diag([1.0, np.nan, 1.0]))
    assert not is_spd(np.array([[1.0, 0.5], [0.0, 1.0]]))
    assert not is_spd(np.ones(3))

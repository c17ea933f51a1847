"""Scan matching: known SE(2) offsets, geometry-shaped covariance, failure statuses."""

from __future__ import annotations

import numpy as np
import pytest
from _slam_scans import box, cast, corridor, room

from pulslam.errors import InvalidArgumentError
from pulslam.sims import Simulator, load_world
from pulslam.sims.config import LidarConfig, SimConfig
from pulslam.slam.config import MatcherConfig
from pulslam.slam.matching import (
    KissIcpMatcher,
    ScanMatcher,
    combine_targets,
    covariance_from_hessian,
    faces_viewpoint,
    make_matcher,
    matrix_to_pose,
    pose_to_matrix,
    prepare_line_target,
)
from pulslam.types import between, compose


def _angle_err(a: float, b: float) -> float:
    return abs(float(np.angle(np.exp(1j * (a - b)))))


@pytest.mark.parametrize("offset", [(0.15, -0.08, 0.06), (-0.1, 0.2, -0.12), (0.3, 0.0, 0.2)])
def test_recovers_known_offset_in_a_room(offset: tuple[float, float, float]) -> None:
    a = np.array([2.0, 4.0, 0.3])
    b = compose(a, np.array(offset))
    scan_a = cast(room(), a, range_max=6.0)
    scan_b = cast(room(), b, range_max=6.0)
    result = KissIcpMatcher().match(scan_b.points(), scan_a.points(), np.zeros(3))
    assert result.converged and result.status == "ok"
    assert np.hypot(*(result.delta[:2] - offset[:2])) < 0.01
    assert _angle_err(result.delta[2], offset[2]) < np.radians(0.5)
    assert result.fitness > 0.8
    assert result.rmse < 0.02


def test_recovers_offset_between_two_simulated_scans() -> None:
    """Two scans of the real simulator (exact ranges) 0.25 m / 10° apart in env4."""
    cfg = SimConfig(lidar=LidarConfig(noise="none"))
    sim = Simulator(load_world("env4"), cfg, seed=0)
    start = sim.reset()
    for _ in range(5):
        step = sim.step(0.2, 0.35)
    truth = between(start.true_pose, step.true_pose)
    assert np.hypot(truth[0], truth[1]) > 0.15
    # Start from the robot's odometry-free guess: zero motion.
    result = KissIcpMatcher().match(step.scan.points(), start.scan.points(), np.zeros(3))
    assert result.converged
    assert np.hypot(*(result.delta[:2] - truth[:2])) < 0.01
    assert _angle_err(result.delta[2], truth[2]) < np.radians(0.5)


def test_noisy_simulated_scans_stay_close() -> None:
    """With the default LDS-01-like noise (2.5 % of range) a 6-step offset is still found."""
    sim = Simulator(load_world("env4"), seed=3)
    start = sim.reset()
    for _ in range(6):
        step = sim.step(0.2, -0.2)
    truth = between(start.true_pose, step.true_pose)
    guess = truth + np.array([0.04, -0.03, 0.02])
    result = KissIcpMatcher().match(step.scan.points(), start.scan.points(), guess)
    assert result.converged
    assert np.hypot(*(result.delta[:2] - truth[:2])) < 0.02
    assert _angle_err(result.delta[2], truth[2]) < np.radians(1.0)
    # The covariance is consistent with that error (squared Mahalanobis below chi2_3 99.9 %).
    e = between(truth, result.delta)
    assert e @ np.linalg.solve(result.covariance, e) < 16.3


def test_corridor_covariance_is_largest_along_the_corridor() -> None:
    a = np.array([0.0, 1.0, 0.0])
    b = compose(a, np.array([0.1, 0.02, 0.02]))
    scan_a = cast(corridor(), a, range_max=3.5)
    scan_b = cast(corridor(), b, range_max=3.5)
    result = KissIcpMatcher().match(scan_b.points(), scan_a.points(), np.zeros(3))
    lam, vec = np.linalg.eigh(result.covariance[:2, :2])
    major = vec[:, -1]
    # The major axis lies along the corridor (x, in the frame of scan b: rotated by 0.02 rad).
    assert abs(major[0]) > 0.99
    assert lam[-1] > 100 * lam[0]
    # Across the corridor the match is precise.
    assert abs(result.delta[1] - 0.02) < 0.005


def test_room_covariance_is_small_and_positive_definite() -> None:
    a = np.array([5.0, 3.0, -0.4])
    b = compose(a, np.array([0.1, 0.05, 0.05]))
    result = KissIcpMatcher().match(cast(room(), b).points(), cast(room(), a).points(),
                                    np.zeros(3))
    np.linalg.cholesky(result.covariance)
    sd = np.sqrt(np.diag(result.covariance))
    assert np.all(sd[:2] >= 0.005 - 1e-12) and np.all(sd[:2] < 0.02)
    assert 0.002 - 1e-12 <= sd[2] < np.radians(1.0)


def test_too_few_points_and_poor_fits_are_reported() -> None:
    m = KissIcpMatcher()
    few = np.array([[1.0, 0.0], [0.0, 1.0], [np.nan, 2.0], [np.inf, 0.0]])
    scan = cast(room(), np.array([2.0, 2.0, 0.0])).points()
    r = m.match(few, scan, np.zeros(3))
    assert r.status == "too_few_points" and not r.converged
    np.testing.assert_array_equal(r.delta, np.zeros(3))
    # A target from elsewhere: random clutter cannot explain the room scan.
    rng = np.random.default_rng(0)
    clutter = rng.uniform(-3, 3, size=(300, 2))
    r = m.match(scan, clutter, np.zeros(3))
    assert not r.converged
    assert r.status in ("poor_fit", "diverged")
    with pytest.raises(InvalidArgumentError):
        m.match(scan, scan, np.array([np.nan, 0.0, 0.0]))


def test_helpers_and_factory() -> None:
    pose = np.array([1.0, -2.0, 0.7])
    np.testing.assert_allclose(matrix_to_pose(pose_to_matrix(pose)), pose)
    cov = covariance_from_hessian(np.diag([1e6, 0.0, 1e6]), 1e-4, scale=1.0, min_sigma_xy=0.0,
                                  min_sigma_theta=0.0, max_sigma=2.0)
    # The unconstrained direction gets the cap (2 m)², the others σ²/λ.
    np.testing.assert_allclose(np.diag(cov), [1e-10, 4.0, 1e-10], rtol=1e-9)
    assert isinstance(make_matcher(MatcherConfig()), ScanMatcher)
    with pytest.raises(InvalidArgumentError):
        KissIcpMatcher(MatcherConfig(min_range=5.0, max_range=2.0))


def test_open3d_missing_names_the_extra() -> None:
    try:
        import open3d  # noqa: F401
    except (ImportError, OSError):
        with pytest.raises(ImportError, match=r"pulslam\[open3d\]"):
            make_matcher(MatcherConfig(kind="open3d"))
    else:
        pytest.skip("open3d is installed")


@pytest.mark.open3d
def test_open3d_matcher_recovers_offset() -> None:
    pytest.importorskip("open3d")
    a = np.array([2.0, 4.0, 0.3])
    offset = np.array([0.1, -0.05, 0.04])
    b = compose(a, offset)
    m = make_matcher(MatcherConfig(kind="open3d"))
    r = m.match(cast(room(), b, range_max=6.0).points(), cast(room(), a, range_max=6.0).points(),
                np.zeros(3))
    assert r.converged
    assert np.hypot(*(r.delta[:2] - offset[:2])) < 0.02
    assert _angle_err(r.delta[2], offset[2]) < np.radians(1.0)
    np.linalg.cholesky(r.covariance)


def _thin_wall_with_door(thickness: float = 0.1) -> np.ndarray:
    """A 5 m × 6 m room split at x = 0 by a wall ``thickness`` thick with a 0.9 m door."""
    h = 0.5 * thickness
    wall = np.array([[-h, -3.0, -h, -0.45], [h, -3.0, h, -0.45], [-h, -0.45, h, -0.45],
                     [-h, 0.45, -h, 3.0], [h, 0.45, h, 3.0], [-h, 0.45, h, 0.45]])
    return np.vstack((box(-2.5, -3.0, 2.5, 3.0), wall))


def test_normals_point_to_the_side_the_scan_saw() -> None:
    # A wall at x = 1 seen from the origin: its normals point back to -x.
    pts = np.column_stack((np.full(20, 1.0), np.linspace(-0.5, 0.5, 20)))
    target = prepare_line_target(pts)
    assert target.oriented
    assert np.allclose(target.normals, [[-1.0, 0.0]] * len(target.points), atol=1e-9)
    assert np.allclose(target.all_normals, [[-1.0, 0.0]] * 20, atol=1e-9)
    # Seen from x = 2 the same points face +x; without a viewpoint they are not oriented.
    assert np.allclose(prepare_line_target(pts, viewpoint=(2.0, 0.0)).normals[:, 0], 1.0)
    plain = prepare_line_target(pts, viewpoint=None)
    assert not plain.oriented and not np.any(plain.all_normals)
    # Moving the target rotates its normals with it (a quarter turn: -x becomes -y).
    moved = combine_targets([(np.array([0.0, 0.0, np.pi / 2]), target)])
    assert moved.oriented
    assert np.allclose(moved.normals, [[0.0, -1.0]] * len(target.points), atol=1e-9)


def test_a_surface_faces_only_viewpoints_on_its_side() -> None:
    pts = np.array([[1.0, 0.0], [1.0, 0.0], [1.0, 0.0]])
    normals = np.array([[-1.0, 0.0], [-1.0, 0.0], [0.0, 0.0]])  # the last has no normal
    assert faces_viewpoint(pts, normals, np.array([0.0, 0.0]), -0.1).tolist() == [True] * 3
    assert faces_viewpoint(pts, normals, np.array([2.0, 0.0]), -0.1).tolist() == [False, False,
                                                                                  True]
    # Grazing: the viewpoint (1.05, 1) is 3° behind the surface plane: cos = -0.05 > -0.1.
    assert faces_viewpoint(pts[:1], normals[:1], np.array([1.05, 1.0]), -0.1).tolist() == [True]
    assert faces_viewpoint(pts[:1], normals[:1], np.array([1.05, 1.0]), 0.0).tolist() == [False]


def test_a_thin_wall_seen_from_both_sides_does_not_bias_the_match() -> None:
    """Through a door: the first scan sees the wall's east face, the second its west face.

    Point-to-point ICP pairs the two faces 0.1 m apart and pulls the pose towards them; with
    ``visible_faces`` a scan point only pairs with surfaces that face its own sensor.
    """
    world = _thin_wall_with_door()
    a = np.array([0.3, 0.0, np.pi])
    b = np.array([-0.3, 0.02, np.pi - 0.05])
    truth = between(a, b)
    scan_a, scan_b = cast(world, a), cast(world, b)
    errors = {}
    for visible in (False, True):
        m = KissIcpMatcher(MatcherConfig(visible_faces=visible))
        result = m.match(scan_b.points(), m.prepare(scan_a.points()), truth)
        assert result.converged
        errors[visible] = float(np.hypot(*between(result.delta, truth)[:2]))
    assert errors[False] > 0.02  # the faces' pull (about a third of the wall's thickness)
    assert errors[True] < 0.008

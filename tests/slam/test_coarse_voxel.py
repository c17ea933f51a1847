"""The coarse voxel stage: a guess whose heading is off still converges in a large hall."""

from __future__ import annotations

import numpy as np
import pytest
from _slam_scans import box, cast

from pulslam.slam.config import MatcherConfig
from pulslam.slam.matching import KissIcpMatcher
from pulslam.types import between, compose

ODOMETRY_COV = np.diag([0.05**2, 0.05**2, 0.04**2])
"""A guess as uncertain as a log's odometry over a 1 m, 0.5 rad step."""


def _hall() -> np.ndarray:
    """A 30 m × 20 m hall with a few pillars: most returns are 5–15 m away, as in a
    convention centre."""
    pillars = [box(x, y, x + 0.6, y + 0.6) for x, y in ((6, 5), (14, 12), (21, 6), (9, 15))]
    return np.vstack([box(0.0, 0.0, 30.0, 20.0), *pillars])


def _pair() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    a, b = np.array([12.0, 9.0, 0.3]), np.array([12.9, 9.3, 0.36])
    kw = {"n_beams": 181, "fov": np.pi, "range_max": 30.0}
    return (cast(_hall(), a, **kw).points(), cast(_hall(), b, **kw).points(), between(a, b))


@pytest.mark.parametrize("heading_off", [-0.05, 0.06, -0.07])
def test_a_heading_error_stays_without_the_coarse_stage_and_goes_with_it(
        heading_off: float) -> None:
    target, source, truth = _pair()
    guess = compose(truth, np.array([0.05, -0.04, heading_off]))
    fine = KissIcpMatcher(MatcherConfig(coarse_voxel=0.0)).match(source, target, guess,
                                                                 ODOMETRY_COV)
    coarse = KissIcpMatcher(MatcherConfig(coarse_voxel=1.0)).match(source, target, guess,
                                                                   ODOMETRY_COV)
    err_fine = abs(between(truth, fine.delta)[2])
    err_coarse = between(truth, coarse.delta)
    # KISS-ICP pairs a point only within the voxels next to it: walls 10 m away moved by
    # 0.3–0.5 m find no pairs, and the heading barely moves
    assert err_fine > 0.5 * abs(heading_off)
    # with the coarse heading: within the geometry's own spread (a guess 5 cm and 2 mrad
    # from the truth ends 5 mrad off too: far walls, 1° beams)
    assert abs(err_coarse[2]) < 0.008 and np.hypot(err_coarse[0], err_coarse[1]) < 0.03
    assert coarse.converged


def test_the_coarse_stage_keeps_a_good_guess() -> None:
    target, source, truth = _pair()
    guess = compose(truth, np.array([0.01, 0.0, 0.002]))
    a = KissIcpMatcher(MatcherConfig(coarse_voxel=0.0)).match(source, target, guess)
    b = KissIcpMatcher(MatcherConfig(coarse_voxel=1.0)).match(source, target, guess,
                                                              ODOMETRY_COV)
    for r in (a, b):
        e = between(truth, r.delta)
        assert abs(e[2]) < 0.006 and np.hypot(e[0], e[1]) < 0.03
    assert b.n_inliers >= a.n_inliers  # the better of the two starts is kept


def test_a_certain_guess_or_no_covariance_runs_the_fine_search_only() -> None:
    target, source, truth = _pair()
    guess = compose(truth, np.array([0.05, -0.04, -0.05]))
    fine = KissIcpMatcher(MatcherConfig(coarse_voxel=0.0)).match(source, target, guess)
    matcher = KissIcpMatcher(MatcherConfig(coarse_voxel=1.0))
    # 3 (1 mm + 10 m · 0.1 mrad) = 6 mm < voxel_size: the fine search reaches
    certain = matcher.match(source, target, guess, np.diag([1e-6, 1e-6, 1e-8]))
    for r in (certain, matcher.match(source, target, guess)):
        assert r.delta == pytest.approx(fine.delta, abs=1e-12)


def test_the_default_aligns_coarsely_first() -> None:
    assert MatcherConfig().coarse_voxel == 1.0 and MatcherConfig().coarse_heading_sigmas == 3.0


def test_a_coarse_turn_beyond_the_guess_bound_is_not_taken() -> None:
    target, source, truth = _pair()
    guess = compose(truth, np.array([0.05, -0.04, -0.07]))
    fine = KissIcpMatcher(MatcherConfig(coarse_voxel=0.0)).match(source, target, guess)
    # σθ 10 mrad: 3σ = 30 mrad < the 70 mrad the coarse pass turns, so it is taken for an
    # aliased fit and the fine alignment starts from the guess (σ_xy 0.1 m still asks for it)
    tight = np.diag([0.1**2, 0.1**2, 0.01**2])
    bounded = KissIcpMatcher(MatcherConfig(coarse_voxel=1.0)).match(source, target, guess, tight)
    assert bounded.delta == pytest.approx(fine.delta, abs=1e-12)
    # with 8 σ (80 mrad) the turn is within the bound and taken
    wide = KissIcpMatcher(MatcherConfig(coarse_voxel=1.0, coarse_heading_sigmas=8.0)).match(
        source, target, guess, tight)
    assert abs(between(truth, wide.delta)[2]) < 0.008

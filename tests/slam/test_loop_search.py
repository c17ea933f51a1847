"""Correlative matching and the travel-grown window search, against hand-made geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pulslam.slam.config import LoopClosureConfig, MatcherConfig
from pulslam.slam.correlative import correlative_match, likelihood_raster
from pulslam.slam.loop_search import WindowClosure, WindowSearch, implied_correction
from pulslam.slam.matching import KissIcpMatcher
from pulslam.types import between, compose


def _segment(a: tuple[float, float], b: tuple[float, float], step: float = 0.05) -> np.ndarray:
    n = max(int(math.hypot(b[0] - a[0], b[1] - a[1]) / step), 1)
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    return (1 - t) * np.array(a) + t * np.array(b)


def _room() -> np.ndarray:
    """An irregular room (no symmetry): walls and a pillar, world frame."""
    walls = [((0, 0), (8, 0)), ((8, 0), (8, 3)), ((8, 3), (5, 3)), ((5, 3), (5, 6)),
             ((5, 6), (0, 6)), ((0, 6), (0, 0)), ((2, 2), (3, 2)), ((3, 2), (3, 2.6))]
    return np.vstack([_segment(a, b) for a, b in walls])


def _in_frame(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """World points expressed in the frame at ``pose``."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    d = points - pose[:2]
    return np.column_stack((c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]))


def test_likelihood_raster_is_one_on_points_and_falls_off_as_a_gaussian() -> None:
    pts = np.array([[0.0, 0.0]])
    r = likelihood_raster(pts, 0.1, 0.2, 1.0)
    row, col = np.round((pts[0] - r.origin) / 0.1).astype(int)[::-1]
    assert r.values[row, col] == pytest.approx(1.0)
    assert r.values[row, col + 3] == pytest.approx(math.exp(-0.5 * (0.3 / 0.2) ** 2))


def test_correlative_match_finds_a_pose_metres_from_the_prediction() -> None:
    world = _room()
    target_pose = np.array([1.0, 1.0, 0.0])
    source_pose = np.array([4.0, 1.5, 0.4])
    target = _in_frame(world, target_pose)
    source = _in_frame(world, source_pose)
    truth = between(target_pose, source_pose)
    predicted = compose(truth, np.array([1.7, -2.1, 0.12]))  # 2.7 m and 7° off
    found = correlative_match(source, target, predicted, window_xy=3.0, window_theta=0.2)
    err = between(truth, found.pose)
    assert math.hypot(err[0], err[1]) < 0.05 and abs(err[2]) < 0.01
    assert found.score > 0.9 and found.ambiguity < 0.9
    # ICP from there lands on the truth (the window search only has to get close).
    icp = KissIcpMatcher(MatcherConfig()).match(source, target, found.pose)
    err = between(truth, icp.delta)
    assert math.hypot(err[0], err[1]) < 0.01 and abs(err[2]) < 0.002


def test_repeating_corridor_is_ambiguous() -> None:
    # Two walls with a door gap every 2 m: shifting by 2 m along the corridor fits as well.
    walls = []
    for k in range(-10, 10):
        walls += [((2 * k, 0.0), (2 * k + 1.5, 0.0)), ((2 * k, 1.5), (2 * k + 1.5, 1.5))]
    world = np.vstack([_segment(a, b) for a, b in walls])
    scan = _in_frame(world[np.abs(world[:, 0]) < 6], np.array([0.3, 0.75, 0.0]))
    found = correlative_match(scan, _in_frame(world, np.zeros(3)), np.array([0.3, 0.75, 0.0]),
                              window_xy=3.0, window_theta=0.05)
    assert found.ambiguity > 0.95


def test_window_grows_with_travel_and_caps() -> None:
    cfg = LoopClosureConfig(window_base=1.0, window_drift=0.02, window_max=10.0,
                            window_theta_base=0.1, window_theta_drift=0.001,
                            window_theta_max=0.35)
    ws = WindowSearch(cfg)
    assert ws.window(100.0) == pytest.approx((3.0, 0.2))
    assert ws.window(1000.0)[1] == pytest.approx(0.35)
    # Candidates: the nearest old keyframe whose drift bound fits the cap (450 m of travel).
    poses = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [20.0, 0.0, 0.0]] + [[30.0, 0, 0]] * 30)
    eligible = np.ones(len(poses), dtype=bool)
    travel = np.full(len(poses), 100.0)
    j = len(poses) - 1
    assert ws.candidate(j, np.array([0.5, 0.0, 0.0]), poses, eligible, travel) == (0, 100.0)
    travel[:2] = 500.0  # keyframes 0 and 1: a 11 m window, beyond the cap: not searched
    assert ws.candidate(j, np.array([0.5, 0.0, 0.0]), poses, eligible, travel) is None
    travel[1] = 300.0  # keyframe 1: 7 m window, within reach of the estimate
    assert ws.candidate(j, np.array([0.5, 0.0, 0.0]), poses, eligible, travel) == (1, 300.0)


def _closure(j: int, c: int, cand_pose: np.ndarray, est: np.ndarray,
             truth: np.ndarray) -> WindowClosure:
    delta = between(cand_pose, truth)
    return WindowClosure(j, c, delta, np.eye(3) * 1e-4, implied_correction(cand_pose, est, delta),
                         0.8)


def test_two_agreeing_matches_confirm_each_other() -> None:
    ws = WindowSearch(LoopClosureConfig())
    drift = np.array([2.0, -1.0, 0.05])  # the estimate is this rigid transform off the truth
    true1, true2 = np.array([10.0, 5.0, 0.3]), np.array([10.4, 5.2, 0.3])
    est1 = compose(drift, true1)
    est2 = compose(drift, true2)
    # implied_correction(C) maps the estimate onto the truth: C ⊕ est = truth.
    a = _closure(40, 3, np.array([9.0, 5.0, 0.0]), est1, true1)
    np.testing.assert_allclose(compose(a.correction, est1), true1, atol=1e-12)
    assert ws.confirm(a, est1) == []
    b = _closure(44, 4, np.array([9.5, 5.0, 0.0]), est2, true2)
    assert ws.confirm(b, est2) == [a, b]
    assert ws.pending is None
    # A match implying a different correction (an aliased place 2 m on) does not confirm.
    ws.confirm(a, est1)
    c = _closure(44, 4, np.array([9.5, 5.0, 0.0]), est2, true2 + np.array([2.0, 0.0, 0.0]))
    assert ws.confirm(c, est2) == [] and ws.pending is c


def test_window_search_waits_for_travel() -> None:
    ws = WindowSearch(LoopClosureConfig(window_min_travel=10.0, window_every=4))
    assert not ws.due(100)
    ws.add_travel(12.0)
    assert ws.due(100) and not ws.due(101) and ws.due(104)
    ws.closed()
    assert ws.travelled == 0.0 and not ws.due(200)


def test_a_failed_gated_revisit_makes_the_window_search_due() -> None:
    cfg = LoopClosureConfig(window_min_travel=10.0, window_every=4,
                            window_after_failed_gate=True)
    ws = WindowSearch(cfg)
    ws.add_travel(3.0)  # a recent closure reset the travel: not due by travel
    assert not ws.due(100) and ws.due(100, revisit=True)
    assert not ws.due(101, revisit=True) and ws.due(104, revisit=True)  # still every 4th
    off = WindowSearch(LoopClosureConfig(window_min_travel=10.0,
                                         window_after_failed_gate=False))
    off.add_travel(3.0)
    assert not off.due(100, revisit=True)
    default = WindowSearch(LoopClosureConfig(window_min_travel=10.0))  # on by default
    default.add_travel(3.0)
    assert not default.due(100) and default.due(100, revisit=True)


def test_only_a_far_failed_candidate_counts_as_a_revisit() -> None:
    ws = WindowSearch(LoopClosureConfig())  # 25 m: 0.5 m of ICP reach over 2 % drift
    assert ws.config.window_failed_gate_travel == 25.0
    assert not ws.failed_gate_far([])
    assert not ws.failed_gate_far([3.0, 24.9])  # the drift to both is bounded: a poor view
    assert ws.failed_gate_far([3.0, 25.0])
    anywhere = WindowSearch(LoopClosureConfig(window_failed_gate_travel=0.0))
    assert anywhere.failed_gate_far([0.0]) and not anywhere.failed_gate_far([])


def test_an_expanded_window_is_wider_up_to_the_cap() -> None:
    cfg = LoopClosureConfig(window_base=1.0, window_drift=0.02, window_max=10.0,
                            window_theta_base=0.1, window_theta_drift=0.001,
                            window_theta_max=0.35)
    ws = WindowSearch(cfg)
    assert ws.window(100.0, 2.0) == pytest.approx((6.0, 0.35))  # 2 × (3 m, 0.2 rad), capped θ
    assert ws.window(400.0, 2.0)[0] == pytest.approx(10.0)  # 2 × 9 m capped at window_max
    assert ws.window(600.0, 2.0)[0] == pytest.approx(13.0)  # already beyond it: unchanged


def test_a_best_pose_on_the_window_border_is_at_the_edge() -> None:
    from pulslam.slam.correlative import CorrelativeResult

    ws = WindowSearch(LoopClosureConfig(window_base=1.0, window_drift=0.0))
    predicted = np.array([2.0, 1.0, 0.5])
    inside = CorrelativeResult(compose(predicted, np.array([0.5, -0.3, 0.0])), 0.8, 0.5)
    border = CorrelativeResult(compose(predicted, np.array([0.2, -0.95, 0.0])), 0.8, 0.5)
    assert not ws.at_edge(inside, predicted, 0.0)
    assert ws.at_edge(border, predicted, 0.0)
    assert not ws.at_edge(border, predicted, 0.0, scale=2.0)


def test_window_expansion_finds_a_match_beyond_the_travel_bound() -> None:
    world = _room()
    target_pose = np.array([1.0, 1.0, 0.0])
    source_pose = np.array([4.0, 1.5, 0.4])
    target, source = _in_frame(world, target_pose), _in_frame(world, source_pose)
    truth = between(target_pose, source_pose)
    predicted = compose(truth, np.array([1.6, 0.2, 0.0]))  # 1.6 m off: outside a 1 m window
    ws = WindowSearch(LoopClosureConfig(window_base=1.0, window_drift=0.0, window_max=10.0))
    found = ws.match(source, target, predicted, 0.0)
    assert ws.at_edge(found, predicted, 0.0)  # the border pose: the peak lies beyond
    wide = ws.match(source, target, predicted, 0.0, scale=2.0)
    err = between(truth, wide.pose)
    assert math.hypot(err[0], err[1]) < 0.05 and wide.score > found.score


def test_matchers_take_their_config_section() -> None:
    m = KissIcpMatcher(MatcherConfig(voxel_size=0.2, covariance_scale=8.0))
    assert m.voxel_size == 0.2 and m.covariance_scale == 8.0 and m.config.voxel_size == 0.2
    assert KissIcpMatcher().voxel_size == MatcherConfig().voxel_size


@pytest.mark.parametrize(("shift", "ambiguity", "extra", "refused"), [
    (2.0, 0.95, False, True),    # far and ambiguous: a rival may be the true place
    (2.0, 0.85, False, False),   # far but unique enough
    (0.6, 0.99, False, False),   # ambiguous, but nearer the prediction than any rival
    (0.6, 0.88, True, True),     # an extra search needs ambiguity ≤ 0.85 at any shift
    (0.6, 0.80, True, False),
])
def test_an_ambiguous_window_match_that_moves_the_estimate_far_is_refused(
        shift: float, ambiguity: float, extra: bool, refused: bool) -> None:
    from pulslam.slam.correlative import CorrelativeResult

    predicted = np.array([3.0, -1.0, 0.4])
    found = CorrelativeResult(compose(predicted, np.array([0.6 * shift, -0.8 * shift, 0.02])),
                              0.8, ambiguity)
    assert (WindowSearch(LoopClosureConfig()).verdict(found, predicted, extra=extra)
            != "unique") is refused
    # 0 m of correction threshold applies the rule to every match; ambiguity 1 never does
    strict = WindowSearch(LoopClosureConfig(window_ambiguity_correction=0.0))
    assert (strict.verdict(found, predicted, extra=extra) != "unique") is (
        refused or ambiguity > 0.9)
    off = WindowSearch(LoopClosureConfig(window_max_ambiguity=1.0))
    assert (off.verdict(found, predicted, extra=extra) != "unique") is (
        extra and ambiguity > 0.85)


def test_the_marginals_widen_the_window_never_narrow_it() -> None:
    ws = WindowSearch(LoopClosureConfig(window_base=1.0, window_drift=0.02, window_max=10.0,
                                        window_theta_base=0.1, window_theta_drift=0.001,
                                        window_theta_max=0.35))
    assert ws.window(50.0) == pytest.approx((2.0, 0.15))  # the travel rule
    assert ws.window(50.0, floor=(5.0, 0.3)) == pytest.approx((5.0, 0.3))
    assert ws.window(50.0, floor=(0.5, 0.05)) == pytest.approx((2.0, 0.15))  # a floor only
    assert ws.window(50.0, floor=(40.0, 2.0)) == pytest.approx((10.0, 0.35))  # both capped
    assert ws.window(50.0, 2.0, floor=(3.0, 0.1)) == pytest.approx((6.0, 0.3))  # then scaled


def test_covariance_floor_is_k_times_the_sum_of_the_two_stds() -> None:
    cand = np.diag([0.04, 0.01, 0.0025])  # σ_xy (largest axis) 0.2 m, σθ 0.05 rad
    cur = np.array([[0.09, 0.0, 0.0], [0.0, 0.16, 0.0], [0.0, 0.0, 0.01]])  # 0.4 m, 0.1 rad
    floor = WindowSearch(LoopClosureConfig(window_sigmas=3.0)).covariance_floor(cand, cur)
    assert floor == pytest.approx((3.0 * 0.6, 3.0 * 0.15))
    # a correlated block: its largest eigenvalue, 0.04 + 0.03 for [[.04, .03], [.03, .04]]
    tilted = np.array([[0.04, 0.03, 0.0], [0.03, 0.04, 0.0], [0.0, 0.0, 0.0]])
    assert WindowSearch(LoopClosureConfig(window_sigmas=1.0)).covariance_floor(
        tilted, np.zeros((3, 3)))[0] == pytest.approx(math.sqrt(0.07))
    assert WindowSearch(LoopClosureConfig(window_sigmas=0.0)).covariance_floor(
        cand, cur) == (0.0, 0.0)

"""Axial closures: a corridor match fixes heading and offset across, not the place along it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pulslam.slam.config import LoopClosureConfig
from pulslam.slam.correlative import CorrelativeResult, correlative_match
from pulslam.slam.loop_search import (
    WindowClosure,
    WindowSearch,
    ambiguity_verdict,
    widen_along_axis,
)
from pulslam.types import between, compose


def _segment(a: tuple[float, float], b: tuple[float, float], step: float = 0.05) -> np.ndarray:
    n = max(int(math.hypot(b[0] - a[0], b[1] - a[1]) / step), 1)
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    return (1 - t) * np.asarray(a) + t * np.asarray(b)


def _in_frame(points: np.ndarray, pose: np.ndarray, reach: float = 8.0) -> np.ndarray:
    """World points within ``reach`` of ``pose``, in its frame (a scan of that range)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    d = points - pose[:2]
    d = d[np.hypot(d[:, 0], d[:, 1]) <= reach]
    return np.column_stack((c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]))


def _corridor(y0: float = 0.0) -> np.ndarray:
    """A featureless 2 m wide corridor along x, its axis at ``y = y0``."""
    return np.vstack([_segment((-30, y0 - 1), (30, y0 - 1)), _segment((-30, y0 + 1), (30, y0 + 1))])


def _match(world: np.ndarray, shift: np.ndarray) -> tuple[CorrelativeResult, np.ndarray]:
    """Search a 3 m window around a prediction ``shift`` off the truth; returns the truth."""
    target_pose = np.array([0.0, 0.0, 0.0])
    source_pose = np.array([1.0, 0.2, 0.05])
    target, source = _in_frame(world, target_pose), _in_frame(world, source_pose)
    truth = between(target_pose, source_pose)
    found = correlative_match(source, target, compose(truth, shift), window_xy=3.0,
                              window_theta=0.2)
    return found, truth


def test_a_corridor_match_is_ambiguous_along_its_axis_only() -> None:
    found, truth = _match(_corridor(), np.array([0.8, 0.3, 0.03]))
    assert found.ambiguity > 0.95  # a pose 1 m along the corridor fits as well
    assert found.axis is not None and abs(found.axis[0]) == pytest.approx(1.0, abs=0.05)
    # off the corridor's line the best is a shift by its width: one wall on the other, half
    # the points
    assert found.lateral_ambiguity < 0.55
    assert found.axis_extent >= 2.0  # the ridge runs through the whole window
    # what the match does fix: the heading and the offset across the corridor
    assert abs(found.pose[1] - truth[1]) < 0.1
    assert abs(math.remainder(found.pose[2] - truth[2], math.tau)) < 0.03


def test_a_parallel_corridor_is_an_off_axis_rival() -> None:
    # corridors side by side, a wall every 2.5 m: one corridor over is as good a fit
    world = np.vstack([_segment((-30, y), (30, y)) for y in np.arange(-20.0, 21.0, 2.5) - 1.0])
    found, _ = _match(world, np.array([0.3, 0.2, 0.0]))
    assert found.lateral_ambiguity > 0.8  # (the scan's 8 m reach loses a few points)
    assert ambiguity_verdict(found, 0.8, axial=True) == "ambiguous"


def test_a_room_is_unique_and_stays_so() -> None:
    walls = [((0, 0), (8, 0)), ((8, 0), (8, 3)), ((8, 3), (5, 3)), ((5, 3), (5, 6)),
             ((5, 6), (0, 6)), ((0, 6), (0, 0)), ((2, 2), (3, 2)), ((3, 2), (3, 2.6))]
    world = np.vstack([_segment(a, b) for a, b in walls]) - np.array([1.0, 1.0])
    found, _ = _match(world, np.array([0.5, -0.4, 0.02]))
    assert found.ambiguity < 0.9
    assert found.lateral_ambiguity <= found.ambiguity
    assert ambiguity_verdict(found, 0.9, axial=True) == "unique"


@pytest.mark.parametrize(("ambiguity", "lateral", "axis", "allow", "verdict"), [
    (0.80, 0.80, (1.0, 0.0), True, "unique"),
    (0.95, 0.40, (1.0, 0.0), True, "axial"),
    (0.95, 0.40, (1.0, 0.0), False, "ambiguous"),   # axial closures off (the default)
    (0.95, 0.92, (1.0, 0.0), True, "ambiguous"),    # a rival off the axis too
    (0.95, None, None, True, "ambiguous"),          # no axis computed
])
def test_ambiguity_verdict(ambiguity: float, lateral: float | None,
                           axis: tuple[float, float] | None, allow: bool, verdict: str) -> None:
    found = CorrelativeResult(np.zeros(3), 0.8, ambiguity,
                              axis=None if axis is None else np.array(axis),
                              off_axis_ambiguity=lateral)
    assert ambiguity_verdict(found, 0.9, allow) == verdict


def test_window_verdict_is_axial_only_when_enabled() -> None:
    predicted = np.array([3.0, -1.0, 0.4])
    found = CorrelativeResult(compose(predicted, np.array([1.5, 0.0, 0.0])), 0.8, 0.97,
                              axis=np.array([1.0, 0.0]), off_axis_ambiguity=0.3)
    assert WindowSearch(LoopClosureConfig()).verdict(found, predicted) == "ambiguous"
    on = WindowSearch(LoopClosureConfig(axial_closures=True))
    assert on.verdict(found, predicted) == "axial"
    assert on.verdict(found, predicted, axial=False) == "ambiguous"  # by its limits


def test_widen_along_axis_rotates_the_axis_into_the_keyframe_frame() -> None:
    cov = np.diag([1e-4, 4e-4, 1e-5])
    # the keyframe is turned by +90° in the candidate's frame: the candidate's x axis is
    # the keyframe's −y axis
    widened, axis = widen_along_axis(cov, np.array([1.0, 0.0]), 50.0,
                                     np.array([2.0, 1.0, math.pi / 2]))
    assert axis == pytest.approx([0.0, -1.0], abs=1e-12)
    assert widened[1, 1] == pytest.approx(4e-4 + 2500.0)
    assert widened[0, 0] == pytest.approx(1e-4) and widened[2, 2] == pytest.approx(1e-5)
    assert widened[0, 1] == pytest.approx(0.0, abs=1e-9)
    assert cov[1, 1] == pytest.approx(4e-4)  # the input is not changed


def _closure(keyframe: int, correction: tuple[float, float, float],
             axis: tuple[float, float] | None) -> WindowClosure:
    return WindowClosure(keyframe=keyframe, candidate=0, delta=np.zeros(3),
                         covariance=np.eye(3), correction=np.array(correction), score=0.8,
                         axis=None if axis is None else np.array(axis))


@pytest.mark.parametrize(("second", "axis", "confirmed"), [
    ((3.0, 0.0, 0.0), (1.0, 0.0), True),    # 3 m apart along the corridor: both hold
    ((3.0, 0.0, 0.0), None, False),         # unique matches must agree everywhere
    ((0.0, 3.0, 0.0), (1.0, 0.0), False),   # 3 m across the corridor: they disagree
    ((3.0, 0.0, 0.2), (1.0, 0.0), False),   # the heading must agree
])
def test_confirm_ignores_disagreement_along_an_axial_match(
        second: tuple[float, float, float], axis: tuple[float, float] | None,
        confirmed: bool) -> None:
    ws = WindowSearch(LoopClosureConfig(axial_closures=True))
    pose = np.array([5.0, 2.0, 0.0])
    assert ws.confirm(_closure(10, (0.0, 0.0, 0.0), axis), pose) == []
    pair = ws.confirm(_closure(12, second, axis), pose)
    assert bool(pair) is confirmed

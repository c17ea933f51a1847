"""A poor-fit keyframe match made usable (``pose_graph.poor_fit_min_fitness``)."""

from __future__ import annotations

import numpy as np
import pytest

from pulslam.slam.config import SlamConfig
from pulslam.slam.gtsam_backend import GtsamBackend
from pulslam.slam.matching import MatchResult

COV = np.diag([1e-4, 4e-4, 1e-5])


def _backend(floor: float) -> GtsamBackend:
    base = SlamConfig()
    return GtsamBackend(base.model_copy(update={"pose_graph": base.pose_graph.model_copy(
        update={"poor_fit_min_fitness": floor})}))


def _result(fitness: float, status: str) -> MatchResult:
    return MatchResult(delta=np.array([1.0, 0.1, 0.05]), covariance=COV, fitness=fitness,
                       rmse=0.05, n_inliers=100, converged=status == "ok", status=status)


def test_a_poor_fit_above_the_floor_enters_weakened_by_the_fitness_ratio() -> None:
    b = _backend(0.15)
    weak = b._weak_match(_result(0.2, "poor_fit"))
    assert weak is not None and weak.converged
    # matcher min_fitness 0.3 against 0.2: the covariance × 1.5² = 2.25
    assert weak.covariance == pytest.approx(2.25 * COV)
    assert weak.delta == pytest.approx([1.0, 0.1, 0.05])
    assert weak.fitness == 0.2


def test_the_weakening_uses_the_threshold_of_the_matcher_in_use() -> None:
    # an injected matcher that fails matches below 0.4 of its points partnered
    class StrictMatcher:
        min_fitness = 0.4

    b = _backend(0.15)
    b._matcher = StrictMatcher()  # type: ignore[assignment]
    weak = b._weak_match(_result(0.2, "poor_fit"))
    assert weak is not None and weak.covariance == pytest.approx(4.0 * COV)  # (0.4 / 0.2)²


@pytest.mark.parametrize(("floor", "fitness", "status"), [
    (0.0, 0.2, "poor_fit"),     # the option off
    (0.15, 0.1, "poor_fit"),    # below the floor
    (0.15, 0.2, "diverged"),    # not a poor fit: ICP left the plane or found no pairs
    (0.15, 0.5, "ok"),          # a good match is left as it is
])
def test_other_matches_are_left_alone(floor: float, fitness: float, status: str) -> None:
    assert _backend(floor)._weak_match(_result(fitness, status)) is None


def test_the_default_floor_and_informative_support_go_together() -> None:
    # Poor-fit matches change the chain enough for a corridor's aliased place group to form
    # on vacuous support; the two are measured and defaulted together (docs/slam.md).
    cfg = SlamConfig()
    assert cfg.pose_graph.poor_fit_min_fitness == 0.15
    assert cfg.loop_closure.consistency_informative
    assert cfg.loop_closure.consistency_min_group == 2

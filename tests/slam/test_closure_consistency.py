"""PCM on hand-made closures: consistent ones form a group, an aliased one is left out."""

from __future__ import annotations

import numpy as np
import pytest

from pulslam.slam.closure_consistency import (
    ClosureHypothesis,
    ConsistencyModel,
    ConsistencyPool,
    cycle_error,
    informative_pair,
    maximum_clique,
    pair_chi2,
    without_correction,
)
from pulslam.types import between, compose

COV = np.diag([0.02**2, 0.02**2, 0.005**2])


def _corridor_revisit() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Truth and a drifted estimate: 40 keyframes east along y = 0, then back west at y = 0.

    Keyframes 0–19 go east 1 m apart; 20–39 come back west over the same places. The
    estimate of the return leg is shifted 6 m east and turned 0.05 rad (the drift).
    """
    truth = np.array([[k, 0.0, 0.0] for k in range(20)]
                     + [[19 - k, 0.0, np.pi] for k in range(20)], dtype=float)
    drift = np.array([6.0, 0.0, 0.05])
    est = truth.copy()
    for k in range(20, 40):
        est[k] = compose(drift, truth[k])
    odometer = np.arange(40, dtype=float)
    return truth, est, odometer


def _closure(truth: np.ndarray, j: int, i: int, odometer: np.ndarray,
             offset: float = 0.0) -> ClosureHypothesis:
    """Closure j → i measured from the truth; ``offset`` m along the corridor = aliased."""
    delta = between(truth[i], truth[j]) + np.array([offset, 0.0, 0.0])
    return ClosureHypothesis(j, i, delta, COV, float(odometer[j]), "place", 0.1)


def test_true_closures_close_the_cycle_whatever_the_drift() -> None:
    truth, est, odo = _corridor_revisit()
    a, b = _closure(truth, 25, 14, odo), _closure(truth, 28, 11, odo)
    np.testing.assert_allclose(cycle_error(a, b, est), 0.0, atol=1e-9)
    # An aliased closure (the door 3 m along) does not.
    c = _closure(truth, 28, 11, odo, offset=3.0)
    e = cycle_error(a, c, est)
    assert np.hypot(e[0], e[1]) == pytest.approx(3.0, abs=1e-9)
    model = ConsistencyModel()
    assert pair_chi2(a, b, est, odo, model) < 1e-12
    # chain travel 3 + 3 m: σ_t = 0.1 + 0.02·6 = 0.22 m, plus 2 × 2 cm closure σ.
    expected = 3.0**2 / (0.22**2 + 2 * 0.02**2)
    assert pair_chi2(a, c, est, odo, model) == pytest.approx(expected, rel=1e-6)


def test_maximum_clique_by_hand() -> None:
    # 0-1-2 a triangle, 2-3-4-5 a 4-clique, 6 alone.
    adj = np.eye(7, dtype=bool)
    for a, b in [(0, 1), (1, 2), (0, 2), (2, 3), (2, 4), (2, 5), (3, 4), (3, 5), (4, 5)]:
        adj[a, b] = adj[b, a] = True
    assert maximum_clique(adj) == [2, 3, 4, 5]
    assert maximum_clique(np.eye(3, dtype=bool)) in ([0], [1], [2])


def test_pool_releases_the_consistent_group_and_rejects_the_aliased_closure() -> None:
    truth, est, odo = _corridor_revisit()
    pool = ConsistencyPool(ConsistencyModel(), min_group=3, min_span=2.0, horizon=30.0)
    assert pool.add(_closure(truth, 24, 15, odo), est, odo) == ([], [])
    aliased = _closure(truth, 25, 14, odo, offset=2.5)
    assert pool.add(aliased, est, odo) == ([], [])
    assert pool.add(_closure(truth, 26, 13, odo), est, odo) == ([], [])  # 2 true + 1 aliased
    group, rejected = pool.add(_closure(truth, 27, 12, odo), est, odo)
    assert sorted(h.keyframe for h in group) == [24, 26, 27]
    assert rejected == [aliased]
    assert pool.pool == []


def test_pool_waits_for_span_and_expires_old_hypotheses() -> None:
    truth, est, odo = _corridor_revisit()
    pool = ConsistencyPool(ConsistencyModel(), min_group=3, min_span=5.0, horizon=10.0)
    for j, i in [(24, 15), (25, 14), (26, 13)]:  # consistent but spanning only 2 m
        assert pool.add(_closure(truth, j, i, odo), est, odo) == ([], [])
    assert pool.waiting()
    assert [h.keyframe for h in pool.expire(35.0)] == [24]
    assert len(pool.pool) == 2
    group, _ = pool.add(_closure(truth, 31, 8, odo), est, odo)  # span 25 → 31 = 6 m
    assert sorted(h.keyframe for h in group) == [25, 26, 31]


def test_a_committed_closure_supports_a_group_but_is_not_returned() -> None:
    truth, est, odo = _corridor_revisit()
    pool = ConsistencyPool(ConsistencyModel(), min_group=3, min_span=2.0, horizon=30.0)
    pool.add(_closure(truth, 24, 15, odo), est, odo)
    pool.add(_closure(truth, 26, 13, odo), est, odo)
    gate = ClosureHypothesis(28, 11, between(truth[11], truth[28]), COV, 28.0, "gate", 0.0,
                             committed=True)
    group, rejected = pool.add(gate, est, odo)
    assert sorted(h.keyframe for h in group) == [24, 26] and rejected == []


def test_two_explanations_of_equal_support_wait() -> None:
    # A symmetric corridor: the same keyframes explained by the true places and by places
    # 2.5 m along; each explanation is self-consistent. Equal support: nothing is released.
    truth, est, odo = _corridor_revisit()
    pool = ConsistencyPool(ConsistencyModel(), min_group=3, min_span=2.0, horizon=30.0,
                           dominance=2.0)
    for j, i in [(24, 15), (25, 14), (26, 13), (27, 12), (28, 11), (29, 10)]:
        aliased = j % 2 == 0
        h = _closure(truth, j, i, odo, offset=2.5 if aliased else 0.0)
        assert pool.add(h, est, odo) == ([], [])  # 3 aliased against 2 true: not twice
    # Three more true closures: 6 against 3 is dominant.
    for j, i in [(30, 9), (31, 8)]:
        assert pool.add(_closure(truth, j, i, odo), est, odo) == ([], [])
    group, rejected = pool.add(_closure(truth, 32, 7, odo), est, odo)
    assert sorted(h.keyframe for h in group) == [25, 27, 29, 30, 31, 32]
    assert sorted(h.keyframe for h in rejected) == [24, 26, 28]


def test_a_local_loop_does_not_confirm_a_far_revisit_when_closures_must_retrace() -> None:
    # One place closure back to keyframe 14 and two committed gated closures of a small
    # local loop (back to keyframe 27). With a loose chain model (σ 1 m per metre driven,
    # as over hundreds of metres of a real corridor) the pairwise test passes them all.
    truth, est, odo = _corridor_revisit()
    model = ConsistencyModel(sigma_drift=1.0)
    place = _closure(truth, 25, 14, odo)
    gates = [ClosureHypothesis(j, 27, between(truth[27], truth[j]), COV, float(odo[j]), "gate",
                               0.0, committed=True) for j in (30, 31)]
    loose = ConsistencyPool(model, min_group=3, min_span=2.0, horizon=30.0)
    loose.add(place, est, odo)
    loose.add(gates[0], est, odo)
    assert loose.add(gates[1], est, odo)[0] == [place]
    # Retracing: the old keyframes 14 and 27 lie 13 m of travel apart, the current 25 and
    # 30 / 31 only 5 / 6 m: with 2 m of slack they are no support, and the place match waits.
    strict = ConsistencyPool(model, min_group=3, min_span=2.0, horizon=30.0, retrace_slack=2.0)
    strict.add(place, est, odo)
    strict.add(gates[0], est, odo)
    assert strict.add(gates[1], est, odo) == ([], [])
    assert strict.waiting()


def test_closures_of_one_revisit_retrace_it() -> None:
    # 24 → 15, 26 → 13, 27 → 12: the old keyframes are as far apart as the current ones.
    truth, est, odo = _corridor_revisit()
    pool = ConsistencyPool(ConsistencyModel(), min_group=3, min_span=2.0, horizon=30.0,
                           retrace_slack=0.5)
    for j, i in [(24, 15), (26, 13)]:
        assert pool.add(_closure(truth, j, i, odo), est, odo) == ([], [])
    group, _ = pool.add(_closure(truth, 27, 12, odo), est, odo)
    assert sorted(h.keyframe for h in group) == [24, 26, 27]


def test_without_correction_measures_what_the_estimate_says() -> None:
    truth, est, odo = _corridor_revisit()
    place = without_correction(_closure(truth, 25, 14, odo), est)
    np.testing.assert_allclose(place.delta, between(est[14], est[25]), atol=1e-12)
    assert (place.keyframe, place.candidate, place.source) == (25, 14, "place")


def test_a_pair_is_informative_only_when_its_test_could_refuse_it() -> None:
    truth, est, odo = _corridor_revisit()
    model = ConsistencyModel()
    a, b = _closure(truth, 25, 14, odo), _closure(truth, 28, 11, odo)
    # Short chains (3 + 3 m, σ_t 0.22 m): a without its 6 m correction fails with b.
    assert pair_chi2(without_correction(a, est), b, est, odo, model) > model.chi2
    assert informative_pair(a, b, est, odo, model)
    # σ 1 m per metre driven: the 6 m correction is within 3.4 σ of the cycle's 6.1 m σ.
    loose = ConsistencyModel(sigma_drift=1.0)
    assert pair_chi2(a, b, est, odo, loose) <= loose.chi2
    assert not informative_pair(a, b, est, odo, loose)


@pytest.mark.parametrize("min_group", [2, 3])
def test_a_local_loop_is_no_support_for_a_far_revisit_when_support_must_be_informative(
        min_group: int) -> None:
    # The retrace scenario: a place closure and a local loop's two committed gated closures,
    # consistent under a loose chain model only because it admits anything.
    truth, est, odo = _corridor_revisit()
    model = ConsistencyModel(sigma_drift=1.0)
    place = _closure(truth, 25, 14, odo)
    gates = [ClosureHypothesis(j, 27, between(truth[27], truth[j]), COV, float(odo[j]), "gate",
                               0.0, committed=True) for j in (30, 31)]
    pool = ConsistencyPool(model, min_group=min_group, min_span=2.0, horizon=30.0,
                           informative=True)
    pool.add(place, est, odo)
    pool.add(gates[0], est, odo)
    assert pool.add(gates[1], est, odo) == ([], [])
    assert pool.waiting() and len(pool.pool) == 3  # no support, but no contradiction either


def test_closures_of_one_revisit_are_informative_support() -> None:
    truth, est, odo = _corridor_revisit()
    pool = ConsistencyPool(ConsistencyModel(), min_group=3, min_span=2.0, horizon=30.0,
                           informative=True)
    assert pool.add(_closure(truth, 24, 15, odo), est, odo) == ([], [])
    # An aliased closure (2.5 m along) is refused as a rival by the plain test.
    assert pool.add(_closure(truth, 25, 14, odo, offset=2.5), est, odo) == ([], [])
    assert pool.add(_closure(truth, 26, 13, odo), est, odo) == ([], [])
    group, rejected = pool.add(_closure(truth, 27, 12, odo), est, odo)
    assert sorted(h.keyframe for h in group) == [24, 26, 27]
    assert [h.keyframe for h in rejected] == [25]


def test_two_informative_closures_of_one_revisit_make_a_group_of_two() -> None:
    truth, est, odo = _corridor_revisit()
    pool = ConsistencyPool(ConsistencyModel(), min_group=2, min_span=2.0, horizon=30.0,
                           informative=True)
    assert pool.add(_closure(truth, 24, 15, odo), est, odo) == ([], [])
    group, rejected = pool.add(_closure(truth, 27, 12, odo), est, odo)
    assert sorted(h.keyframe for h in group) == [24, 27] and rejected == []

"""The frontier explorer's progress rule: when a goal is blacklisted for lack of progress."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from pulslam.explore.frontier import FrontierExplorer

RES = 0.05
LENGTH = 30.0  # m of corridor
WIDTH = 1.2  # m
SIGHT = 4.0  # m of corridor the robot has mapped ahead of itself


def _corridor(robot_x: float) -> np.ndarray:
    """An east-west corridor mapped up to ``SIGHT`` m ahead of the robot, unknown beyond."""
    h, w = round((WIDTH + 0.2) / RES), round(LENGTH / RES)
    state = np.full((h, w), -1, dtype=np.int8)
    known = min(round((robot_x + SIGHT) / RES), w)
    state[:, :known] = 0
    state[0, :known] = state[-1, :known] = 100
    state[:, 0] = 100
    return state


def _decide(explorer: FrontierExplorer, robot_x: float, t: float) -> str:
    pose = np.array([robot_x, (WIDTH + 0.2) / 2, 0.0])
    return explorer.decide_on(_corridor(robot_x), RES, np.zeros(2), pose, t)


def _old_rule(explorer: FrontierExplorer) -> None:
    """The rule before the fix: only the distance to the current goal counts."""
    def progressed(costmap: Any, field: Any, dist: float) -> bool:
        return dist < explorer._best_distance - explorer.progress_epsilon

    explorer._progressed = progressed  # type: ignore[method-assign]


@pytest.mark.parametrize("rule", ["new", "old"])
def test_a_frontier_receding_down_a_corridor_is_chased_not_blacklisted(rule: str) -> None:
    # The robot drives east at 0.2 m/s and maps 4 m ahead: the frontier and its goal recede
    # at the robot's speed, 0.2 m per 1 Hz decision, within same_goal_radius (it stays "the
    # same goal") while the path distance to it stays 4 m.
    explorer = FrontierExplorer()
    assert explorer.progress_timeout == 30.0 and explorer.same_goal_radius > 0.2
    if rule == "old":
        _old_rule(explorer)
    outcomes = [_decide(explorer, 1.0 + 0.2 * t, float(t)) for t in range(0, 61)]
    if rule == "new":
        assert outcomes == ["ok"] * 61 and explorer.blacklist == []
        assert explorer.goal is not None and explorer.goal[0] == pytest.approx(17.0, abs=0.6)
    else:  # the control: the scenario does exercise the rule the fix changes
        assert "finished" in outcomes and explorer.blacklist


def test_a_goal_the_robot_does_not_approach_is_blacklisted_after_the_timeout() -> None:
    explorer = FrontierExplorer()
    outcomes = {t: _decide(explorer, 1.0, float(t)) for t in range(0, 40)}
    assert all(outcomes[t] == "ok" for t in range(0, 31))
    # 30 s without getting closer: blacklisted; the only frontier gone, exploration ends
    assert outcomes[31] == "finished" and len(explorer.blacklist) == 2
    assert all(abs(b[0] - 5.0) < 0.6 for b in explorer.blacklist)


def test_a_goal_that_jumps_away_restarts_the_timer() -> None:
    # A goal farther than same_goal_radius from the previous one is a new goal: its timer
    # starts at that decision (explore_lite resets on every new goal).
    explorer = FrontierExplorer()
    for t in range(0, 25):
        assert _decide(explorer, 1.0, float(t)) == "ok"
    for t in range(25, 50):  # mapped 1 m further at once, then nothing new
        assert _decide(explorer, 2.0, float(t)) == "ok"
    assert explorer.blacklist == []


@pytest.mark.parametrize("speed", [0.0, 0.2])
def test_the_guides_decisions_do_not_depend_on_the_progress_rule(speed: float) -> None:
    # pulslam.guide.FrontierGuide sets progress_timeout = inf: no goal is ever dropped for
    # lack of progress, so its goals are the same under the old and the new rule.
    goals = []
    for rule in ("new", "old"):
        explorer = FrontierExplorer()
        explorer.progress_timeout = float("inf")
        if rule == "old":
            _old_rule(explorer)
        seq = []
        for t in range(0, 80):
            assert _decide(explorer, 1.0 + speed * t, float(t)) == "ok"
            seq.append(explorer.goal.copy())
        goals.append(np.array(seq))
    assert np.array_equal(goals[0], goals[1])

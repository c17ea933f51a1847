"""Eq. 1 (PUR), eq. 2 (path penalty) and the DA-SLAM reward on hand-computed cases."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pulslam.config import RewardConfig
from pulslam.errors import InvalidArgumentError, UnknownNameError
from pulslam.reward import (
    dasl_reward,
    efficiency,
    path_penalty,
    pur_reward,
    reward_from_config,
    uncertainty_term,
)

TANH_2 = 0.9640275800758169  # tanh(1 / 0.5)
TANH_HALF = 0.46211715726000974  # tanh(2 / 4)

# (delta_area m², distance m, expected P_t) with the paper's thresholds 0.001 / 0.001, weight 0.1
PENALTY_CASES = [
    pytest.param(0.0, 0.04, -0.004, id="no-gain-moving"),
    pytest.param(0.01, 0.04, 0.0, id="efficient"),
    pytest.param(0.00003, 0.04, -0.004, id="gain-but-inefficient (eta_t=0.00075)"),
    pytest.param(-0.01, 0.04, -0.004, id="map-shrank"),
    pytest.param(0.0, 0.0, 0.0, id="standing"),
    pytest.param(0.0, 0.001, 0.0, id="d-at-threshold (not > 0.001)"),
    pytest.param(0.0, 0.0011, -0.00011, id="d-just-above-threshold"),
    pytest.param(0.0005, 0.5, 0.0, id="eta_t-at-threshold (not < 0.001)"),
    pytest.param(0.000499, 0.5, -0.05, id="eta_t-just-below-threshold"),
]


@pytest.mark.parametrize(("delta_area", "distance", "expected"), PENALTY_CASES)
def test_path_penalty_eq2(delta_area: float, distance: float, expected: float) -> None:
    assert path_penalty(delta_area, distance) == pytest.approx(expected, abs=1e-15)


def test_path_penalty_custom_constants() -> None:
    # threshold 0.125, weight 0.5, distance threshold 0.25 (powers of two: exact edges)
    kw = dict(threshold=0.125, weight=0.5, distance_threshold=0.25)
    assert path_penalty(0.0625, 0.5, **kw) == 0.0  # η_t = 0.125, not < 0.125
    assert path_penalty(0.0625 - 1e-9, 0.5, **kw) == -0.25
    assert path_penalty(0.0, 0.25, **kw) == 0.0  # d_t = 0.25, not > 0.25
    assert path_penalty(0.0, 0.375, **kw) == -0.1875


# (delta_area, distance, d_opt, done, expected total, expected branch)
PUR_CASES = [
    pytest.param(0.01, 0.04, 0.5, False, 1.0 + TANH_2, "progress", id="progress"),
    pytest.param(0.00003, 0.04, 0.5, False, 1.0 + TANH_2 - 0.004, "progress",
                 id="progress-with-penalty"),
    pytest.param(1e-12, 0.0, 0.5, False, 1.0 + TANH_2, "progress", id="tiny-gain-is-progress"),
    pytest.param(0.01, 0.04, 0.0, False, 2.0, "progress", id="perfect-estimate f=0"),
    pytest.param(0.01, 0.04, 1e6, False, 1.0 + math.tanh(1e-6), "progress", id="huge-f"),
    pytest.param(0.0, 0.04, 0.5, False, 0.001 - 0.004, "idle", id="idle-with-penalty"),
    pytest.param(0.0, 0.0, 0.5, False, 0.001, "idle", id="idle-standing"),
    pytest.param(0.0, 0.001, 0.5, False, 0.001, "idle", id="idle-d-at-threshold"),
    pytest.param(-0.01, 0.04, 0.5, False, 0.001 - 0.004, "idle", id="idle-map-shrank"),
    pytest.param(0.0, 0.04, 0.5, True, -100.0, "terminal", id="terminal"),
    pytest.param(0.01, 0.04, 0.5, True, -100.0, "terminal", id="terminal-with-gain"),
]


@pytest.mark.parametrize(("delta_area", "distance", "d_opt", "done", "total", "branch"),
                         PUR_CASES)
def test_pur_reward_eq1(delta_area: float, distance: float, d_opt: float, done: bool,
                        total: float, branch: str) -> None:
    terms = pur_reward(delta_area, distance, d_opt, done)
    assert terms.total == pytest.approx(total, abs=1e-12)
    assert terms.branch == branch
    assert terms.total == pytest.approx(terms.base + terms.uncertainty + terms.path_penalty,
                                        abs=1e-15)


def test_pur_terms_are_reported() -> None:
    t = pur_reward(0.00003, 0.04, 0.5, False)
    assert (t.base, t.uncertainty, t.path_penalty) == (1.0, pytest.approx(TANH_2), -0.004)
    assert t.efficiency == pytest.approx(0.00075)
    assert t.as_dict()["branch"] == "progress"


def test_pur_eta_scale() -> None:
    assert pur_reward(0.01, 0.04, 4.0, False, eta=2.0).total == pytest.approx(1.0 + TANH_HALF)
    assert uncertainty_term(4.0, 2.0) == pytest.approx(TANH_HALF)


def test_literal_branch_order_option() -> None:
    # eq. 1 read top to bottom: Δc_t > 0 wins even on a terminating step
    t = pur_reward(0.01, 0.04, 0.5, True, done_first=False)
    assert (t.total, t.branch) == (pytest.approx(1.0 + TANH_2), "progress")
    t = pur_reward(0.0, 0.04, 0.5, True, done_first=False)
    assert (t.total, t.branch) == (-100.0, "terminal")


def test_dasl_is_eq1_without_penalty() -> None:
    assert dasl_reward(0.00003, 0.5, False, distance=0.04).total == pytest.approx(1.0 + TANH_2)
    assert dasl_reward(0.0, 0.5, False, distance=0.04).total == 0.001
    assert dasl_reward(0.0, 0.5, True).total == -100.0
    assert dasl_reward(0.01, 0.0, False).total == 2.0
    assert dasl_reward(0.0, 0.5, False, distance=0.04).path_penalty == 0.0


def test_efficiency_at_zero_distance() -> None:
    assert efficiency(0.01, 0.0) == math.inf
    assert efficiency(0.0, 0.0) == 0.0
    assert efficiency(-0.01, 0.0) == -math.inf
    assert efficiency(0.01, 0.04) == pytest.approx(0.25)


def test_reward_from_config_matches_functions() -> None:
    cfg = RewardConfig()
    for args in [(0.01, 0.04, 0.5, False), (0.0, 0.04, 0.5, False), (0.0, 0.04, 0.5, True)]:
        assert reward_from_config("pur", *args, cfg) == pur_reward(*args)
        assert reward_from_config("dasl", *args, cfg) == dasl_reward(
            args[0], args[2], args[3], distance=args[1]
        )
    cfg = RewardConfig(eta=2.0, penalty_weight=0.5, idle_reward=0.0, terminal_reward=-10.0)
    assert reward_from_config("pur", 0.0, 0.04, 4.0, False, cfg).total == pytest.approx(-0.02)
    assert reward_from_config("pur", 0.0, 0.04, 4.0, True, cfg).total == -10.0


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: path_penalty(0.0, -0.1), "distance"),
        (lambda: path_penalty(math.nan, 0.1), "delta_area"),
        (lambda: pur_reward(0.0, 0.1, -1.0, False), "d_opt"),
        (lambda: pur_reward(0.0, 0.1, math.nan, False), "d_opt"),
        (lambda: pur_reward(0.0, 0.1, 0.5, False, eta=0.0), "eta"),
        (lambda: path_penalty(0.0, 0.1, weight=-1.0), "weight"),
    ],
)
def test_bad_arguments_name_the_argument(call, name: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InvalidArgumentError, match=name):
        call()


def test_unknown_reward_kind() -> None:
    with pytest.raises(UnknownNameError, match="pur, dasl"):
        reward_from_config("entropy", 0.0, 0.0, 0.5, False, RewardConfig())


# one step's inputs: Δc_t (m²), d_t (m), f(Σ), done
STEP = {"delta_area": st.floats(-1.0, 1.0), "distance": st.floats(0.0, 1.0),
        "d_opt": st.floats(0.0, 1e3), "done": st.booleans()}


@settings(max_examples=200, deadline=None)
@given(**STEP)
def test_pur_minus_dasl_is_the_path_penalty(delta_area: float, distance: float, d_opt: float,
                                            done: bool) -> None:
    pur = pur_reward(delta_area, distance, d_opt, done)
    dasl = dasl_reward(delta_area, d_opt, done, distance=distance)
    p_t = path_penalty(delta_area, distance)
    assert -0.1 <= p_t <= 0.0
    if done:
        assert pur.total == dasl.total == -100.0
    else:
        assert pur.total == pytest.approx(dasl.total + p_t, abs=1e-12)
        assert pur.branch == dasl.branch == ("progress" if delta_area > 0 else "idle")
        assert 0.001 - 0.1 <= pur.total <= 2.0


def test_function_defaults_are_the_config_defaults() -> None:
    import inspect

    cfg = RewardConfig()
    config_name = {"threshold": "efficiency_threshold", "weight": "penalty_weight"}
    for func in (path_penalty, uncertainty_term, pur_reward, dasl_reward):
        for name, param in inspect.signature(func).parameters.items():
            if param.default is inspect.Parameter.empty or name == "distance":
                continue
            assert param.default == getattr(cfg, config_name.get(name, name)), (func, name)


@settings(max_examples=300, deadline=None)
@given(**STEP, weight=st.floats(0.0, 1.0), idle=st.floats(-1.0, 1.0),
       done_first=st.booleans(), scale=st.floats(0.1, 10.0))
def test_reward_from_config_is_the_functions_with_its_constants(
    delta_area: float, distance: float, d_opt: float, done: bool, weight: float, idle: float,
    done_first: bool, scale: float,
) -> None:
    cfg = RewardConfig(penalty_weight=weight, idle_reward=idle, done_first=done_first,
                       uncertainty_scale=scale, terminal_reward=-7.0, efficiency_threshold=0.01)
    ends = {"idle_reward": idle, "terminal_reward": -7.0, "done_first": done_first}
    pur = pur_reward(delta_area, distance, d_opt, done, scale, threshold=0.01, weight=weight,
                     **ends)
    dasl = dasl_reward(delta_area, d_opt, done, scale, distance=distance, **ends)
    assert reward_from_config("pur", delta_area, distance, d_opt, done, cfg) == pur
    assert reward_from_config("dasl", delta_area, distance, d_opt, done, cfg) == dasl

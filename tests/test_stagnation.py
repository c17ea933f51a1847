"""LSD: lidar static detector (eq. 6–10), map stagnation detector (eq. 11–12), ε, LSD."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pulslam.errors import InvalidArgumentError
from pulslam.stagnation import (
    LSD,
    LidarStaticDetector,
    MapUpdateStagnationDetector,
    cosine_similarity,
    epsilon,
)

A = np.array([1.0, 2.0, 3.0])
B = np.array([3.0, 2.0, 1.0])  # cos(A, B) = 10 / 14


def test_cosine_similarity_eq7() -> None:
    assert cosine_similarity(A, B) == pytest.approx(10.0 / 14.0, abs=1e-15)
    assert cosine_similarity(A, 2.0 * A) == pytest.approx(1.0, abs=1e-15)
    assert cosine_similarity(np.array([5.0, 0.0]), np.array([3.0, 4.0])) == 0.6
    assert cosine_similarity(np.zeros(3), np.zeros(3)) == 1.0
    assert cosine_similarity(np.zeros(3), A) == 0.0


def test_lidar_counter_and_flag_on_similar_frames() -> None:
    det = LidarStaticDetector(alpha=0.98, omega=3)
    flags, counters = [], []
    for _ in range(5):  # 5 identical frames = 4 similar comparisons
        flags.append(det.update(A))
        counters.append(det.counter)
    assert counters == [0, 1, 2, 3, 4]
    assert flags == [False, False, False, True, True]  # F = 1 once C >= Ω = 3


def test_lidar_exactly_omega_frames() -> None:
    omega = 10
    det = LidarStaticDetector(alpha=0.98, omega=omega)
    det.update(A)
    for k in range(1, omega):
        assert det.update(A) is False and det.counter == k
    assert det.update(A) is True and det.counter == omega


def test_lidar_dissimilar_frames_never_count() -> None:
    det = LidarStaticDetector(alpha=0.98, omega=1)
    for frame in [A, B, A, B, A]:
        assert det.update(frame) is False
        assert det.counter == 0
    assert det.similarity == pytest.approx(10.0 / 14.0)


def test_lidar_counter_resets_after_a_dissimilar_frame() -> None:
    det = LidarStaticDetector(alpha=0.98, omega=3)
    seq = [A, A, A, B, B, B, B]
    counters = []
    flags = []
    for frame in seq:
        flags.append(det.update(frame))
        counters.append(det.counter)
    assert counters == [0, 1, 2, 0, 1, 2, 3]
    assert flags == [False] * 6 + [True]


def test_lidar_threshold_is_strict() -> None:
    # cos = 0.6 exactly: I(t) = 1 only if cos > α
    det = LidarStaticDetector(alpha=0.6, omega=1)
    det.update(np.array([5.0, 0.0]))
    assert det.update(np.array([3.0, 4.0])) is False and det.counter == 0
    det = LidarStaticDetector(alpha=0.59, omega=1)
    det.update(np.array([5.0, 0.0]))
    assert det.update(np.array([3.0, 4.0])) is True and det.counter == 1


def test_lidar_reset_forgets_previous_frame() -> None:
    det = LidarStaticDetector(alpha=0.98, omega=2)
    for _ in range(3):
        det.update(A)
    assert det.counter == 2
    det.reset()
    assert det.counter == 0 and math.isnan(det.similarity)
    assert det.update(A) is False and det.counter == 0  # first frame after reset


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        (dict(alpha=0.0), "alpha"),
        (dict(alpha=1.0), "alpha"),
        (dict(alpha=-0.5), "alpha"),
        (dict(omega=0), "omega"),
        (dict(omega=2.5), "omega"),
    ],
)
def test_lidar_bad_arguments(kwargs: dict[str, float], name: str) -> None:
    with pytest.raises(InvalidArgumentError, match=name):
        LidarStaticDetector(**kwargs)  # type: ignore[arg-type]


def test_lidar_rejects_changed_beam_count() -> None:
    det = LidarStaticDetector()
    det.update(A)
    with pytest.raises(InvalidArgumentError, match="beams"):
        det.update(np.ones(4))


def test_epsilon_formula_eq12() -> None:
    assert epsilon(56.0, 600.0, 0.05) == pytest.approx(0.05 * 56.0 / 600.0, abs=1e-18)
    assert epsilon(128.0, 400.0) == pytest.approx(0.016)
    for bad in [dict(area_env=0.0, t_max=1.0), dict(area_env=1.0, t_max=-1.0),
                dict(area_env=1.0, t_max=1.0, beta=0.0)]:
        with pytest.raises(InvalidArgumentError, match=next(iter(k for k, v in bad.items()
                                                                 if v <= 0))):
            epsilon(**bad)


def _run_map(det: MapUpdateStagnationDetector, deltas: list[float], speeds: list[float],
             dt: float = 0.2) -> list[bool]:
    return [det.update(d, dt, v) for d, v in zip(deltas, speeds, strict=True)]


@pytest.mark.parametrize("rate", ["window", "step"])
def test_map_stagnant_while_moving_fires_after_window(rate: str) -> None:
    # ε = 0.01 m²/s, T = 20 s, Δt = 0.2 s: the 100th stagnant step completes the window
    det = MapUpdateStagnationDetector(epsilon=0.01, window=20.0, rate=rate)  # type: ignore[arg-type]
    flags = _run_map(det, [0.0] * 101, [0.2] * 101)
    assert flags.index(True) == 99
    assert all(flags[99:])
    # step: the stagnant run so far; window: the seconds the (full) window covers
    expected = 101 * 0.2 if rate == "step" else 20.0
    assert det.stagnant_time == pytest.approx(expected)


def test_map_step_rate_at_epsilon_is_not_stagnant() -> None:
    det = MapUpdateStagnationDetector(epsilon=0.01, window=1.0, rate="step")
    # Δc / Δt = 0.002 / 0.2 = 0.01 = ε: not < ε
    assert not any(_run_map(det, [0.002] * 20, [0.2] * 20))
    assert det.rate == pytest.approx(0.01)
    flags = _run_map(det, [0.0019] * 5, [0.2] * 5)
    assert flags == [False, False, False, False, True]


def test_map_window_rate_is_the_mean_over_t() -> None:
    # T = 1 s = 5 steps of 0.2 s, ε = 0.01 m²/s: the map must grow by < ε·T = 0.01 m² in 1 s
    det = MapUpdateStagnationDetector(epsilon=0.01, window=1.0)
    assert not any(_run_map(det, [0.0021] * 20, [0.2] * 20))  # 0.0105 m² per second
    assert det.rate == pytest.approx(0.0021 / 0.2)
    det.reset()
    assert _run_map(det, [0.0019] * 5, [0.2] * 5) == [False] * 4 + [True]
    assert det.rate == pytest.approx(0.0019 / 0.2)


def test_map_stagnant_while_standing_never_fires() -> None:
    for rate in ("window", "step"):
        for motion in ("now", "window"):
            det = MapUpdateStagnationDetector(epsilon=0.01, window=2.0, motion=motion,  # type: ignore[arg-type]
                                              rate=rate)  # type: ignore[arg-type]
            assert not any(_run_map(det, [0.0] * 500, [0.0] * 500))


def test_map_one_productive_step_resets_the_step_rule_only() -> None:
    # 0.05 m² in one step is 0.25 m²/s (> ε) but only 0.0025 m²/s over T = 20 s (< ε)
    deltas = [0.0] * 99 + [0.05] + [0.0] * 100
    step = _run_map(MapUpdateStagnationDetector(0.01, 20.0, rate="step"), deltas, [0.2] * 200)
    assert not any(step[:199])
    assert step[199]
    window = _run_map(MapUpdateStagnationDetector(0.01, 20.0), deltas, [0.2] * 200)
    assert window.index(True) == 99
    assert all(window[99:])


def test_map_window_waits_until_a_big_gain_leaves_the_window() -> None:
    # 0.3 m² (> ε·T = 0.2 m²) at step 50 keeps the window productive until step 150,
    # when the window (steps 51–150) no longer holds it
    deltas = [0.0] * 50 + [0.3] + [0.0] * 149
    flags = _run_map(MapUpdateStagnationDetector(0.01, 20.0), deltas, [0.2] * 200)
    assert flags.index(True) == 150
    assert all(flags[150:])


@pytest.mark.parametrize("rate", ["window", "step"])
def test_map_motion_rule_now_vs_window(rate: str) -> None:
    # 50 stagnant steps standing still, then stagnant steps moving
    deltas = [0.0] * 150
    speeds = [0.0] * 50 + [0.2] * 100
    now = _run_map(MapUpdateStagnationDetector(0.01, 20.0, "now", rate), deltas, speeds)  # type: ignore[arg-type]
    window = _run_map(MapUpdateStagnationDetector(0.01, 20.0, "window", rate), deltas, speeds)  # type: ignore[arg-type]
    assert now.index(True) == 99  # eq. 12 literally: only the command at t matters
    assert window.index(True) == 149  # 100 moving stagnant steps needed


@pytest.mark.parametrize("rate", ["window", "step"])
def test_map_window_in_seconds_with_other_dt(rate: str) -> None:
    det = MapUpdateStagnationDetector(epsilon=0.01, window=1.0, rate=rate)  # type: ignore[arg-type]
    assert _run_map(det, [0.0] * 10, [0.2] * 10, dt=0.1).index(True) == 9


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: MapUpdateStagnationDetector(0.01, window=0.0), "window"),
        (lambda: MapUpdateStagnationDetector(-0.01), "epsilon"),
        (lambda: MapUpdateStagnationDetector(0.01).update(0.0, 0.0, 0.2), "dt"),
        (lambda: MapUpdateStagnationDetector(0.01).update(0.0, -0.2, 0.2), "dt"),
        (lambda: MapUpdateStagnationDetector(0.01, motion="always"), "motion"),  # type: ignore[arg-type]
        (lambda: MapUpdateStagnationDetector(0.01, rate="mean"), "rate"),  # type: ignore[arg-type]
    ],
)
def test_map_bad_arguments(call, name: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InvalidArgumentError, match=name):
        call()


def test_lsd_reports_reasons() -> None:
    lsd = LSD(alpha=0.98, omega=2, window=0.6, epsilon=0.01)
    # productive and changing: nothing
    assert lsd.update(A, 0.01, 0.2, 0.2) is None
    assert lsd.update(B, 0.01, 0.2, 0.2) is None
    # same scan but the map grows: lidar flag after Ω = 2 similar comparisons
    assert lsd.update(B, 0.01, 0.2, 0.2) is None
    assert lsd.update(B, 0.01, 0.2, 0.2) == "lidar_static"
    lsd.reset()
    # changing scans, no map growth: map stagnation after 0.6 s = 3 steps
    reasons = [lsd.update(f, 0.0, 0.2, 0.2) for f in [A, B, A, B]]
    assert reasons == [None, None, "map_stagnation", "map_stagnation"]
    lsd.reset()
    # both fire on the same step: the lidar reason wins
    reasons = [lsd.update(A, 0.0, 0.2, 0.2) for _ in range(3)]
    assert reasons == [None, None, "lidar_static"]


def test_lsd_from_config_uses_world_area_and_t_max() -> None:
    from pulslam.config import LSDConfig
    from pulslam.sims import load_world

    world = load_world("env2")
    lsd = LSD.from_config(LSDConfig(), world)
    assert lsd.map.epsilon == pytest.approx(0.05 * world.area_env / world.t_max)
    assert (lsd.lidar.alpha, lsd.lidar.omega, lsd.map.window) == (0.98, 10, 20.0)
    lsd = LSD.from_config(LSDConfig(alpha=0.9, omega=3, window=5.0, beta=0.1, motion="window"),
                          world)
    assert lsd.map.epsilon == pytest.approx(0.1 * world.area_env / world.t_max)
    assert (lsd.lidar.alpha, lsd.lidar.omega, lsd.map.window, lsd.map.motion) == (
        0.9, 3, 5.0, "window")
    assert LSD.from_config(LSDConfig(), world).map.rate_rule == "window"
    assert LSD.from_config(LSDConfig(rate="step"), world).map.rate_rule == "step"


def test_window_in_control_steps() -> None:
    from pulslam.config import LSDConfig
    from pulslam.sims import load_world

    world = load_world("env1")
    steps = LSDConfig(window_unit="steps")  # Table 1's T = 20, read like Ω in frames
    assert LSD.from_config(steps, world, dt=0.2).map.window == pytest.approx(4.0)
    assert LSD.from_config(LSDConfig(), world, dt=0.2).map.window == 20.0  # seconds: no dt
    with pytest.raises(InvalidArgumentError, match="window_unit"):
        LSD.from_config(steps, world)
    # a stagnant map fires after T = 20 steps of 0.2 s, not 20 s
    lsd = LSD.from_config(steps, world, dt=0.2)
    fired = [lsd.map.update(0.0, 0.2, 0.2) for _ in range(20)]
    assert fired == [False] * 19 + [True]


def test_map_detector_increment_floor() -> None:
    # 0.005 m² per 0.2 s step = 0.025 m²/s, above ε = 0.01 m²/s: never stagnant, unless a
    # 0.005 m² floor counts every such step as 0 — then stagnant once T = 0.4 s is covered
    plain = MapUpdateStagnationDetector(0.01, window=0.4)
    floored = MapUpdateStagnationDetector(0.01, window=0.4, increment_floor=0.005)
    assert [plain.update(0.005, 0.2, 0.2) for _ in range(4)] == [False] * 4
    assert [floored.update(0.005, 0.2, 0.2) for _ in range(3)] == [False, True, True]
    assert floored.rate == 0.0
    assert floored.update(0.0051, 0.2, 0.2) is False  # above the floor: counts again
    with pytest.raises(InvalidArgumentError, match="floor"):
        MapUpdateStagnationDetector(0.01, increment_floor=-0.1)
    assert LSD(increment_floor=0.02).map.increment_floor == 0.02

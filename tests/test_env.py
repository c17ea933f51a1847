"""ExplorationEnv: gymnasium / SB3 env checkers, episode end, rewards in info, seeding, errors."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from _worlds import box_world, two_rooms
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from pulslam.config import LSDConfig, PulslamConfig
from pulslam.env import ENV_ID, ExplorationEnv
from pulslam.errors import ConfigError, InvalidArgumentError, UnknownNameError
from pulslam.reward import dasl_reward, pur_reward
from pulslam.slam.base import backend_names


@pytest.mark.parametrize("backend", backend_names())
def test_gymnasium_and_sb3_checkers(backend: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "no spec" / Dict-obs advice warnings
        gym_check_env(ExplorationEnv(two_rooms(), backend=backend, seed=0,
                                     render_mode="rgb_array"), skip_render_check=False)
        sb3_check_env(ExplorationEnv(two_rooms(), backend=backend, seed=0), warn=True)


def test_spaces_and_first_observation() -> None:
    env = ExplorationEnv(two_rooms(), backend="oracle", seed=0)
    assert env.action_space == gym.spaces.Discrete(3)
    assert env.observation_space["lidar"].shape == (24,)
    assert env.observation_space["coverage"].shape == (1,)
    obs, info = env.reset()
    assert obs in env.observation_space
    # from (0.5, 1.0) beam 0 (+x) passes the door to the far wall's face at x = 3.95 m;
    # beam 6 (90°, +y) meets the top wall's face at y = 1.95 m, beam 12 (−x) the left one
    assert obs["lidar"][0] == pytest.approx(3.45 / 3.5, abs=0.01)
    assert obs["lidar"][6] == pytest.approx(0.95 / 3.5, abs=0.01)
    assert obs["lidar"][12] == pytest.approx(0.45 / 3.5, abs=0.01)
    assert obs["coverage"][0] == pytest.approx(info["coverage"], abs=1e-6)
    assert info["termination_reason"] is None and info["step"] == 0


def test_registered_with_time_limit() -> None:
    spec = gym.spec(ENV_ID)
    assert spec.max_episode_steps == 5000
    env = gym.make(ENV_ID, world=two_rooms(), backend="oracle", max_episode_steps=3, lsd=False)
    env.reset(seed=0)
    out = [env.step(0) for _ in range(3)]
    assert [o[2] for o in out] == [False, False, False]  # not terminated
    assert [o[3] for o in out] == [False, False, True]  # truncated by TimeLimit only


@pytest.mark.parametrize("reward", ["pur", "dasl"])
def test_wall_collision_ends_with_minus_100(reward: str) -> None:
    # 0.245 m from the wall at 4 cm per step: contact on step 7, before LSD could fire
    env = ExplorationEnv(box_world(start=(1.1, 0.75, 0.0)), backend="oracle", reward=reward,
                         seed=0)
    env.reset()
    for _ in range(20):
        _obs, r, term, trunc, info = env.step(0)
        if term:
            break
    assert term and not trunc
    assert info["termination_reason"] == "collision"
    assert r == -100.0 and info["reward_branch"] == "terminal"
    assert info["step"] == 7


def test_reward_in_info_matches_equations() -> None:
    for kind in ("pur", "dasl"):
        env = ExplorationEnv(two_rooms(), backend="odometry", reward=kind, lsd=False, seed=2)
        env.reset()
        branches = set()
        for k in range(40):
            _, r, term, _, info = env.step([0, 1, 0, 2][k % 4])
            if kind == "pur":
                expected = pur_reward(info["delta_area"], info["distance"], info["d_opt"], term)
            else:
                expected = dasl_reward(info["delta_area"], info["d_opt"], term)
            assert r == expected.total
            assert (info["reward_base"], info["reward_uncertainty"], info["path_penalty"]) == (
                expected.base, expected.uncertainty, expected.path_penalty)
            branches.add(info["reward_branch"])
            if term:
                break
        assert "progress" in branches


def test_lidar_static_with_paper_defaults_fires_after_omega_steps() -> None:
    # driving straight, consecutive 24-beam scans have cos > 0.98: F(t) rises after Ω = 10
    env = ExplorationEnv(box_world(), backend="oracle", seed=0)
    env.reset()
    for _ in range(10):
        _, r, term, _, info = env.step(0)
    assert term and info["termination_reason"] == "lidar_static" and r == -100.0
    assert info["lsd_counter"] == 10 and info["lsd_similarity"] > 0.98


def _circle_until_done(penalise: bool) -> tuple[float, dict]:
    # circling left (radius 0.5 m) in the left room: after one lap nothing new is seen
    overrides = ["lsd.window=1.0", "lsd.alpha=0.999999"]
    if penalise:
        overrides.append("reward.penalised_terminations=[collision,lidar_static,map_stagnation]")
    env = ExplorationEnv(two_rooms(), backend="oracle", seed=0, overrides=overrides)
    env.reset(options={"start": (1.0, 0.6, 0.0)})
    for _ in range(300):
        _, r, term, _, info = env.step(1)
        if term:
            break
    assert info["termination_reason"] == "map_stagnation"
    assert info["lsd_stagnant_time"] == pytest.approx(1.0)
    return r, info


def test_map_stagnation_on_circling_ends_without_the_crash_penalty() -> None:
    r, info = _circle_until_done(penalise=False)
    # the step's ordinary reward: the idle or progress branch of eq. 1 (with eq. 2's P_t)
    assert info["reward_branch"] in ("idle", "progress")
    base = 0.001 if info["reward_branch"] == "idle" else 1.0 + info["reward_uncertainty"]
    assert r == pytest.approx(base + info["path_penalty"])
    assert r > -1.0


def test_map_stagnation_penalised_when_listed() -> None:
    r, info = _circle_until_done(penalise=True)
    assert r == -100.0 and info["reward_branch"] == "terminal"


def test_lsd_off_and_success_coverage() -> None:
    env = ExplorationEnv(box_world(), backend="oracle", lsd=False, seed=0)
    env.reset()
    assert not any(env.step(0)[2] for _ in range(12))  # LSD off: no lidar_static
    env = ExplorationEnv(two_rooms(), backend="oracle", lsd=False, success_coverage=0.05,
                         seed=0)
    env.reset()
    _, r, term, trunc, info = env.step(0)
    assert term and not trunc and info["termination_reason"] == "success"
    assert r != -100.0 and info["reward_branch"] in ("progress", "idle")


@pytest.mark.parametrize("backend", backend_names())
def test_same_seed_same_episode_different_seed_differs(backend: str) -> None:
    actions = [0, 0, 1, 1, 0, 2, 2, 0, 1, 0, 0, 2]

    def episode(seed: int) -> list[tuple[np.ndarray, float, np.ndarray]]:
        env = ExplorationEnv(two_rooms(), backend=backend, lsd=False)
        obs, _ = env.reset(seed=seed)
        out = [(obs["lidar"].copy(), 0.0, np.zeros(3))]
        for a in actions:
            obs, r, _, _, info = env.step(a)
            out.append((obs["lidar"].copy(), r, info["estimated_pose"]))
        return out

    a, b, c = episode(11), episode(11), episode(12)
    for (la, ra, pa), (lb, rb, pb) in zip(a, b, strict=True):
        np.testing.assert_array_equal(la, lb)
        assert ra == rb
        np.testing.assert_array_equal(pa, pb)
    # lidar noise differs (and, for estimating backends, the estimate)
    assert any(not np.array_equal(la, lc) for (la, _, _), (lc, _, _) in zip(a, c, strict=True))
    if backend != "oracle":
        assert any(not np.array_equal(pa, pc)
                   for (_, _, pa), (_, _, pc) in zip(a, c, strict=True))


def test_constructor_seed_used_by_first_reset() -> None:
    e1 = ExplorationEnv(two_rooms(), backend="odometry", seed=4, lsd=False)
    e2 = ExplorationEnv(two_rooms(), backend="odometry", lsd=False)
    e1.reset()
    e2.reset(seed=4)
    np.testing.assert_array_equal(e1.step(0)[4]["estimated_pose"],
                                  e2.step(0)[4]["estimated_pose"])


def test_min_beam_sampling_and_n_beams() -> None:
    env = ExplorationEnv(two_rooms(), backend="oracle", n_beams=12, beam_sampling="min")
    obs, _ = env.reset(seed=0)
    assert obs["lidar"].shape == (12,)
    uni = ExplorationEnv(two_rooms(), backend="oracle", n_beams=12).reset(seed=0)[0]
    assert np.all(obs["lidar"] <= uni["lidar"] + 1e-7)


def test_render_rgb_array() -> None:
    env = ExplorationEnv(two_rooms(), backend="odometry", render_mode="rgb_array", lsd=False,
                         seed=0)
    env.reset()
    for a in [0, 0, 1, 1, 0]:
        env.step(a)
    img = env.render()
    assert img is not None and img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    assert max(img.shape[:2]) >= 400
    colours = {tuple(c) for c in img.reshape(-1, 3)[::7]}
    for rgb in [(255, 255, 255), (128, 128, 128), (0, 0, 0), (0, 170, 0), (30, 90, 255),
                (230, 30, 30)]:
        assert rgb in colours or np.any(np.all(img == rgb, axis=-1)), rgb
    assert ExplorationEnv(two_rooms(), backend="oracle").render() is None


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        (dict(world="no_such_world"), UnknownNameError, "env1"),
        (dict(backend="no_such_backend"), UnknownNameError, "oracle"),
        (dict(reward="entropy"), UnknownNameError, "pur, dasl"),
        (dict(overrides=["lsd.alpha=1.5"]), ConfigError, "lsd.alpha"),
        (dict(overrides=["lsd.omega=0"]), ConfigError, "lsd.omega"),
        (dict(overrides=["lsd.window=0"]), ConfigError, "lsd.window"),
        (dict(dt=0.0), InvalidArgumentError, "dt"),
        (dict(dt=-0.2), InvalidArgumentError, "dt"),
        (dict(n_beams=0), InvalidArgumentError, "n_beams"),
        (dict(beam_sampling="max"), InvalidArgumentError, "beam_sampling"),
        (dict(success_coverage=1.5), InvalidArgumentError, "success_coverage"),
        (dict(render_mode="human"), InvalidArgumentError, "render_mode"),
    ],
)
def test_bad_arguments(kwargs: dict[str, object], exc: type[Exception], match: str) -> None:
    kw: dict[str, object] = {"world": two_rooms(), "backend": "oracle", **kwargs}
    with pytest.raises(exc, match=match):
        ExplorationEnv(**kw)  # type: ignore[arg-type]


def test_config_validation_and_bad_actions() -> None:
    with pytest.raises(ValueError, match="alpha"):
        PulslamConfig(lsd=LSDConfig(alpha=1.0))
    env = ExplorationEnv(two_rooms(), backend="oracle")
    env.reset(seed=0)
    for bad in [3, -1, 1.5, "0", None]:
        with pytest.raises(InvalidArgumentError, match="action"):
            env.step(bad)
    env.step(np.int64(2))  # numpy integers are valid actions


def test_dt_argument() -> None:
    env = ExplorationEnv(two_rooms(), backend="oracle", dt=0.1, lsd=False)
    env.reset(seed=0)
    info = env.step(0)[4]
    assert info["time"] == pytest.approx(0.1)
    assert info["distance"] == pytest.approx(0.02, rel=1e-6)
    assert not math.isnan(info["d_opt"])


def test_lsd_on_full_scan_option() -> None:
    from pulslam.observation import normalise_scan
    from pulslam.stagnation import cosine_similarity

    env = ExplorationEnv(two_rooms(), backend="oracle", overrides=["lsd.scan=full"], seed=0)
    env.reset()
    first = normalise_scan(env.run.last.scan.ranges, 3.5)
    info = env.step(0)[4]
    second = normalise_scan(env.run.last.scan.ranges, 3.5)
    assert info["lsd_similarity"] == pytest.approx(cosine_similarity(second, first), abs=1e-12)
    env = ExplorationEnv(two_rooms(), backend="oracle", seed=0)
    obs0, _ = env.reset()
    obs1, _, _, _, info = env.step(0)
    assert info["lsd_similarity"] == pytest.approx(
        cosine_similarity(obs1["lidar"].astype(np.float64), obs0["lidar"].astype(np.float64)),
        abs=1e-6)


def test_random_start_is_free_seeded_and_overridable() -> None:
    world = two_rooms()
    env = ExplorationEnv(world, backend="oracle", overrides=["env.start=random"])
    first = [env.reset(seed=s)[1]["true_pose"] for s in (1, 2, 1)]
    np.testing.assert_array_equal(first[0], first[2])
    assert not np.array_equal(first[0], first[1])
    for pose in first:
        assert world.is_free_pose(float(pose[0]), float(pose[1]), 0.4)
    # later resets without a seed continue the seeded stream: reproducible per constructor seed
    a = ExplorationEnv(world, backend="oracle", seed=7, overrides=["env.start=random"])
    b = ExplorationEnv(world, backend="oracle", seed=7, overrides=["env.start=random"])
    for _ in range(3):
        np.testing.assert_array_equal(a.reset()[1]["true_pose"], b.reset()[1]["true_pose"])
    # an explicit start wins
    _, info = env.reset(seed=1, options={"start": (0.5, 1.0, 0.0)})
    np.testing.assert_allclose(info["true_pose"], (0.5, 1.0, 0.0))


def test_free_coverage_ratio_counts_only_free_cells() -> None:
    world = two_rooms()
    known = ExplorationEnv(world, backend="oracle", seed=0)
    free = ExplorationEnv(world, backend="oracle", seed=0, overrides=["env.coverage_ratio=free"])
    obs_k, _ = known.reset(seed=0)
    obs_f, _ = free.reset(seed=0)
    for _ in range(15):
        grid = free.run.backend.grid
        expected = np.count_nonzero(grid.free_mask()) * grid.resolution**2 / world.free_area
        assert float(obs_f["coverage"][0]) == pytest.approx(min(expected, 1.0), rel=1e-6)
        # walls are known but not free: the free ratio is the smaller one
        assert float(obs_f["coverage"][0]) < float(obs_k["coverage"][0])
        obs_k, *_ = known.step(0)
        obs_f, *_ = free.step(0)


def test_collision_clearance_ends_the_episode_before_contact() -> None:
    # box: inner faces at 0.05 and 1.45 m; start (0.75, 0.75) heading +x toward the wall
    contact = ExplorationEnv(box_world(), backend="oracle", lsd=False, seed=0)
    margin = ExplorationEnv(box_world(), backend="oracle", lsd=False, seed=0,
                            overrides=["env.collision_clearance=0.2"])
    ends = []
    for env in (contact, margin):
        env.reset(seed=0)
        steps = 0
        term = False
        while not term and steps < 100:
            _, r, term, _, info = env.step(0)
            steps += 1
        assert info["termination_reason"] == "collision" and r == -100.0
        ends.append((steps, float(info["true_pose"][0]), info["collided"]))
    (n_contact, _, hit_contact), (n_margin, x_margin, hit_margin) = ends
    assert hit_contact and not hit_margin
    assert n_margin < n_contact
    # the footprint (r 0.105) came within 0.2 m of the face at 1.45 m, but did not touch it
    assert 1.45 - 0.105 - 0.2 <= x_margin < 1.45 - 0.105


@pytest.mark.parametrize("reward_floor,lsd_floor", [(1000.0, 1000.0), (1000.0, 0.0),
                                                     (0.0, 1000.0)])
def test_increment_floors_apply_to_reward_and_lsd(reward_floor: float, lsd_floor: float) -> None:
    # Two envs on the same seeded drive: without floors the first steps reveal new area
    # (progress branch, no stagnation). A reward floor above every step's Δc_t gives eq. 1's
    # idle branch with eq. 2's path penalty; an LSD floor makes LSD see no expansion, so map
    # stagnation fires after T = 1 s = 5 steps.
    common = ["lsd.window=1.0", "lsd.alpha=0.999999"]
    plain = ExplorationEnv(two_rooms(), backend="oracle", seed=0, overrides=common)
    floored = ExplorationEnv(two_rooms(), backend="oracle", seed=0, overrides=[
        *common, f"reward.increment_floor={reward_floor}", f"lsd.increment_floor={lsd_floor}"])
    plain.reset()
    floored.reset()
    for k in range(5):
        _, r0, term0, _, info0 = plain.step(0)
        _, r1, term1, _, info1 = floored.step(0)
        assert info0["delta_area"] == info1["delta_area"] > 0.0  # the same drive
        assert info0["reward_branch"] == "progress" and not term0 and r0 > 1.0
        if reward_floor:
            expected = pur_reward(0.0, info1["distance"], info1["d_opt"], False)
            assert info1["reward_branch"] == "idle" and r1 == expected.total
            assert r1 == pytest.approx(0.001 - 0.1 * info1["distance"])
        else:
            assert info1["reward_branch"] == "progress" and r1 == r0
        assert term1 == (bool(lsd_floor) and k == 4)
    assert info1["termination_reason"] == ("map_stagnation" if lsd_floor else None)


def test_floored_increment() -> None:
    from pulslam.reward import floored_increment

    assert floored_increment(0.0075, 0.0) == 0.0075
    assert floored_increment(0.0075, 0.025) == 0.0
    assert floored_increment(0.025, 0.025) == 0.0  # "at or below" the floor
    assert floored_increment(0.0275, 0.025) == 0.0275
    assert floored_increment(-0.01, 0.025) == 0.0  # a re-rendered map losing a few cells
    assert floored_increment(-0.03, 0.025) == -0.03
    assert floored_increment(-0.01, 0.0) == -0.01  # no floor: Δc_t unchanged
    with pytest.raises(InvalidArgumentError, match="floor"):
        floored_increment(0.1, -1.0)
    with pytest.raises(ConfigError, match="increment_floor"):
        ExplorationEnv(two_rooms(), backend="oracle", overrides=["lsd.increment_floor=-1"])


def test_lsd_window_in_steps_uses_the_env_control_period() -> None:
    env = ExplorationEnv(two_rooms(), backend="oracle", seed=0, dt=0.1, overrides=[
        "lsd.window=5", "lsd.window_unit=steps", "lsd.alpha=0.999999",
        "lsd.increment_floor=1000"])
    assert env.lsd.map.window == pytest.approx(0.5)  # 5 steps of 0.1 s
    env.reset()
    ends = [env.step(0)[2] for _ in range(5)]
    assert ends == [False] * 4 + [True]

"""The one agent step: actions, observation kinds, the frontier guide, LSD's frontier reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pulslam.agent import (
    EXPLORED,
    Agent,
    _FrontierProgress,
    action_commands,
    observation_space,
)
from pulslam.config import load_config
from pulslam.env import ExplorationEnv
from pulslam.errors import InvalidArgumentError
from pulslam.reward import reward_from_config
from pulslam.run import ExplorationRun
from pulslam.sims.world import make_world

FRONTIER = ["env.observation=frontier", "env.actions=extended", "lsd.reference=frontier",
            "lsd.lidar_detector=false"]


def _corridor(length: float = 10.0, width: float = 1.5, res: float = 0.05):
    """A walled corridor along +x, the start at its west end facing north (+y)."""
    rows, cols = round(width / res) + 4, round(length / res) + 4
    occ = np.zeros((rows, cols), dtype=bool)
    occ[:2, :] = occ[-2:, :] = occ[:, :2] = occ[:, -2:] = True
    start = [[0.6, width / 2 + 0.1, math.pi / 2]]
    return make_world("corridor", occ, res, (0.0, 0.0), start_poses=start)


def test_action_sets_are_the_papers_arcs_plus_in_place_turns() -> None:
    paper = load_config()
    assert action_commands(paper) == ((0.2, 0.0), (0.2, 0.4), (0.2, -0.4))
    ext = load_config(overrides=["env.actions=extended", "env.spin_rate=0.9"])
    assert action_commands(ext) == ((0.2, 0.0), (0.2, 0.4), (0.2, -0.4), (0.0, 0.9),
                                    (0.0, -0.9))


def test_observation_spaces_per_kind() -> None:
    paper = observation_space(load_config())
    assert set(paper.spaces) == {"lidar", "coverage"} and paper["lidar"].shape == (24,)
    frontier = observation_space(load_config(overrides=["env.observation=frontier"]))
    assert frontier["guide"].shape == (4,)


def test_invalid_actions_are_refused_naming_the_valid_ones() -> None:
    cfg = load_config(overrides=["env.actions=extended"])
    agent = Agent(cfg, _corridor(), 0.2)
    assert agent.command(4) == (0.0, -0.8)
    with pytest.raises(InvalidArgumentError, match="4 \\(spin_right\\)"):
        agent.command(5)


def test_the_guide_points_down_the_corridor_from_the_slam_map() -> None:
    cfg = load_config(overrides=FRONTIER)
    world = _corridor()
    run = ExplorationRun(world, "oracle", cfg, seed=0)
    run.reset(seed=0)
    agent = Agent(cfg, world, run.dt)
    obs = agent.reset(run).observation
    state = agent.guide.state
    # facing north in an east-west corridor whose unexplored end lies east: turn right
    assert state.has_goal and not state.finished
    assert state.bearing == pytest.approx(-math.pi / 2, abs=0.35)
    assert 2.0 < state.distance < 10.0
    cos_b, sin_b, scaled, no_goal = obs["guide"]
    assert (cos_b, sin_b) == pytest.approx((math.cos(state.bearing), math.sin(state.bearing)),
                                           abs=1e-6)
    assert scaled == pytest.approx(min(state.distance / 5.0, 1.0), abs=1e-6)
    assert no_goal == 0.0


def test_a_room_seen_whole_from_the_start_ends_as_explored() -> None:
    res = 0.05
    occ = np.zeros((44, 44), dtype=bool)
    occ[:2, :] = occ[-2:, :] = occ[:, :2] = occ[:, -2:] = True
    world = make_world("box", occ, res, (0.0, 0.0), start_poses=[[1.1, 1.1, 0.0]])
    env = ExplorationEnv(world, backend="oracle", config=load_config(overrides=FRONTIER))
    env.reset(seed=0)
    reasons = []
    for _ in range(40):
        *_, terminated, _, info = env.step(3)  # turn in place: sees every wall
        reasons.append(info["termination_reason"])
        if terminated:
            break
    assert reasons[-1] == EXPLORED
    assert info["guide_finished"] and env.run.completeness() > 0.99


def test_frontier_progress_window_by_hand() -> None:
    p = _FrontierProgress(window=1.0, distance=0.3)
    assert p.update(0.0, 1, 5.0, True) is False  # nothing to compare yet
    assert p.update(0.5, 1, 4.8, True) is False  # 0.2 m < 0.3 m
    assert p.update(1.0, 1, 4.6, True) is True   # 0.4 m within the window
    assert p.update(2.0, 1, 4.6, True) is False  # window now holds 4.6 → 4.6 only
    assert p.update(2.2, 2, 7.0, True) is True   # a new goal within the window
    assert p.update(2.4, 2, 7.0, False) is False  # no goal: no progress


@pytest.mark.parametrize("route_changes", [True, False])
def test_a_longer_replanned_path_to_the_same_goal_is_a_new_route(route_changes: bool) -> None:
    """Driving 6 m towards goal 1, then a replan finds the route blocked (the path jumps from
    8.2 to 14.1 m): with route changes that is a new route within the window; without, the
    window compares 14.1 m with where it started and sees no progress."""
    p = _FrontierProgress(window=2.0, distance=0.3, route_changes=route_changes)
    for k in range(11):
        assert p.update(0.2 * k, 1, 10.0 - 0.2 * k, True) is (k >= 2)
    assert p.update(2.2, 1, 14.1, True) is route_changes
    assert p.update(4.4, 1, 14.1, True) is False  # the window holds the new route only
    assert p.update(4.6, 1, 14.5, True) is route_changes  # +0.4 m: another route
    assert p.update(6.8, 1, 14.6, True) is False  # +0.1 m is not: no progress on it


def test_an_in_place_turn_restarts_the_lidar_static_count() -> None:
    cfg = load_config(overrides=["env.actions=extended", "lsd.alpha=0.5"])
    env = ExplorationEnv(_corridor(), backend="oracle", config=cfg)
    env.reset(seed=0)
    for _ in range(3):
        *_, info = env.step(0)
    assert info["lsd_counter"] == 3  # α = 0.5: every forward frame counts as static
    *_, info = env.step(3)
    assert info["lsd_counter"] == 0


def test_without_the_lidar_detector_only_map_stagnation_ends_an_episode() -> None:
    cfg = load_config(overrides=["lsd.alpha=0.5", "lsd.lidar_detector=false"])
    env = ExplorationEnv(_corridor(), backend="oracle", config=cfg)
    env.reset(seed=0)
    for _ in range(15):  # Ω = 10 similar frames would have fired with the detector on
        *_, terminated, _, info = env.step(0)
        assert not terminated, info["termination_reason"]


@pytest.mark.parametrize(("scale", "d_opt"), [(1.0, 2e-4), (5e-4, 2e-4), (5e-4, 2e-3)])
def test_uncertainty_scale_multiplies_eta(scale: float, d_opt: float) -> None:
    cfg = load_config(overrides=[f"reward.uncertainty_scale={scale}"])
    terms = reward_from_config("pur", 0.1, 0.04, d_opt, False, cfg.reward)
    assert terms.uncertainty == pytest.approx(math.tanh(scale / d_opt), rel=1e-12)
    assert terms.total == pytest.approx(1.0 + math.tanh(scale / d_opt), rel=1e-12)


def test_a_world_distribution_keeps_a_world_for_world_episodes_resets() -> None:
    cfg = load_config(overrides=["env.world_episodes=2"])
    env = ExplorationEnv("generated:house", backend="oracle", config=cfg)
    _, info = env.reset(seed=3)
    names = [info["world"]]
    for _ in range(4):
        _, info = env.reset()
        names.append(info["world"])
    assert names[0].startswith("generated:house/")
    assert names[1] == names[0] and names[2] != names[1] and names[3] == names[2]
    _, again = ExplorationEnv("generated:house", backend="oracle", config=cfg).reset(seed=3)
    assert again["world"] == names[0]  # the draw is seeded


def test_world_sources_from_specs() -> None:
    from pulslam.worldsource import resolve_world_source

    fixed = resolve_world_source("env2")
    assert not fixed.is_distribution and fixed.world.name == "env2"
    single = resolve_world_source("generated:rooms/1000003")
    assert not single.is_distribution and single.world.name == "generated:rooms/1000003"
    mix = resolve_world_source("generated:house,env1")
    assert mix.is_distribution
    rng = np.random.default_rng(0)
    names = {mix.sample(rng).name.split("/")[0] for _ in range(12)}
    assert names == {"generated:house", "env1"}
    with pytest.raises(InvalidArgumentError, match="empty entry"):
        resolve_world_source("generated:house,")


def test_coarse_state_pools_occupied_over_free_over_unknown() -> None:
    from pulslam.guide import coarse_state, known_window

    s = np.full((3, 5), -1, dtype=np.int8)
    s[0, 0] = 0          # block (0,0): free
    s[0, 2], s[1, 3] = 0, 100  # block (0,1): occupied wins
    s[2, 4] = 0          # block (1,2): padded with unknown, free
    out = coarse_state(s, 2)
    np.testing.assert_array_equal(out, np.array([[0, 100, -1], [-1, -1, 0]], dtype=np.int8))
    assert known_window(s, 1) == (0, 3, 0, 5)
    t = np.full((10, 10), -1, dtype=np.int8)
    t[4:6, 3:5] = 0
    assert known_window(t, 2) == (2, 8, 1, 7)
    assert known_window(np.full((4, 4), -1, dtype=np.int8), 2) == (0, 4, 0, 4)


@pytest.mark.parametrize("factor", [2, 3, 4])
def test_coarse_state_equals_the_block_rule_cell_by_cell(factor: int) -> None:
    """The strided-view pooling against the rule applied block by block, on random rasters
    whose sides are not multiples of the factor (values ≥ 50 count as occupied; factor 1
    returns the raster itself)."""
    from pulslam.guide import coarse_state

    rng = np.random.default_rng(factor)
    values = np.array([-1, 0, 49, 50, 100], dtype=np.int8)
    for shape in [(7, 5), (1, 1), (13, 29), (40, 33)]:
        s = rng.choice(values, size=shape, p=[0.5, 0.3, 0.05, 0.05, 0.1])
        out = coarse_state(s, factor)
        rows, cols = -(-shape[0] // factor), -(-shape[1] // factor)
        assert out.shape == (rows, cols)
        for r in range(rows):
            for c in range(cols):
                block = s[r * factor:(r + 1) * factor, c * factor:(c + 1) * factor]
                want = 100 if (block >= 50).any() else 0 if (block == 0).any() else -1
                assert out[r, c] == want, (shape, r, c)


def test_a_robot_that_only_turns_in_place_is_stagnant_not_explored() -> None:
    cfg = load_config(overrides=[*FRONTIER, "lsd.window=4"])
    env = ExplorationEnv(_corridor(), backend="oracle", config=cfg)
    env.reset(seed=0)
    reasons = []
    for _ in range(60):
        *_, terminated, _, info = env.step(3)
        reasons.append(info["termination_reason"])
        if terminated:
            break
    # the corridor's east end stays unexplored: the guide keeps its goal (never "explored"),
    # the map stops growing and the path does not shrink, so LSD ends the episode once the
    # 4 s window is full of stagnant, commanded steps
    assert reasons[-1] == "map_stagnation"
    assert env.agent.guide.state.has_goal and env.run.completeness() < 0.6


def test_the_shield_turns_in_place_instead_of_driving_into_a_wall() -> None:
    cfg = load_config(overrides=["env.actions=extended", "env.shield=true"])
    world = _corridor(length=3.0)  # facing north, the north wall 0.75 m - 0.1 m ahead
    run = ExplorationRun(world, "oracle", cfg, seed=0, start=(0.6, 1.15, math.pi / 2))
    run.reset(seed=0)
    agent = Agent(cfg, world, run.dt)
    agent.reset(run)
    # the wall is 0.4 m ahead of the centre: 0.2 m/s for 0.4 s leaves 0.32 m > 0.155 m
    assert agent.command(0) == (0.2, 0.0) and not agent.shielded
    run2 = ExplorationRun(world, "oracle", cfg, seed=0, start=(0.6, 1.4, math.pi / 2))
    run2.reset(seed=0)
    agent.reset(run2)  # 0.15 m ahead of the centre: within the footprint + margin
    v, w = agent.command(0)
    assert agent.shielded and v == 0.0 and abs(w) == 0.8
    assert agent.command(3) == (0.0, 0.8)  # turning in place is never vetoed
    with pytest.raises(InvalidArgumentError, match=r"env\.shield needs"):
        Agent(load_config(overrides=["env.shield=true"]), world, 0.2)


@pytest.mark.parametrize("sticky", [True, False])
def test_the_shield_keeps_its_turn_while_it_keeps_refusing(sticky: bool) -> None:
    """The guide's bearing flips sign each step (path straight ahead, the robot dithering):
    a sticky shield keeps the direction it chose until a command is not refused."""
    from pulslam.guide import GuideState

    cfg = load_config(overrides=["env.actions=extended", "env.shield=true",
                                 "env.observation=frontier",
                                 f"env.shield_sticky={str(sticky).lower()}"])
    world = _corridor(length=3.0)
    run = ExplorationRun(world, "oracle", cfg, seed=0, start=(0.6, 1.4, math.pi / 2))
    run.reset(seed=0)
    agent = Agent(cfg, world, run.dt)
    agent.reset(run)  # the north wall 0.15 m ahead of the centre: forward is refused
    assert agent.guide is not None
    turns = []
    for bearing in (0.05, -0.05, 0.05, -0.05):
        agent.guide.state = GuideState(bearing, 2.0, True, False, 1)
        v, w = agent.command(0)
        assert agent.shielded and v == 0.0
        turns.append(w)
    assert turns == ([0.8] * 4 if sticky else [0.8, -0.8, 0.8, -0.8])
    assert agent.command(4) == (0.0, -0.8) and not agent.shielded  # not refused: run ends
    agent.guide.state = GuideState(-0.05, 2.0, True, False, 1)
    assert agent.command(0) == (0.0, -0.8)  # a new run of refusals chooses again


def _along_the_south_wall(cfg, gap: float, heading: float = 0.0):
    """Agent and run facing east (or ``heading``) with the corridor's south face ``gap`` m
    right of the centre."""
    world = _corridor(length=3.0)
    run = ExplorationRun(world, "oracle", cfg, seed=0, start=(1.5, 0.1 + gap, heading))
    run.reset(seed=0)
    agent = Agent(cfg, world, run.dt)
    agent.reset(run)
    return agent


@pytest.mark.parametrize("receding", [True, False])
def test_inside_the_margin_the_shield_lets_the_robot_drive_along_a_wall(receding: bool) -> None:
    """0.15 m from the wall (inside 0.105 m footprint + 0.05 m margin): driving along it keeps
    that clearance and the left arc moves away, so only the old rule refuses them; heading
    0.3 rad into the wall, 0.08 m of driving comes 2.4 cm closer and both rules refuse it."""
    cfg = load_config(overrides=["env.actions=extended", "env.shield=true",
                                 "sim.lidar.noise=none",
                                 f"env.shield_receding={str(receding).lower()}"])
    agent = _along_the_south_wall(cfg, 0.15)
    assert agent.command(0) == ((0.2, 0.0) if receding else (0.0, 0.8))
    assert agent.shielded is not receding
    assert (agent.command(1) == (0.2, 0.4)) is receding
    agent = _along_the_south_wall(cfg, 0.15, heading=-0.3)
    assert agent.command(0)[0] == 0.0 and agent.shielded


def test_the_shield_keeps_a_floor_of_collision_clearance_plus_tolerance() -> None:
    """With ``collision_clearance`` 0.03 (the shipped policies'), at 0.14 m the footprint is
    within 0.105 + 0.03 + 0.01 (tolerance) of the wall: even driving along it is refused."""
    cfg = load_config(overrides=["env.actions=extended", "env.shield=true",
                                 "sim.lidar.noise=none", "env.collision_clearance=0.03"])
    agent = _along_the_south_wall(cfg, 0.14)
    agent.command(0)
    assert agent.shielded
    agent = _along_the_south_wall(cfg, 0.148)
    assert agent.command(0) == (0.2, 0.0) and not agent.shielded


@pytest.mark.parametrize("intent", [True, False])
def test_a_refused_arc_turns_its_own_way_when_the_policy_changes_its_action(intent: bool) -> None:
    """A run of refusals started by the straight action with the guide's path slightly right
    turns right; when the policy then asks for the left arc (refused too), the shield turns
    left with ``shield_intent`` and keeps turning right without it."""
    from pulslam.guide import GuideState

    cfg = load_config(overrides=["env.actions=extended", "env.shield=true",
                                 "env.observation=frontier", "sim.lidar.noise=none",
                                 f"env.shield_intent={str(intent).lower()}"])
    world = _corridor(length=3.0)
    run = ExplorationRun(world, "oracle", cfg, seed=0, start=(0.6, 1.4, math.pi / 2))
    run.reset(seed=0)
    agent = Agent(cfg, world, run.dt)
    agent.reset(run)  # the north wall 0.2 m ahead: forward and both arcs come closer
    assert agent.guide is not None
    agent.guide.state = GuideState(-0.05, 2.0, True, False, 1)
    assert agent.command(0) == (0.0, -0.8)
    agent.guide.state = GuideState(0.6, 2.0, True, False, 1)
    assert agent.command(1) == ((0.0, 0.8) if intent else (0.0, -0.8))
    assert agent.command(1) == ((0.0, 0.8) if intent else (0.0, -0.8))  # the same action: kept
    assert agent.command(0) == ((0.0, 0.8) if intent else (0.0, -0.8))  # straight: bearing > 0

"""Frontier and RRT explorers on small real worlds, the registry and the episode loop."""

from __future__ import annotations

import numpy as np
import pytest

from pulslam.errors import DuplicateNameError, InvalidArgumentError, UnknownNameError
from pulslam.explore.base import Explorer, explorer_names, make_explorer, register_explorer
from pulslam.explore.frontier import FrontierExplorer
from pulslam.explore.rrt import RRTExplorer, information_gain, mean_shift
from pulslam.explore.runner import run_episode
from pulslam.run import ExplorationRun


def _episode(world: str, method: str, backend: str = "oracle", seed: int = 0,
             max_time: float = 400.0):  # type: ignore[no-untyped-def]
    run = ExplorationRun(world, backend=backend, seed=seed)
    run.reset(seed=seed)
    explorer = make_explorer(method, seed=seed)
    return run, explorer, run_episode(run, explorer, max_time=max_time)


def test_registry_names_unknown_and_duplicates() -> None:
    assert {"frontier", "rrt"} <= set(explorer_names())
    assert isinstance(make_explorer("frontier"), FrontierExplorer)
    assert isinstance(make_explorer("rrt", seed=1), RRTExplorer)
    assert isinstance(make_explorer("frontier"), Explorer)
    with pytest.raises(UnknownNameError, match=r"unknown exploration method 'nope'.*frontier"):
        make_explorer("nope")
    with pytest.raises(DuplicateNameError, match="frontier"):
        register_explorer("frontier")(lambda **_: FrontierExplorer())


@pytest.mark.parametrize("method", ["frontier", "rrt"])
def test_explorer_finishes_two_rooms_without_collision(two_rooms_world: str, method: str) -> None:
    run, _explorer, result = _episode(two_rooms_world, method)
    assert result.termination_reason == "finished"
    assert result.metrics.collisions == 0
    # Both rooms mapped (observed share ≥ 97 %; cells mapped free ≥ 90 %: wall-face cells of
    # the 5 cm SLAM grid count as occupied over the 2 cm world raster's free cells).
    assert result.metrics.completeness >= 0.97
    assert result.metrics.completeness_free >= 0.9
    assert np.max(run.true_path[:, 0]) > 2.9  # it went to the door
    assert result.metrics.time_s < 400.0


def test_unreachable_frontier_is_blacklisted_and_exploration_finishes(
    narrow_gap_world: str,
) -> None:
    run, explorer, result = _episode(narrow_gap_world, "frontier")
    assert isinstance(explorer, FrontierExplorer)
    assert result.termination_reason == "finished"
    assert result.metrics.collisions == 0
    # The robot never squeezed through the 0.28 m gap (its inflated footprint is 0.37 m).
    assert np.max(run.true_path[:, 0]) < 4.0 - 0.105
    # What it saw through the gap stays a frontier it cannot reach: its goal (the closest
    # reachable cell, in front of the gap) was reached without clearing it and blacklisted.
    assert any(f.centroid[0] > 4.0 for f in explorer.frontiers)
    assert any(3.3 < b[0] < 4.0 and 1.0 < b[1] < 1.5 for b in explorer.blacklist)


@pytest.mark.parametrize("method", ["frontier", "rrt"])
def test_same_seed_same_trajectory(two_rooms_world: str, method: str) -> None:
    paths = []
    for seed in (7, 7, 8):
        run, _, _ = _episode(two_rooms_world, method, backend="odometry", seed=seed,
                             max_time=12.0)
        paths.append(run.true_path)
    assert np.array_equal(paths[0], paths[1])
    assert paths[0].shape != paths[2].shape or not np.array_equal(paths[0], paths[2])


def test_time_cap_ends_with_timeout(two_rooms_world: str) -> None:
    run, _, result = _episode(two_rooms_world, "frontier", max_time=3.0)
    assert result.termination_reason == "timeout"
    assert result.metrics.time_s == pytest.approx(3.0)
    with pytest.raises(InvalidArgumentError, match="max_time"):
        run_episode(run, make_explorer("frontier"), max_time=0.0)


def test_start_without_reachable_free_space_is_an_error(tmp_path) -> None:  # type: ignore[no-untyped-def]
    closet = tmp_path / "closet.yaml"
    closet.write_text(
        "name: closet\nresolution: 0.02\n"
        "bounds: {xmin: 0.0, ymin: 0.0, xmax: 0.36, ymax: 0.36, wall_thickness: 0.1}\n"
        "starts:\n  - [0.18, 0.18, 0.0]\n"
    )
    run = ExplorationRun(str(closet), backend="oracle", seed=0)
    run.reset(seed=0)
    with pytest.raises(InvalidArgumentError, match="no reachable free space"):
        run_episode(run, make_explorer("frontier"), max_time=10.0)


def test_mean_shift_and_information_gain() -> None:
    pts = np.array([[0.0, 0.0], [0.1, 0.0], [0.0, 0.1], [3.0, 3.0], [3.1, 3.0]])
    centres = mean_shift(pts, 0.3)
    assert centres.shape == (2, 2)
    assert np.allclose(centres[0], [1 / 30, 1 / 30])
    assert np.allclose(centres[1], [3.05, 3.0])
    state = np.zeros((40, 40), dtype=np.int8)
    state[:, 30:] = -1  # unknown beyond x = 1.5 m
    gain = information_gain(state, 0.05, np.zeros(2), np.array([[1.525, 1.025]]), 0.5)
    # Unknown cells (cols ≥ 30) within 10 cells of cell (20, 30): a half disk, all visible.
    dr, dc = np.mgrid[-10:11, -10:11]
    expected = np.count_nonzero((dr**2 + dc**2 <= 100) & (dc >= 0)) * 0.05**2
    assert gain[0] == pytest.approx(expected)
    state[:, 29] = 100  # a wall in front: nothing visible behind it from x = 1.4 m
    gain = information_gain(state, 0.05, np.zeros(2), np.array([[1.375, 1.025]]), 0.5)
    assert gain[0] == 0.0


def test_rrt_revenue_and_busy_robot_hysteresis() -> None:
    from pulslam.explore.base import PlanContext
    from pulslam.explore.planning import build_costmap, dijkstra_field

    # A 10 m × 4 m known corridor (0.05 m cells) with unknown space behind both ends.
    state = np.zeros((80, 200), dtype=np.int8)
    state[0, :] = state[-1, :] = 100
    state[1:-1, :10] = -1
    state[1:-1, 190:] = -1
    cm = build_costmap(state, 0.05, np.zeros(2), 0.185)
    pose = np.array([6.0, 2.0, 0.0])
    field = dijkstra_field(cm, cm.world_to_cell(pose[:2]))
    ctx = PlanContext(state, cm, field, cm.world_to_cell(pose[:2]), pose, 0.0)
    explorer = RRTExplorer(seed=0)
    left, right = np.array([0.52, 2.0]), np.array([9.48, 2.0])
    explorer.detections = [left, right]
    goals = explorer.choose_goals(ctx)
    assert len(goals) == 2
    # Same information gain; the right end is nearer (3.5 m vs 5.5 m): it wins.
    first = cm.cell_to_world(goals[0][0])
    assert first[0] > 8.5
    # Busy with a target at the left end, the left end's gain is doubled and wins.
    explorer.detections = [left, right]
    explorer.goal = np.array([0.9, 2.0])
    explorer.target = left.copy()
    goals = explorer.choose_goals(ctx)
    assert cm.cell_to_world(goals[0][0])[0] < 1.5


def test_explorer_without_progress_is_ended_by_the_time_cap(two_rooms_world: str) -> None:
    from pulslam.config import load_config

    # An RRT that never gives up waiting for new frontier points stops making progress
    # once the rooms are mapped; the common cap ends it.
    cfg = load_config(None, ("explore.rrt.finish_after=100000",))
    run = ExplorationRun(two_rooms_world, backend="oracle", seed=0, config=cfg)
    run.reset(seed=0)
    result = run_episode(run, make_explorer("rrt", cfg, seed=0), max_time=120.0)
    assert result.termination_reason == "timeout"
    assert result.metrics.time_s == pytest.approx(120.0)
    assert result.metrics.collisions == 0

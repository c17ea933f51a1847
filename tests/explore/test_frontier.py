"""Wavefront frontier detection on hand-made grids and explore_lite's goal cost."""

from __future__ import annotations

import numpy as np
import pytest

from pulslam.explore.frontier import (
    detect_frontiers,
    frontier_cost,
    frontier_goals,
    frontier_mask_reference,
)
from pulslam.explore.planning import build_costmap, dijkstra_field

RES = 0.05


def _room(h: int = 30, w: int = 30) -> np.ndarray:
    """A walled room, everything inside known free."""
    s = np.zeros((h, w), dtype=np.int8)
    s[0, :] = s[-1, :] = s[:, 0] = s[:, -1] = 100
    return s


def test_fully_explored_room_has_no_frontier() -> None:
    assert detect_frontiers(_room(), np.array([15, 15]), RES, np.zeros(2)) == []


def test_one_room_with_an_unknown_half() -> None:
    s = _room()
    s[1:-1, 20:-1] = -1  # columns 20..28 of the interior never observed
    fr = detect_frontiers(s, np.array([15, 5]), RES, np.zeros(2))
    assert len(fr) == 1
    cells = {tuple(c) for c in fr[0].cells}
    # Frontier = unknown cells 4-adjacent to free: column 20, rows 1..28.
    assert cells == {(r, 20) for r in range(1, 29)}
    assert fr[0].size == 28
    assert fr[0].centroid == pytest.approx([(20 + 0.5) * RES, (1 + 28) / 2 * RES + 0.5 * RES])


def test_free_space_reaching_the_grid_edge_keeps_its_frontier() -> None:
    # a corridor mapped up to the grid's last column (rays ending at their maximum range
    # on the edge cell): beyond it is unknown, so a frontier lies along that edge
    s = np.full((12, 40), -1, dtype=np.int8)
    s[2:10, :] = 0
    s[2, :] = s[9, :] = 100
    s[:, 0] = 100
    fr = detect_frontiers(s, np.array([5, 5]), RES, np.zeros(2))
    assert len(fr) == 1
    assert {tuple(c) for c in fr[0].cells} == {(r, 39) for r in range(3, 9)}
    assert fr[0].centroid == pytest.approx([39.5 * RES, 6.0 * RES])
    # and it is the goal: a reachable cell next to the edge
    costmap = build_costmap(s, RES, np.zeros(2), 0.05)
    field = dijkstra_field(costmap, np.array([5, 5]))
    goals = frontier_goals(fr, field.distance, costmap.traversable, RES, 0.6)
    assert len(goals) == 1 and goals[0][1][1] >= 39 - 0.6 / RES


def test_two_rooms_with_a_door() -> None:
    # Left room known, right room unknown behind a wall with a 6-cell door in rows 12..17.
    s = np.zeros((30, 50), dtype=np.int8)
    s[0, :] = s[-1, :] = s[:, 0] = s[:, -1] = 100
    s[:, 25] = 100
    s[12:18, 25] = 0
    s[1:-1, 26:-1] = -1
    fr = detect_frontiers(s, np.array([5, 5]), RES, np.zeros(2))
    assert len(fr) == 1
    cells = {tuple(c) for c in fr[0].cells}
    # Unknown cells 4-adjacent to the door cells.
    assert cells == {(r, 26) for r in range(12, 18)}
    # A frontier in an unreachable free pocket (not connected to the robot) is not found.
    s2 = s.copy()
    s2[12:18, 25] = 100
    assert detect_frontiers(s2, np.array([5, 5]), RES, np.zeros(2)) == []


def test_min_size_and_clusters_are_8_connected() -> None:
    s = _room(20, 20)
    s[5, 5] = -1  # a single unknown cell: a one-cell frontier
    s[10:12, 10:12] = -1  # a 2×2 unknown block: 4 frontier cells
    fr = detect_frontiers(s, np.array([15, 15]), RES, np.zeros(2))
    assert sorted(f.size for f in fr) == [1, 4]
    fr = detect_frontiers(s, np.array([15, 15]), RES, np.zeros(2), min_size_cells=2)
    assert [f.size for f in fr] == [4]


def test_wfd_kernel_equals_whole_image_reference() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        s = rng.choice(np.array([-1, 0, 100], dtype=np.int8), size=(25, 31), p=[0.3, 0.55, 0.15])
        s[12, 15] = 0
        fr = detect_frontiers(s, np.array([12, 15]), RES, np.zeros(2))
        mask = np.zeros(s.shape, dtype=bool)
        for f in fr:
            mask[f.cells[:, 0], f.cells[:, 1]] = True
        assert np.array_equal(mask, frontier_mask_reference(s, np.array([12, 15])))


def test_goal_choice_prefers_the_bigger_frontier_and_uses_path_distance() -> None:
    s = np.zeros((40, 60), dtype=np.int8)
    s[0, :] = s[-1, :] = s[:, 0] = s[:, -1] = 100
    s[1:4, 5:10] = -1  # small frontier near the robot (5 + 3 cells)
    s[1:-1, 50:-1] = -1  # a long frontier far away
    cm = build_costmap(s, RES, np.zeros(2), 0.1)
    field = dijkstra_field(cm, np.array([20, 10]))
    fr = detect_frontiers(s, np.array([20, 10]), RES, np.zeros(2))
    goals = frontier_goals(fr, field.distance, cm.traversable, RES, 0.3)
    assert len(goals) == 2
    costs = [frontier_cost(d, f.size, RES, 1e-3, 1.0) for f, _, d in goals]
    best = goals[int(np.argmin(costs))]
    assert best[0].size == 38  # rows 1..38 of column 50
    # Its goal cell is reachable, within 0.3 m of the frontier, and its distance is the
    # Dijkstra path distance (longer than the straight line).
    f, cell, d = best
    assert np.isfinite(field.distance[cell[0], cell[1]])
    assert np.min(np.hypot(*(f.cells - cell).T)) * RES <= 0.3 + 1e-9
    assert d == pytest.approx(field.distance[cell[0], cell[1]])
    assert d >= np.hypot(*(cell - np.array([20, 10]))) * RES - 1e-9
    # explore_lite's cost formula.
    assert frontier_cost(2.0, 10, RES, 1e-3, 1.0) == pytest.approx(1e-3 * 2 * RES - 10 * RES)

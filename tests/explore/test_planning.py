"""Costmap, A*/Dijkstra against a brute-force shortest path, smoothing and pure pursuit."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import lil_matrix
from scipy.sparse.csgraph import dijkstra as csgraph_dijkstra

from pulslam.errors import InvalidArgumentError
from pulslam.explore.planning import (
    PurePursuit,
    astar,
    build_costmap,
    dijkstra_field,
    line_cells,
    path_cost,
    scan_blocks_forward,
    smooth_path,
)
from pulslam.types import wrap_angle


def _brute_force(cost: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    """All-pairs-free reference: scipy's Dijkstra on an explicit 8-connected graph."""
    h, w = cost.shape
    g = lil_matrix((h * w, h * w))
    for r in range(h):
        for c in range(w):
            if not np.isfinite(cost[r, c]):
                continue
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    if dr == dc == 0:
                        continue
                    r2, c2 = r + dr, c + dc
                    if not (0 <= r2 < h and 0 <= c2 < w) or not np.isfinite(cost[r2, c2]):
                        continue
                    if dr and dc and not (np.isfinite(cost[r, c2]) and np.isfinite(cost[r2, c])):
                        continue
                    g[r * w + c, r2 * w + c2] = math.hypot(dr, dc) * cost[r2, c2]
    d = csgraph_dijkstra(g.tocsr(), directed=True, indices=start[0] * w + start[1])
    return d.reshape(h, w)


@st.composite
def _grids(draw):  # type: ignore[no-untyped-def]
    h = draw(st.integers(3, 9))
    w = draw(st.integers(3, 9))
    seed = draw(st.integers(0, 10_000))
    rng = np.random.default_rng(seed)
    cost = 1.0 + 3.0 * rng.random((h, w))
    cost[rng.random((h, w)) < 0.25] = np.inf
    free = np.argwhere(np.isfinite(cost))
    if len(free) < 2:
        cost[0, 0] = cost[-1, -1] = 1.0
        free = np.argwhere(np.isfinite(cost))
    i, j = rng.choice(len(free), size=2, replace=False)
    return cost, tuple(free[i]), tuple(free[j])


def _as_costmap(cost: np.ndarray):  # type: ignore[no-untyped-def]
    state = np.zeros(cost.shape, dtype=np.int8)
    cm = build_costmap(state, 0.05, np.zeros(2), 0.0)
    return type(cm)(cost=cost, obstacle_distance=cm.obstacle_distance, resolution=0.05,
                    origin=np.zeros(2))


@settings(max_examples=40, deadline=None)
@given(_grids())
def test_astar_and_dijkstra_equal_brute_force(case) -> None:  # type: ignore[no-untyped-def]
    cost, start, goal = case
    cm = _as_costmap(cost)
    ref = _brute_force(cost, start)
    field = dijkstra_field(cm, np.array(start))
    both_inf = np.isinf(ref) & np.isinf(field.distance)
    assert np.allclose(np.where(both_inf, 0, field.distance), np.where(both_inf, 0, ref * 0.05))
    path = astar(cm, np.array(start), np.array(goal))
    if np.isinf(ref[goal]):
        assert path is None
    else:
        assert path is not None
        assert tuple(path[0]) == start and tuple(path[-1]) == goal
        assert path_cost(cm, path) == pytest.approx(ref[goal], rel=1e-9, abs=1e-9)
        dpath = field.path_to(np.array(goal))
        assert dpath is not None and path_cost(cm, dpath) == pytest.approx(ref[goal])


def test_costmap_inflation_and_unknown() -> None:
    state = np.zeros((20, 20), dtype=np.int8)
    state[10, 10] = 100
    state[0, :] = -1
    cm = build_costmap(state, 0.05, np.zeros(2), inflation_radius=0.1)
    # Cells whose centre is ≤ 0.1 m (2 cells) from the obstacle are lethal, 3 cells away not.
    assert np.isinf(cm.cost[10, 12]) and np.isinf(cm.cost[12, 10]) and np.isinf(cm.cost[11, 11])
    assert np.isfinite(cm.cost[10, 13]) and np.isinf(cm.cost[0, 5])
    assert cm.cost[10, 13] == pytest.approx(1 + 3 * math.exp(-5 * 0.05))
    cm2 = build_costmap(state, 0.05, np.zeros(2), 0.1, unknown_traversable=True)
    assert np.isfinite(cm2.cost[0, 5])


def test_astar_straight_line_length_and_bad_goals() -> None:
    state = np.zeros((30, 30), dtype=np.int8)
    state[:, 15] = 100
    state[25:, 15] = 0  # a gap at the top
    cm = build_costmap(state, 0.1, np.array([-1.0, 2.0]), 0.0, cost_weight=0.0)
    path = astar(cm, np.array([5, 2]), np.array([5, 10]))
    assert path is not None and len(path) == 9 and path_cost(cm, path) == pytest.approx(8.0)
    # Detour through the gap: must pass a cell of row ≥ 25 in column 15.
    around = astar(cm, np.array([5, 5]), np.array([5, 25]))
    assert around is not None and any(r >= 25 and c == 15 for r, c in around)
    with pytest.raises(InvalidArgumentError, match="goal cell"):
        astar(cm, np.array([5, 5]), np.array([5, 15]))  # inside the wall
    with pytest.raises(InvalidArgumentError, match="outside"):
        astar(cm, np.array([5, 5]), np.array([50, 5]))
    walled = state.copy()
    walled[25:, 15] = 100
    cm3 = build_costmap(walled, 0.1, np.zeros(2), 0.0)
    assert astar(cm3, np.array([5, 5]), np.array([5, 25])) is None


def test_smooth_path_straightens_and_keeps_clearance() -> None:
    state = np.zeros((40, 40), dtype=np.int8)
    state[15:25, 18:22] = 100
    cm = build_costmap(state, 0.05, np.zeros(2), 0.15)
    cells = astar(cm, np.array([20, 2]), np.array([20, 37]))
    assert cells is not None
    pts = smooth_path(cm, cells)
    assert 2 <= len(pts) < len(cells)
    assert np.allclose(pts[0], cm.cell_to_world(cells[0]))
    assert np.allclose(pts[-1], cm.cell_to_world(cells[-1]))
    for a, b in itertools.pairwise(pts):
        line = line_cells(cm.world_to_cell(a), cm.world_to_cell(b))
        assert np.all(np.isfinite(cm.cost[line[:, 0], line[:, 1]]))


def _simulate(follower: PurePursuit, pose: np.ndarray, steps: int, dt: float = 0.2):  # type: ignore[no-untyped-def]
    trace = [pose.copy()]
    for _ in range(steps):
        cmd = follower.command(pose)
        if cmd is None:
            return pose, trace, True
        v, w = cmd
        assert 0 <= v <= follower.max_linear_speed + 1e-12
        assert abs(w) <= follower.max_angular_speed + 1e-12
        pose = np.array([pose[0] + v * math.cos(pose[2]) * dt,
                         pose[1] + v * math.sin(pose[2]) * dt,
                         wrap_angle(pose[2] + w * dt)])
        trace.append(pose.copy())
    return pose, trace, False


def test_pure_pursuit_reaches_goal_within_tolerance() -> None:
    follower = PurePursuit(max_linear_speed=0.2, max_angular_speed=1.0, lookahead=0.35,
                           goal_tolerance=0.1, rotate_threshold=0.8)
    follower.set_path(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]]))
    pose, trace, done = _simulate(follower, np.array([0.0, 0.0, math.pi]), 400)
    assert done and np.hypot(pose[0] - 2.0, pose[1] - 2.0) <= 0.1
    # It stays near the L-shaped path (max cross-track error) and turned in place at first.
    xy = np.array(trace)[:, :2]
    cross = np.minimum(np.abs(xy[:, 1]) + np.maximum(xy[:, 0] - 2.0, 0),
                       np.abs(xy[:, 0] - 2.0) + np.maximum(-xy[:, 1], 0))
    assert cross.max() < 0.25
    assert np.allclose(trace[1][:2], trace[0][:2])


def test_scan_blocks_forward() -> None:
    angles = np.linspace(-math.pi, math.pi, 360, endpoint=False)
    ranges = np.full(360, np.inf)
    assert not scan_blocks_forward(ranges, angles, 0.105, 0.05)
    ranges[180] = 0.14  # straight ahead (angle 0), 14 cm away
    assert scan_blocks_forward(ranges, angles, 0.105, 0.05)
    ranges[180] = np.inf
    ranges[90] = 0.12  # straight to the side: no block
    assert not scan_blocks_forward(ranges, angles, 0.105, 0.05)


def test_brushfire_equals_euclidean_distance_transform() -> None:
    from scipy import ndimage

    from pulslam.explore.planning import brushfire

    rng = np.random.default_rng(0)
    for _ in range(30):
        sources = rng.random((50, 60)) < rng.uniform(0.002, 0.05)
        sources[0, 0] = True
        dist, src = brushfire(sources, 15.0)
        ref = ndimage.distance_transform_edt(~sources)
        near = ref <= 15.0
        assert np.allclose(dist[near], ref[near])
        assert np.all(np.isinf(dist[~near])) and np.all(src[~near] == -1)
        # Each reached cell's source is a source cell at exactly that distance.
        rr, cc = np.nonzero(near)
        s = src[rr, cc]
        assert np.all(sources.ravel()[s])
        assert np.allclose(np.hypot(rr - s // 60, cc - s % 60), dist[rr, cc])

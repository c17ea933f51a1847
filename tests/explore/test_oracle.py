"""The ``oracle`` reference: true-map visibility, greedy set cover, NN + 2-opt tours, an
episode, and the evaluation's efficiency columns."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from pulslam.errors import InvalidArgumentError
from pulslam.evaluation.report import Summary, efficiency, format_table_csv, format_table_md
from pulslam.evaluation.spec import EvalSpec
from pulslam.explore.base import explorer_names, make_explorer
from pulslam.explore.costmap import build_costmap
from pulslam.explore.oracle import OracleExplorer
from pulslam.explore.runner import run_episode
from pulslam.explore.search import dijkstra_field
from pulslam.explore.tour import nearest_neighbour_tour, short_tour, tour_length, two_opt
from pulslam.explore.viewpoints import (
    greedy_set_cover,
    lattice_candidates,
    true_map,
    visibility_matrix,
)
from pulslam.run import ExplorationRun
from pulslam.sims import World, make_world

RES = 0.05


def _rooms_behind_thick_wall() -> World:
    """Two 2 m × 2 m rooms (5 cm cells) side by side, split by a 0.5 m thick wall with a
    0.6 m door in its middle: from the door one cannot see the rooms' far corners."""
    occ = np.zeros((42, 92), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[:, 41:51] = True  # the thick wall, x ∈ [2.05, 2.55)
    occ[15:27, 41:51] = False  # the door, y ∈ [0.75, 1.35)
    return make_world("thick_wall", occ, RES, (0.0, 0.0), start_poses=[[1.0, 1.0, 0.0]])


def _cover_inputs(world: World, view_range: float = 3.5):  # type: ignore[no-untyped-def]
    m = true_map(world, RES)
    costmap = build_costmap(m.state, RES, m.origin, 0.185)
    start = costmap.world_to_cell(np.asarray(world.start_poses[0][:2]))
    reachable = np.isfinite(dijkstra_field(costmap, start).distance)
    cands = lattice_candidates(reachable, 5)
    vis = visibility_matrix(world, m, cands, view_range)
    return m, cands, vis


def test_true_map_keeps_walls_and_counts_free_cells() -> None:
    world = _rooms_behind_thick_wall()
    m = true_map(world, 0.1)  # coarser than the world: 2×2 world cells per cell
    assert m.state.shape == (21, 46)
    assert m.state[0, 10] == 100 and m.state[10, 10] == 0
    assert np.all(m.state[:, 0] == 100)  # the one-cell (5 cm) outer wall survives at 10 cm
    assert m.weight.sum() == world.free_mask.sum()  # every free world cell counted once
    assert m.weight[10, 10] == 4


def test_visibility_sees_the_open_room_but_not_behind_a_wall() -> None:
    world = _rooms_behind_thick_wall()
    m = true_map(world, RES)
    w = m.weight.shape[1]
    here = np.array([[20, 20]])  # (1.025, 1.025) m, middle of the left room
    row = visibility_matrix(world, m, here, 3.5).toarray()[0].reshape(m.weight.shape) > 0
    left = m.weight[:, :41] > 0
    assert np.all(row[:, :41][left])  # the whole left room (diagonal 2.8 m < 3.5 m)
    # Right room: its door-facing cells are seen, its corners (behind the wall) are not.
    assert row[21, 60] and not row[3, 85] and not row[38, 85]
    # A 1 m range sees only cells within 1 m (+ half a cell's diagonal).
    short = visibility_matrix(world, m, here, 1.0)
    cols = short.indices
    d = np.hypot(cols // w - 20, cols % w - 20) * RES
    assert d.max() <= 1.0 + RES * math.sqrt(2) and short.nnz < row.sum()


def test_set_cover_of_two_rooms_needs_one_viewpoint_per_room() -> None:
    world = _rooms_behind_thick_wall()
    m, cands, vis = _cover_inputs(world)
    weight = m.weight.ravel().astype(float)
    cover = greedy_set_cover(vis, weight, fraction=0.99)
    assert cover.covered_fraction >= 0.99
    seen = np.zeros(len(weight), dtype=bool)
    for i in cover.chosen:
        seen[vis.indices[vis.indptr[i] : vis.indptr[i + 1]]] = True
    assert weight[seen].sum() >= 0.99 * weight.sum()  # ≥ 99 % of all free cells, not only
    assert len(cover.chosen) == 2  # one viewpoint cannot see round the thick wall
    xs = sorted(m.cell_to_world(cands[cover.chosen])[:, 0])
    assert xs[0] < 2.05 and xs[1] > 2.55  # one in each room
    # What is already seen counts: with the left room covered, one viewpoint remains.
    left = (m.weight > 0) & (np.arange(m.weight.shape[1])[None, :] < 41)
    rest = greedy_set_cover(vis, weight, fraction=0.99, covered=left.ravel())
    assert len(rest.chosen) == 1 and m.cell_to_world(cands[rest.chosen[0]])[0] > 2.55


def test_set_cover_rejects_bad_fraction_and_shapes() -> None:
    world = _rooms_behind_thick_wall()
    m, _cands, vis = _cover_inputs(world)
    with pytest.raises(InvalidArgumentError, match=r"fraction must be in \(0, 1\]"):
        greedy_set_cover(vis, m.weight.ravel(), fraction=0.0)
    with pytest.raises(InvalidArgumentError, match="weight has 3"):
        greedy_set_cover(vis, np.ones(3))


def _points_dist(seed: int, n: int) -> np.ndarray:
    pts = np.random.default_rng(seed).uniform(0, 10, size=(n, 2))
    return np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))


@pytest.mark.parametrize("seed", range(20))
def test_two_opt_is_never_longer_than_nearest_neighbour(seed: int) -> None:
    d = _points_dist(seed, 4 + seed)
    nn = nearest_neighbour_tour(d, 0)
    best = two_opt(nn, d)
    assert best[0] == 0 and sorted(best) == list(range(len(d)))
    assert tour_length(best, d) <= tour_length(nn, d) + 1e-12
    # 2-optimal: no segment reversal shortens it further.
    n = len(best)
    for i, j in itertools.combinations(range(1, n), 2):
        cand = best[:i] + best[i : j + 1][::-1] + best[j + 1 :]
        assert tour_length(cand, d) >= tour_length(best, d) - 1e-9


def test_tours_on_hand_made_cases() -> None:
    # Start S (4, 2); A (3, 2), B (1, 2), C (1, 4), D (0, 0). Nearest neighbour: S→A→B→C→D
    # = 1 + 2 + 2 + √17 (9.12). Reversing B..C gives S→A→C→B→D = 1 + √8 + 2 + √5 (8.06),
    # the shortest open tour from S.
    p = np.array([[4.0, 2.0], [3.0, 2.0], [1.0, 2.0], [1.0, 4.0], [0.0, 0.0]])
    d = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
    nn = nearest_neighbour_tour(d, 0)
    assert nn == [0, 1, 2, 3, 4] and tour_length(nn, d) == pytest.approx(5 + math.sqrt(17))
    best = short_tour(d, 0)
    assert best == [0, 1, 3, 2, 4]
    assert tour_length(best, d) == pytest.approx(3 + math.sqrt(8) + math.sqrt(5))
    brute = min(tour_length([0, *q], d) for q in itertools.permutations([1, 2, 3, 4]))
    assert tour_length(best, d) == pytest.approx(brute)
    with pytest.raises(InvalidArgumentError, match="square"):
        nearest_neighbour_tour(np.ones((2, 3)))


def test_oracle_is_registered_and_an_evaluation_method() -> None:
    assert "oracle" in explorer_names()
    assert isinstance(make_explorer("oracle"), OracleExplorer)
    EvalSpec(worlds=("env2",), methods=("oracle", "frontier"), trials=1).validate()
    with pytest.raises(InvalidArgumentError, match="stop_completeness"):
        OracleExplorer(stop_completeness=1.5)


def test_oracle_episode_maps_two_rooms(two_rooms_world: str) -> None:
    run = ExplorationRun(two_rooms_world, backend="gtsam", seed=3)
    run.reset(seed=3)
    oracle = OracleExplorer()
    result = run_episode(run, oracle, max_time=300.0)
    assert result.termination_reason == "finished"
    assert result.metrics.collisions == 0
    assert result.metrics.completeness >= 0.99
    assert run.completeness() >= oracle.stop_completeness  # it stopped on the SLAM map's word
    assert 1 <= len(oracle.planned) <= 4  # two 3 m × 2.5 m rooms: a handful of viewpoints
    assert np.max(run.true_path[:, 0]) > 3.0  # it went through the door
    # Seeded: the same episode again, step for step.
    again = ExplorationRun(two_rooms_world, backend="gtsam", seed=3)
    again.reset(seed=3)
    second = run_episode(again, OracleExplorer(), max_time=300.0)
    assert second.metrics.time_s == result.metrics.time_s
    np.testing.assert_array_equal(again.true_path, run.true_path)


def _summary(method: str, time: float, path: float, world: str = "env2") -> Summary:
    return Summary(world, method, 2, time, 1.0, path, 0.5, 99.5, 0.1, 0, 2)


def test_efficiency_columns_divide_by_the_oracle() -> None:
    rows = [_summary("frontier", 210.0, 36.0), _summary("oracle", 105.0, 24.0),
            _summary("pul", 150.0, 12.0)]
    ratios = efficiency(rows)
    assert ratios[("env2", "frontier")] == pytest.approx((2.0, 1.5))
    assert ratios[("env2", "oracle")] == (1.0, 1.0)
    assert ratios[("env2", "pul")] == pytest.approx((150 / 105, 0.5))
    spec = EvalSpec(worlds=("env2",), methods=("frontier", "oracle", "pul"), trials=2)
    md = format_table_md(rows, spec)
    lines = {ln.split(" | ")[1]: ln for ln in md.splitlines() if ln.startswith("| env2")}
    assert lines["Frontier"].endswith("| 2.00× | 1.50× |")
    assert lines["Oracle (lower bound)"].endswith("| 1.00× | 1.00× |")
    header = next(ln for ln in md.splitlines() if ln.startswith("| Env"))
    assert header.endswith("| paper completeness (%) | time ÷ oracle | path ÷ oracle |")
    rule = next(ln for ln in md.splitlines() if ln.startswith("|---"))
    assert header.count(" | ") + 1 == rule.count("---") == lines["Frontier"].count(" | ") + 1
    # The bound is not a contender: the best time is the fastest real method's.
    assert "**150.00 ± 1.00**" in lines["Ours (PUL)"] and "**" not in lines["Oracle (lower bound)"]
    csv_lines = format_table_csv(rows).splitlines()
    assert csv_lines[0].endswith(",time_vs_oracle,path_vs_oracle")
    assert csv_lines[1].startswith("env2,frontier,") and csv_lines[1].endswith(",2,1.5")
    # Without the oracle, neither the columns nor the ratios appear.
    plain = [rows[0], rows[2]]
    assert efficiency(plain) == {}
    assert "oracle" not in format_table_csv(plain)
    assert "÷" not in format_table_md(plain, spec)

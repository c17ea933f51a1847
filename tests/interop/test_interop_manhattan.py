"""Manhattan-world generator: determinism, structure, and what GTSAM makes of it."""

from __future__ import annotations

import numpy as np
import pytest

from pulslam.errors import InvalidArgumentError
from pulslam.interop.g2o import optimize_graph, read_g2o, write_g2o
from pulslam.interop.manhattan import absolute_trajectory_error, generate_manhattan
from pulslam.types import between, wrap_angle


def test_same_seed_same_graph_other_seed_other_graph():
    a, b = generate_manhattan(300, seed=4), generate_manhattan(300, seed=4)
    c = generate_manhattan(300, seed=5)
    np.testing.assert_array_equal(a.graph.measurements, b.graph.measurements)
    np.testing.assert_array_equal(a.graph.edges, b.graph.edges)
    np.testing.assert_array_equal(a.truth, b.truth)
    assert not np.array_equal(a.truth, c.truth)


def test_structure_truth_on_grid_edges_consistent():
    ds = generate_manhattan(400, seed=1, grid_size=8, step=2.0, min_gap=6)
    g = ds.graph
    assert g.n_vertices == 400 and ds.n_loop_closures > 50
    # true poses sit on the grid, heading along an axis
    np.testing.assert_allclose(np.mod(ds.truth[:, :2], 2.0), 0.0, atol=1e-12)
    assert np.all((ds.truth[:, :2] >= 0) & (ds.truth[:, :2] <= 14.0))
    np.testing.assert_allclose(np.mod(ds.truth[:, 2], np.pi / 2), 0.0, atol=1e-12)
    # consecutive true poses are one step apart; loop closures join the same cell
    steps = np.linalg.norm(np.diff(ds.truth[:, :2], axis=0), axis=1)
    np.testing.assert_allclose(steps, 2.0)
    loops = g.edges[399:]
    np.testing.assert_allclose(ds.truth[loops[:, 0], :2], ds.truth[loops[:, 1], :2])
    assert np.all(loops[:, 1] - loops[:, 0] >= 6)
    # measurement noise has the stated size (σ = 0.05, 0.05, 0.01)
    res = np.array([g.measurements[m] - between(ds.truth[i], ds.truth[j])
                    for m, (i, j) in enumerate(g.edges)])
    res[:, 2] = wrap_angle(res[:, 2])
    np.testing.assert_allclose(res.std(axis=0), [0.05, 0.05, 0.01], rtol=0.1)
    # the initial guess is dead reckoning: exact at pose 0, drifting later
    np.testing.assert_array_equal(g.poses[0], ds.truth[0])
    assert absolute_trajectory_error(g.poses, ds.truth) > 0.2


@pytest.mark.parametrize("method", ["lm", "isam2"])
def test_optimum_has_chi2_of_its_degrees_of_freedom_and_small_error(method, tmp_path):
    ds = generate_manhattan(500, seed=2, grid_size=10)
    graph = read_g2o(write_g2o(tmp_path / "m.g2o", ds.graph))
    result = optimize_graph(graph, method=method)
    dof = 3 * (graph.n_edges - graph.n_vertices + 1)
    assert abs(result.final_chi2 - dof) < 5 * np.sqrt(2 * dof)
    assert result.initial_chi2 > 100 * dof
    assert absolute_trajectory_error(result.poses, ds.truth) < 0.1 * absolute_trajectory_error(
        graph.poses, ds.truth)


def test_robust_kernel_survives_outlier_loop_closures():
    ds = generate_manhattan(500, seed=3, grid_size=10, outlier_fraction=0.1)
    assert ds.outliers.size >= 5
    plain = optimize_graph(ds.graph, method="lm")
    robust = optimize_graph(ds.graph, method="lm", robust="cauchy")
    ate_plain = absolute_trajectory_error(plain.poses, ds.truth)
    ate_robust = absolute_trajectory_error(robust.poses, ds.truth)
    assert ate_robust < 0.2
    assert ate_robust < 0.25 * ate_plain


def test_bad_arguments():
    with pytest.raises(InvalidArgumentError, match="n_poses"):
        generate_manhattan(1)
    with pytest.raises(InvalidArgumentError, match="loop_probability"):
        generate_manhattan(10, loop_probability=1.5)

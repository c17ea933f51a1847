"""g2o pose graphs: round trip, known optima with GTSAM, initial guess, bad input."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pulslam.errors import DataFormatError
from pulslam.interop.g2o import (
    G2oWarning,
    PoseGraph2D,
    chi2_g2o,
    chi2_gtsam,
    information_to_upper,
    optimize_g2o_file,
    optimize_graph,
    read_g2o,
    write_g2o,
)
from pulslam.types import between, compose


def _random_graph(rng: np.random.Generator, n: int = 12) -> PoseGraph2D:
    poses = np.column_stack((rng.normal(0, 5, n), rng.normal(0, 5, n),
                             rng.uniform(-np.pi, np.pi, n)))
    edges = [(k, k + 1) for k in range(n - 1)] + [(0, n - 1), (3, 8)]
    meas = [between(poses[i], poses[j]) + rng.normal(0, 0.05, 3) for i, j in edges]
    infos = []
    for _ in edges:
        a = rng.normal(size=(3, 3))
        infos.append(a @ a.T + 3 * np.eye(3))
    ids = np.arange(n) * 2 + 5
    return PoseGraph2D.from_arrays(poses, ids[np.array(edges)], np.array(meas), np.array(infos),
                                   ids=ids, fixed=(5,))


def test_write_read_round_trip_preserves_every_value(tmp_path):
    graph = _random_graph(np.random.default_rng(3))
    path = write_g2o(tmp_path / "g.g2o", graph)
    back = read_g2o(path)
    np.testing.assert_array_equal(back.ids, graph.ids)
    np.testing.assert_array_equal(back.poses, graph.poses)
    np.testing.assert_array_equal(back.edges, graph.edges)
    np.testing.assert_array_equal(back.measurements, graph.measurements)
    np.testing.assert_array_equal(back.information, graph.information)
    assert back.fixed == (5,)
    assert not back.composed_initial_guess


def test_information_is_written_in_upper_triangular_row_major_order(tmp_path):
    info = np.array([[11.0, 12.0, 13.0], [12.0, 22.0, 23.0], [13.0, 23.0, 33.0]])
    np.testing.assert_array_equal(information_to_upper(info), [11, 12, 13, 22, 23, 33])
    graph = PoseGraph2D.from_arrays(np.zeros((2, 3)), [(0, 1)], [[1.0, 0.0, 0.0]], info)
    text = write_g2o(tmp_path / "g.g2o", graph).read_text().splitlines()
    assert text[-1] == "EDGE_SE2 0 1 1 0 0 11 12 13 22 23 33"


def _line_graph(initial: np.ndarray) -> PoseGraph2D:
    """Three poses on the x axis, edges 0→1 (1.0), 1→2 (1.0), 0→2 (2.3) with weights 1, 2, 4."""
    meas = np.array([[1.0, 0, 0], [1.0, 0, 0], [2.3, 0, 0]])
    info = np.array([np.diag([w, 10.0, 10.0]) for w in (1.0, 2.0, 4.0)])
    return PoseGraph2D.from_arrays(initial, [(0, 1), (1, 2), (0, 2)], meas, info)


def _line_optimum() -> tuple[np.ndarray, float]:
    # weighted linear least squares in (x1, x2) with x0 = 0
    a = np.array([[1.0, 0.0], [-1.0, 1.0], [0.0, 1.0]])
    b = np.array([1.0, 1.0, 2.3])
    w = np.array([1.0, 2.0, 4.0])
    x = np.linalg.solve(a.T @ (w[:, None] * a), a.T @ (w * b))
    r = a @ x - b
    return x, float(np.sum(w * r * r))


@pytest.mark.parametrize("method", ["lm", "isam2"])
def test_line_graph_reaches_closed_form_optimum(method):
    initial = np.array([[0.0, 0.0, 0.0], [0.7, 0.2, 0.1], [2.9, -0.3, -0.2]])
    graph = _line_graph(initial)
    x, chi2 = _line_optimum()
    result = optimize_graph(graph, method=method)
    np.testing.assert_allclose(result.poses[:, 0], [0.0, x[0], x[1]], atol=1e-6)
    np.testing.assert_allclose(result.poses[:, 1:], 0.0, atol=1e-6)
    assert result.final_chi2 == pytest.approx(chi2, abs=1e-9)
    assert result.final_chi2_g2o == pytest.approx(chi2, abs=1e-9)
    assert result.initial_chi2 > result.final_chi2


@pytest.mark.parametrize("method", ["lm", "isam2"])
def test_consistent_loop_recovers_truth_with_zero_cost(method):
    rng = np.random.default_rng(11)
    truth = np.array([[0, 0, 0], [2, 0, np.pi / 2], [2, 2, np.pi], [0, 2, -np.pi / 2],
                      [0.1, 0.1, 0.05]], dtype=np.float64)
    edges = [(0, 1), (1, 2), (2, 3), (3, 4), (4, 0), (0, 2)]
    meas = np.array([between(truth[i], truth[j]) for i, j in edges])
    initial = truth + np.column_stack((rng.normal(0, 0.3, 5), rng.normal(0, 0.3, 5),
                                       rng.normal(0, 0.2, 5)))
    initial[0] = truth[0]
    graph = PoseGraph2D.from_arrays(initial, edges, meas, np.diag([5.0, 5.0, 20.0]))
    result = optimize_graph(graph, method=method)
    np.testing.assert_allclose(result.poses, truth, atol=1e-6)
    assert result.final_chi2 < 1e-10
    assert result.initial_chi2 > 1.0


def test_chi2_matches_gtsam_error_when_headings_are_zero():
    graph = _line_graph(np.array([[0.0, 0, 0], [1.3, 0, 0], [2.0, 0, 0]]))
    # residuals (0.3, -0.3, -0.3) with weights (1, 2, 4)
    expected = 0.09 * (1 + 2 + 4)
    assert chi2_g2o(graph) == pytest.approx(expected, abs=1e-12)
    assert chi2_gtsam(graph, graph.poses) == pytest.approx(expected, abs=1e-12)


def test_file_without_vertices_gets_odometry_composed_guess(tmp_path):
    truth = np.array([[0, 0, 0], [1, 0, 0.5], [1.5, 1, 1.2], [1, 2, 2.5]], dtype=np.float64)
    lines = []
    for i, j in [(0, 1), (1, 2), (2, 3)]:
        z = between(truth[i], truth[j])
        zs = " ".join(repr(float(v)) for v in z)
        lines.append(f"EDGE_SE2 {i} {j} {zs} 1 0 0 1 0 1")
    # a reversed loop closure with a deliberately wrong value must not drive the guess
    lines.append("EDGE_SE2 3 0 9 9 0 1 0 0 1 0 1")
    path = tmp_path / "edges_only.g2o"
    path.write_text("\n".join(lines) + "\n")
    graph = read_g2o(path)
    assert graph.composed_initial_guess
    np.testing.assert_allclose(graph.poses, truth, atol=1e-12)


def test_composed_guess_follows_reversed_edges(tmp_path):
    a, b = np.array([0.0, 0, 0]), np.array([1.0, 2.0, 0.7])
    z = between(b, a)  # edge 1 → 0
    path = tmp_path / "rev.g2o"
    path.write_text(f"EDGE_SE2 1 0 {float(z[0])!r} {float(z[1])!r} {float(z[2])!r} 1 0 0 1 0 1\n")
    graph = read_g2o(path)
    np.testing.assert_allclose(graph.poses[1], compose(a, between(a, b)), atol=1e-12)


def test_unknown_line_type_is_an_error_with_line_number(tmp_path):
    path = tmp_path / "x.g2o"
    path.write_text("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\n"
                    "VERTEX_XY 7 1 2\nEDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\n")
    with pytest.raises(DataFormatError, match=r"x\.g2o:3: unknown g2o line type 'VERTEX_XY'"):
        read_g2o(path)
    with pytest.warns(G2oWarning, match=r"VERTEX_XY ×1 \(line 3\)"):
        graph = read_g2o(path, ignore_unknown=True)
    assert graph.n_vertices == 2 and graph.n_edges == 1 and graph.skipped == ((3, "VERTEX_XY"),)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("VERTEX_SE2 0 0 0\n", r":1: VERTEX_SE2 needs 4 fields"),
        ("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 0 1 0 0\n", r":2: vertex 0 defined again"),
        ("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nEDGE_SE2 0 1 1 0 0 1 0 0 -1 0 1\n",
         r":3: information matrix .* not positive definite"),
        ("VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 4 1 0 0 1 0 0 1 0 1\n", r":2: .* vertex 4"),
        ("VERTEX_SE2 0 0 0 x\n", r":1: not a number"),
        ("EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\nEDGE_SE2 2 3 1 0 0 1 0 0 1 0 1\n", "not connected"),
    ],
)
def test_malformed_files(tmp_path, text, message):
    path = tmp_path / "bad.g2o"
    path.write_text(text)
    with pytest.raises(DataFormatError, match=message):
        read_g2o(path)


@pytest.mark.parametrize("robust", [None, "huber", "cauchy"])
def test_optimize_file_writes_graph_summary_and_png(tmp_path, robust):
    initial = np.array([[0.0, 0.0, 0.0], [0.7, 0.2, 0.1], [2.9, -0.3, -0.2]])
    src = write_g2o(tmp_path / "line.g2o", _line_graph(initial))
    out = tmp_path / "out"
    summary = optimize_g2o_file(src, out, method="lm", robust=robust, ignore_unknown=False)
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["final_chi2"] == pytest.approx(summary["final_chi2"])
    assert summary["vertices"] == 3 and summary["edges"] == 3 and summary["loop_closures"] == 1
    assert (out / "trajectory.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    optimized = read_g2o(out / "optimized.g2o")
    np.testing.assert_array_equal(optimized.measurements, _line_graph(initial).measurements)
    assert summary["final_chi2"] < summary["initial_chi2"]
    if robust is None:
        x, _ = _line_optimum()
        np.testing.assert_allclose(optimized.poses[1:, 0], x, atol=1e-6)
        assert summary["final_robust_cost"] == pytest.approx(summary["final_chi2"])
    else:
        # small residuals: Huber is quadratic there, Cauchy already discounts
        assert summary["final_robust_cost"] <= summary["final_chi2"] * (1 + 1e-12)


def test_robust_kernel_rejects_an_outlier_loop_closure():
    truth = np.column_stack((np.arange(6.0), np.zeros(6), np.zeros(6)))
    edges = [(k, k + 1) for k in range(5)] + [(0, 5), (1, 4)]
    meas = np.array([between(truth[i], truth[j]) for i, j in edges])
    meas[5] = [2.0, 3.0, 1.0]  # a wrong loop closure
    graph = PoseGraph2D.from_arrays(truth, edges, meas, np.diag([100.0, 100.0, 100.0]))
    plain = optimize_graph(graph, method="lm")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        robust = optimize_graph(graph, method="lm", robust="cauchy")
    err_plain = np.abs(plain.poses - truth).max()
    err_robust = np.abs(robust.poses - truth).max()
    assert err_plain > 0.3
    assert err_robust < 0.1 * err_plain


finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(finite, finite, st.floats(-np.pi, np.pi)), min_size=2, max_size=8),
       st.lists(finite, min_size=3, max_size=3), st.floats(1e-3, 1e6))
def test_round_trip_property(tmp_path_factory, rows, z, scale):
    poses = np.array(rows, dtype=np.float64)
    poses[:, 2] = np.pi - np.mod(np.pi - poses[:, 2], 2 * np.pi)
    n = poses.shape[0]
    info = scale * np.array([[2.0, 0.1, -0.2], [0.1, 3.0, 0.05], [-0.2, 0.05, 1.0]])
    graph = PoseGraph2D.from_arrays(poses, [(k, k + 1) for k in range(n - 1)],
                                    np.tile(z, (n - 1, 1)), info)
    path = write_g2o(tmp_path_factory.mktemp("g") / "p.g2o", graph)
    back = read_g2o(path)
    np.testing.assert_array_equal(back.poses, graph.poses)
    np.testing.assert_array_equal(back.measurements, graph.measurements)
    np.testing.assert_array_equal(back.information, graph.information)


def test_toro_vertex2_edge2_read_with_their_information_order(tmp_path):
    info = np.array([[11.0, 12.0, 13.0], [12.0, 22.0, 23.0], [13.0, 23.0, 33.0]])
    g2o = tmp_path / "a.g2o"
    g2o.write_text("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0.5 0.2\n"
                   "EDGE_SE2 0 1 1 0.4 0.1 11 12 13 22 23 33\n")
    toro = tmp_path / "a.graph"
    toro.write_text("VERTEX2 0 0 0 0\nVERTEX2 1 1 0.5 0.2\n"
                    "EDGE2 0 1 1 0.4 0.1 11 12 22 33 13 23\n")
    a, b = read_g2o(g2o), read_g2o(toro)
    np.testing.assert_array_equal(a.information[0], info)
    np.testing.assert_array_equal(b.information[0], info)
    np.testing.assert_array_equal(a.poses, b.poses)
    np.testing.assert_array_equal(a.measurements, b.measurements)


@pytest.mark.parametrize("method", ["lm", "isam2"])
def test_vertex_reached_only_through_a_later_one_and_fix_on_another(method):
    # vertex 0 and 1 each hang off vertex 2; vertex 3 is held by FIX
    truth = np.array([[0.0, 0, 0], [1.0, -1.0, 0.3], [2.0, 0.5, 1.0], [2.5, 2.0, 2.0]])
    edges = [(0, 2), (1, 2), (2, 3), (1, 3)]
    meas = np.array([between(truth[i], truth[j]) for i, j in edges])
    initial = truth + np.array([[0.3, -0.2, 0.1], [0.2, 0.2, -0.1], [-0.1, 0.3, 0.2],
                                [0.0, 0.0, 0.0]])
    graph = PoseGraph2D.from_arrays(initial, edges, meas, np.eye(3) * 10, fixed=(3,))
    result = optimize_graph(graph, method=method)
    np.testing.assert_allclose(result.poses, truth, atol=1e-6)
    assert result.final_chi2 < 1e-10

"""Optimising g2o planar pose graphs with GTSAM, their χ² cost, and ``slam --g2o``.

See :mod:`pulslam.interop.g2o` for the cost definitions.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pulslam.atomic import write_json
from pulslam.errors import InvalidArgumentError, SlamError
from pulslam.interop.g2o_graph import (
    DEFAULT_ROBUST_K,
    GAUGE_SIGMA,
    METHODS,
    ROBUST_KERNELS,
    IntArray,
    PoseGraph2D,
)
from pulslam.interop.g2o_read import compose_initial_guess, read_g2o
from pulslam.interop.g2o_write import write_g2o
from pulslam.types import FloatArray, wrap_angle

# --------------------------------------------------------------------------- cost


def edge_residuals(graph: PoseGraph2D, poses: FloatArray | None = None) -> FloatArray:
    """``(M, 3)`` g2o residuals ``e = t2v(z⁻¹ (x_i⁻¹ x_j))`` at ``poses`` (default: the graph's)."""
    p = graph.poses if poses is None else np.asarray(poses, dtype=np.float64)
    a = p[graph.index_of(graph.edges[:, 0])]
    b = p[graph.index_of(graph.edges[:, 1])]
    z = graph.measurements
    # x_i⁻¹ x_j
    ca, sa = np.cos(a[:, 2]), np.sin(a[:, 2])
    dx, dy = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
    rel = np.column_stack((ca * dx + sa * dy, -sa * dx + ca * dy, b[:, 2] - a[:, 2]))
    # z⁻¹ rel
    cz, sz = np.cos(z[:, 2]), np.sin(z[:, 2])
    ex, ey = rel[:, 0] - z[:, 0], rel[:, 1] - z[:, 1]
    return np.column_stack(
        (cz * ex + sz * ey, -sz * ex + cz * ey, wrap_angle(rel[:, 2] - z[:, 2]))
    )


def chi2_g2o(graph: PoseGraph2D, poses: FloatArray | None = None) -> float:
    """g2o's χ² ``Σ eᵀ Ω e`` over the edges at ``poses`` (default: the graph's)."""
    e = edge_residuals(graph, poses)
    return float(np.einsum("mi,mij,mj->", e, graph.information, e))


# --------------------------------------------------------------------------- GTSAM


@dataclass(frozen=True)
class OptimizationResult:
    """Outcome of :func:`optimize_graph`.

    Attributes:
        poses: ``(N, 3)`` optimised poses, rows as ``graph.ids``.
        initial_chi2 / final_chi2: ``2 × error`` of the plain (non-robust) edge factors.
        initial_chi2_g2o / final_chi2_g2o: g2o's χ² (see the module docstring).
        initial_robust_cost / final_robust_cost: ``2 × error`` of the graph as optimised
            (equal to the χ² without a robust kernel).
        iterations: LM iterations, or iSAM2 updates (one per vertex plus relinearisation).
        time_s: wall-clock seconds spent building and optimising.
    """

    poses: FloatArray
    initial_chi2: float
    final_chi2: float
    initial_chi2_g2o: float
    final_chi2_g2o: float
    initial_robust_cost: float
    final_robust_cost: float
    iterations: int
    time_s: float


def _noise_model(info: FloatArray, robust: str | None, robust_k: float | None) -> Any:
    import gtsam

    gaussian = gtsam.noiseModel.Gaussian.Information(info)
    if robust is None:
        return gaussian
    k = DEFAULT_ROBUST_K[robust] if robust_k is None else robust_k
    kernel = (gtsam.noiseModel.mEstimator.Huber.Create(k) if robust == "huber"
              else gtsam.noiseModel.mEstimator.Cauchy.Create(k))
    return gtsam.noiseModel.Robust.Create(kernel, gaussian)


def _edge_factors(graph: PoseGraph2D, robust: str | None, robust_k: float | None) -> list[Any]:
    import gtsam

    factors = []
    for (i, j), z, info in zip(graph.edges.tolist(), graph.measurements, graph.information,
                               strict=True):
        factors.append(gtsam.BetweenFactorPose2(
            int(i), int(j), gtsam.Pose2(float(z[0]), float(z[1]), float(z[2])),
            _noise_model(info, robust, robust_k)))
    return factors


def _values(ids: IntArray, poses: FloatArray) -> Any:
    import gtsam

    values = gtsam.Values()
    for vid, p in zip(ids.tolist(), poses, strict=True):
        values.insert(int(vid), gtsam.Pose2(float(p[0]), float(p[1]), float(p[2])))
    return values


def _poses_of(values: Any, ids: IntArray) -> FloatArray:
    out = np.empty((ids.shape[0], 3), dtype=np.float64)
    for k, vid in enumerate(ids.tolist()):
        pose = values.atPose2(int(vid))
        out[k] = (pose.x(), pose.y(), pose.theta())
    return out


def _gauge_priors(graph: PoseGraph2D, poses: FloatArray) -> list[Any]:
    import gtsam

    noise = gtsam.noiseModel.Isotropic.Sigma(3, GAUGE_SIGMA)
    fixed = graph.fixed or (int(graph.ids[0]),)
    idx = graph.index_of(np.asarray(fixed, dtype=np.int64))
    return [gtsam.PriorFactorPose2(int(v), gtsam.Pose2(*map(float, poses[k])), noise)
            for v, k in zip(fixed, idx.tolist(), strict=True)]


def _check_connected(graph: PoseGraph2D) -> None:
    # Reuse the breadth-first walk: it raises when a vertex is unreachable.
    if graph.n_vertices > 1:
        compose_initial_guess(graph.ids, graph.edges, graph.measurements)


def chi2_gtsam(graph: PoseGraph2D, poses: FloatArray) -> float:
    """``2 × error`` of the plain GTSAM edge factors of ``graph`` at ``poses``."""
    import gtsam

    factor_graph = gtsam.NonlinearFactorGraph()
    for f in _edge_factors(graph, None, None):
        factor_graph.add(f)
    return 2.0 * float(factor_graph.error(_values(graph.ids, poses)))


def optimize_graph(
    graph: PoseGraph2D,
    *,
    method: str = "lm",
    robust: str | None = None,
    robust_k: float | None = None,
    max_iterations: int = 100,
    relative_tolerance: float = 1e-10,
    relinearize_threshold: float = 0.01,
    relinearize_skip: int = 10,
) -> OptimizationResult:
    """Optimise ``graph`` with GTSAM from its vertex poses.

    Args:
        graph: the pose graph; its ``poses`` are the initial guess.
        method: ``"lm"`` (batch Levenberg–Marquardt) or ``"isam2"`` (vertices added one at a
            time in id order, each initialised by composing the current estimate of a
            neighbour with the edge measurement; then relinearising updates until the cost
            stops falling).
        robust: ``None``, ``"huber"`` or ``"cauchy"`` M-estimator on every edge.
        robust_k: kernel width on whitened residuals (default :data:`DEFAULT_ROBUST_K`).
        max_iterations: LM iterations, or extra iSAM2 relinearisation updates.
        relative_tolerance: stop when the cost falls by less than this fraction.
        relinearize_threshold: iSAM2 relinearises a variable whose update exceeds this
            (GTSAM's default is 0.1; with 0.01 the final χ² is within 2e-7 (3,500 poses)
            to 2e-4 (1,500 poses) of LM's on the Manhattan benchmark).
        relinearize_skip: iSAM2 checks for relinearisation every this many updates during
            the incremental pass (GTSAM's default 10); the final passes force it.

    Raises:
        InvalidArgumentError: unknown ``method`` or ``robust``.
        DataFormatError: the graph is not connected (its gauge would be undetermined).
        SlamError: GTSAM failed (e.g. an indeterminate linear system).
    """
    import gtsam

    if method not in METHODS:
        raise InvalidArgumentError(f"method {method!r}: expected one of {', '.join(METHODS)}")
    if robust is not None and robust not in ROBUST_KERNELS:
        raise InvalidArgumentError(
            f"robust {robust!r}: expected one of {', '.join(ROBUST_KERNELS)} or none"
        )
    if robust_k is not None and not robust_k > 0:
        raise InvalidArgumentError(f"robust_k {robust_k!r}: must be > 0")
    _check_connected(graph)
    start = time.perf_counter()
    factors = _edge_factors(graph, robust, robust_k)
    priors = _gauge_priors(graph, graph.poses)
    full = gtsam.NonlinearFactorGraph()
    for f in factors:
        full.add(f)
    initial = _values(graph.ids, graph.poses)
    initial_robust = 2.0 * float(full.error(initial))
    for f in priors:
        full.add(f)
    try:
        if method == "lm":
            params = gtsam.LevenbergMarquardtParams()
            params.setMaxIterations(max_iterations)
            params.setRelativeErrorTol(relative_tolerance)
            params.setAbsoluteErrorTol(0.0)
            optimizer = gtsam.LevenbergMarquardtOptimizer(full, initial, params)
            result = optimizer.optimize()
            iterations = int(optimizer.iterations())
        else:
            result, iterations = _run_isam2(graph, factors, priors, max_iterations,
                                            relative_tolerance, relinearize_threshold,
                                            relinearize_skip)
    except RuntimeError as err:
        raise SlamError(f"GTSAM {method} failed: {err}") from None
    elapsed = time.perf_counter() - start
    poses = _poses_of(result, graph.ids)
    robust_graph = gtsam.NonlinearFactorGraph()
    for f in factors:
        robust_graph.add(f)
    return OptimizationResult(
        poses=poses,
        initial_chi2=chi2_gtsam(graph, graph.poses),
        final_chi2=chi2_gtsam(graph, poses),
        initial_chi2_g2o=chi2_g2o(graph),
        final_chi2_g2o=chi2_g2o(graph, poses),
        initial_robust_cost=initial_robust,
        final_robust_cost=2.0 * float(robust_graph.error(result)),
        iterations=iterations,
        time_s=elapsed,
    )


def _run_isam2(
    graph: PoseGraph2D,
    factors: list[Any],
    priors: list[Any],
    max_updates: int,
    relative_tolerance: float,
    relinearize_threshold: float,
    relinearize_skip: int,
) -> tuple[Any, int]:
    """Incremental iSAM2 over the vertices in id order; returns (values, updates)."""
    import gtsam

    from pulslam.types import between, compose

    params = gtsam.ISAM2Params()
    params.setRelinearizeThreshold(relinearize_threshold)
    params.relinearizeSkip = relinearize_skip
    isam = gtsam.ISAM2(params)
    index = {int(v): k for k, v in enumerate(graph.ids)}
    # Each edge is added with the later (in id order) of its two vertices.
    by_vertex: list[list[int]] = [[] for _ in graph.ids]
    for m, (i, j) in enumerate(graph.edges.tolist()):
        by_vertex[max(index[i], index[j])].append(m)
    for edge_list in by_vertex:  # odometry edges (|i - j| = 1) first
        edge_list.sort(key=lambda m: abs(int(graph.edges[m, 1] - graph.edges[m, 0])) != 1)
    prior_at = {index[int(p.keys()[0])]: p for p in priors}
    origin = np.zeros(3, dtype=np.float64)
    updates = 0
    pending_factors = gtsam.NonlinearFactorGraph()
    pending_values = gtsam.Values()
    pending_keys: list[int] = []
    pending_edges: list[tuple[int, int]] = []
    anchored_keys: set[int] = set()  # in iSAM2 already, or holding a gauge prior
    fresh: dict[int, FloatArray] = {}
    for k, vid in enumerate(graph.ids.tolist()):
        guess = graph.poses[k]
        for m in by_vertex[k]:
            i, j = (int(v) for v in graph.edges[m])
            other = index[i] if index[j] == k else index[j]
            if other != k:
                other_id = int(graph.ids[other])
                if pending_values.exists(other_id):
                    known = np.array(_pose_tuple(pending_values.atPose2(other_id)))
                elif other_id in fresh:
                    known = fresh[other_id]
                else:
                    known = np.array(_pose_tuple(isam.calculateEstimatePose2(other_id)))
                z = graph.measurements[m]
                guess = (compose(known, z) if index[j] == k
                         else compose(known, between(z, origin)))
                break
        for m in by_vertex[k]:
            pending_factors.add(factors[m])
            pending_edges.append((int(graph.edges[m, 0]), int(graph.edges[m, 1])))
        if k in prior_at:
            pending_factors.add(prior_at[k])
            anchored_keys.add(int(vid))
        pending_values.insert(int(vid), gtsam.Pose2(*map(float, guess)))
        pending_keys.append(int(vid))
        # New vertices wait until each is tied to the anchored graph (an update with a
        # variable that is not would be an indeterminate system): e.g. a vertex whose edges
        # all lead to later vertices, or everything before the FIX vertex.
        if _all_anchored(pending_keys, pending_edges, anchored_keys):
            isam.update(pending_factors, pending_values)
            updates += 1
            anchored_keys.update(pending_keys)
            # One new vertex hung off the graph by one edge leaves the estimates of the
            # others unchanged and sits at its guess; the guess then serves as its estimate
            # for the next vertex (saves a back-substitution).
            leaf = len(pending_keys) == 1 and pending_factors.size() == 1
            fresh = ({pending_keys[0]: np.array(_pose_tuple(pending_values.atPose2(
                pending_keys[0])))} if leaf else {})
            pending_factors = gtsam.NonlinearFactorGraph()
            pending_values = gtsam.Values()
            pending_keys = []
            pending_edges = []
    result = isam.calculateEstimate()
    cost = float(isam.getFactorsUnsafe().error(result))
    for _ in range(max_updates):
        isam.update(force_relinearize=True)
        updates += 1
        result = isam.calculateEstimate()
        new_cost = float(isam.getFactorsUnsafe().error(result))
        if cost - new_cost <= relative_tolerance * max(cost, 1e-300):
            cost = new_cost
            break
        cost = new_cost
    return result, updates


def _all_anchored(keys: list[int], edges: list[tuple[int, int]], anchored: set[int]) -> bool:
    """Whether every key in ``keys`` is joined by ``edges`` to a key in ``anchored``."""
    parent: dict[int, int] = {}

    def find(a: int) -> int:
        parent.setdefault(a, a)
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    anchor = -1  # g2o ids are ≥ 0
    for i, j in edges:
        for v in (i, j):
            if v in anchored:
                parent[find(v)] = find(anchor)
        parent[find(i)] = find(j)
    for v in keys:
        if v in anchored:
            parent[find(v)] = find(anchor)
    root = find(anchor)
    return all(find(v) == root for v in keys)


def _pose_tuple(pose: Any) -> tuple[float, float, float]:
    return (pose.x(), pose.y(), pose.theta())


# --------------------------------------------------------------------------- file → results


def optimize_g2o_file(
    path: Path,
    out: Path,
    *,
    method: str = "lm",
    robust: str | None = None,
    ignore_unknown: bool = False,
    robust_k: float | None = None,
) -> dict[str, Any]:
    """``pulslam slam --g2o``: optimise a g2o file and write the results to ``out``.

    Writes ``optimized.g2o`` (same edges, optimised vertices), ``summary.json`` and
    ``trajectory.png`` (vertices and edges before and after). Returns the summary: counts,
    ``initial_chi2`` / ``final_chi2`` (``2 × GTSAM error``), the g2o-convention χ², robust
    cost, iterations, optimisation time in seconds, and the method and kernel used.
    """
    from pulslam.plots.pose_graphs import plot_pose_graph_before_after

    graph = read_g2o(path, ignore_unknown=ignore_unknown)
    result = optimize_graph(graph, method=method, robust=robust, robust_k=robust_k)
    optimized = graph.with_poses(result.poses)
    out = Path(out)
    write_g2o(out / "optimized.g2o", optimized)
    summary: dict[str, Any] = {
        "input": str(path),
        "method": method,
        "robust": robust or "none",
        "robust_k": (DEFAULT_ROBUST_K[robust] if robust_k is None else robust_k)
        if robust else None,
        "vertices": graph.n_vertices,
        "edges": graph.n_edges,
        "loop_closures": int(np.sum(np.abs(graph.edges[:, 1] - graph.edges[:, 0]) != 1)),
        "composed_initial_guess": graph.composed_initial_guess,
        "skipped_lines": len(graph.skipped),
        "initial_chi2": result.initial_chi2,
        "final_chi2": result.final_chi2,
        "initial_chi2_g2o": result.initial_chi2_g2o,
        "final_chi2_g2o": result.final_chi2_g2o,
        "initial_robust_cost": result.initial_robust_cost,
        "final_robust_cost": result.final_robust_cost,
        "iterations": result.iterations,
        "time_s": result.time_s,
        "chi2_definition": "2 x GTSAM NonlinearFactorGraph.error over the edges "
                           "(gauge prior excluded); *_g2o: sum e^T Omega e, g2o's e",
    }
    plot_pose_graph_before_after(graph.poses, result.poses, graph.index_of(graph.edges),
                                 out / "trajectory.png",
                                 title=f"{Path(path).name}: {method}"
                                       f"{'' if robust is None else ' + ' + robust}")
    summary["files"] = ["optimized.g2o", "summary.json", "trajectory.png"]
    write_json(out / "summary.json", summary)
    return summary

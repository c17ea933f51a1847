"""Is a covariance trustworthy? NEES of poses and of pose-graph factors against the truth.

The normalised estimation error squared of an estimate ``x̂`` with covariance ``Σ`` (local
frame, right perturbation ``x = x̂ ⊕ ξ`` as every backend reports it) against the true ``x``:

    NEES = ξᵀ Σ⁻¹ ξ,   ξ = x̂⁻¹ ⊕ x.

For a consistent 3-DoF estimator it follows χ²₃: mean 3, 5 % of the values beyond
:data:`CHI2_95_3DOF`. A mean well above 3 means the covariance is over-confident (what PUR's
D-optimality term would then reward is noise), well below 3 that it is too cautious.
``benchmarks/nees.py`` applies these on seeded simulator drives (``docs/slam.md``, NEES).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from pulslam.errors import InvalidArgumentError
from pulslam.slam.pose_graph import Edge
from pulslam.slam.uncertainty import se2_adjoint
from pulslam.types import FloatArray, Pose, between, inverse_pose

CHI2_95_3DOF = 7.814727903251178
"""95 % quantile of χ² with 3 degrees of freedom."""


def pose_nees(estimate: Pose, covariance: FloatArray, truth: Pose) -> float:
    """``ξᵀ Σ⁻¹ ξ`` with ``ξ = estimate⁻¹ ⊕ truth`` and ``Σ`` the ``(3, 3)`` local covariance."""
    cov = np.asarray(covariance, dtype=np.float64)
    if cov.shape != (3, 3) or not np.all(np.isfinite(cov)):
        raise InvalidArgumentError(f"covariance must be a finite 3×3 matrix, got {cov!r}")
    err = between(np.asarray(estimate, dtype=np.float64), np.asarray(truth, dtype=np.float64))
    try:
        return float(err @ np.linalg.solve(cov, err))
    except np.linalg.LinAlgError as exc:
        raise InvalidArgumentError(f"covariance is singular: {cov!r}") from exc


def nees_stats(values: Sequence[float] | FloatArray) -> dict[str, float]:
    """``n``, ``mean``, ``median`` and ``beyond_95`` (fraction > :data:`CHI2_95_3DOF`).

    No values give ``n = 0`` and NaN statistics.
    """
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    if v.size == 0:
        return {"n": 0, "mean": float("nan"), "median": float("nan"), "beyond_95": float("nan")}
    return {"n": int(v.size), "mean": float(v.mean()), "median": float(np.median(v)),
            "beyond_95": float(np.mean(v > CHI2_95_3DOF))}


def factor_nees(edges: Sequence[Edge], rows: FloatArray, truth: FloatArray) -> dict[str, Any]:
    """NEES of every between factor against the true relative pose, grouped by ``kind``.

    Args:
        edges: the graph's factors (:attr:`PoseGraph.edges`: ``x_i⁻¹ ⊕ x_j = delta`` with
            information ``Λ``).
        rows: ``(K,)`` index into ``truth`` of each keyframe (the backend's
            ``keyframe_rows()``).
        truth: ``(R, 3)`` true poses (``ExplorationRun.true_path``: row 0 = reset).

    A factor's error is ``ξ = delta⁻¹ ⊕ (true_i⁻¹ ⊕ true_j)`` and its NEES ``ξᵀ Λ ξ``. Per
    kind: :func:`nees_stats` plus ``axis_mean``, the mean of ``ξ_k² / Σ_kk`` per axis (x, y,
    θ; 1 when that axis is calibrated), ``Σ`` the pseudo-inverse of ``Λ``.
    """
    idx = np.asarray(rows, dtype=np.int64).reshape(-1)
    poses = np.asarray(truth, dtype=np.float64)
    if poses.ndim != 2 or poses.shape[1] != 3:
        raise InvalidArgumentError(f"truth must be (R, 3) poses, got shape {poses.shape}")
    by_kind: dict[str, list[tuple[float, FloatArray]]] = {}
    for e in edges:
        if max(e.i, e.j) >= idx.size or idx[max(e.i, e.j)] >= len(poses):
            raise InvalidArgumentError(
                f"edge {e.i}→{e.j} names a keyframe without a true pose ({idx.size} rows, "
                f"{len(poses)} true poses)")
        err = between(e.delta, between(poses[idx[e.i]], poses[idx[e.j]]))
        info = np.asarray(e.information, dtype=np.float64)
        var = np.diag(np.linalg.pinv(info))
        by_kind.setdefault(e.kind, []).append(
            (float(err @ info @ err), err**2 / np.maximum(var, 1e-300)))
    out: dict[str, Any] = {}
    for kind, items in by_kind.items():
        stats: dict[str, Any] = dict(nees_stats([v for v, _ in items]))
        stats["axis_mean"] = [float(a) for a in np.mean([a for _, a in items], axis=0)]
        out[kind] = stats
    return out


def relative_covariance(pose_i: Pose, pose_j: Pose, joint: FloatArray) -> FloatArray:
    """``(3, 3)`` covariance of ``x_i⁻¹ ⊕ x_j`` (its local frame) from their joint marginal.

    ``joint`` is the ``(6, 6)`` joint marginal covariance of ``(x_i, x_j)``, each in its own
    local frame (right perturbation, GTSAM's convention). With ``r = x_i⁻¹ x_j``, perturbing
    ``x_i ⊕ ξ_i`` and ``x_j ⊕ ξ_j`` moves ``r`` by ``ξ_j − Ad(r⁻¹) ξ_i`` to first order, so
    ``Σ_r = J Σ Jᵀ`` with ``J = [−Ad(r⁻¹), I]``. Poses joined by one between factor and
    nothing else give that factor's covariance back.
    """
    cov = np.asarray(joint, dtype=np.float64)
    if cov.shape != (6, 6) or not np.all(np.isfinite(cov)):
        raise InvalidArgumentError(f"joint covariance must be a finite 6×6 matrix, got {cov!r}")
    rel = between(np.asarray(pose_i, dtype=np.float64), np.asarray(pose_j, dtype=np.float64))
    jac = np.hstack((-se2_adjoint(inverse_pose(rel)), np.eye(3)))
    out = jac @ cov @ jac.T
    return 0.5 * (out + out.T)


def innovation_nis(predicted: Pose, measured: Pose, predicted_cov: FloatArray,
                   measured_cov: FloatArray) -> float:
    """χ² of a measured relative pose against the one the estimate predicts.

    ``ν = predicted⁻¹ ⊕ measured`` with covariance ``S = Σ_predicted + Σ_measured`` (both in
    the relative pose's local frame, independent): ``NIS = νᵀ S⁻¹ ν``, χ²₃ when both
    covariances are right and the measurement is of the same place.
    """
    nu = between(np.asarray(predicted, dtype=np.float64), np.asarray(measured, dtype=np.float64))
    s = np.asarray(predicted_cov, dtype=np.float64) + np.asarray(measured_cov, dtype=np.float64)
    if s.shape != (3, 3) or not np.all(np.isfinite(s)):
        raise InvalidArgumentError(f"innovation covariance must be a finite 3×3 matrix, got {s!r}")
    try:
        return float(nu @ np.linalg.solve(s, nu))
    except np.linalg.LinAlgError as exc:
        raise InvalidArgumentError(f"innovation covariance is singular: {s!r}") from exc

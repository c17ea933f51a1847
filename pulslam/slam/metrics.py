"""Trajectory errors as the field's standard tool ``evo`` defines them.

Poses are paired by index (scan order). For planar poses ``(x, y, θ)`` embedded in 3D at
``z = 0`` (as ``trajectory.tum`` stores them) these equal ``evo_ape tum ref est -a`` (ATE,
translation part, RMSE) and ``evo_rpe tum ref est --delta 1 --delta_unit f`` (RPE over
consecutive pairs, translation part); ``tests/slam/test_metrics.py`` checks both against
hand computations, and against ``evo`` itself when it is installed.

* **Umeyama alignment** (Umeyama 1991): the rotation ``R``, translation ``t`` (and scale
  ``s``, if asked) minimising ``Σ ‖dst_k − (s R src_k + t)‖²`` — :func:`umeyama_alignment`.
* **ATE**: RMS of ``‖ref_k − (R est_k + t)‖`` after that alignment — :func:`ate_rmse`.
* **RPE** of pairs ``(a, b)``: the error pose ``(ref_a⁻¹ ref_b)⁻¹ (est_a⁻¹ est_b)``; its
  translation norm and rotation angle — :func:`relative_pose_errors`.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from pulslam.errors import InvalidArgumentError
from pulslam.types import FloatArray, between


def umeyama_alignment(
    source: FloatArray, target: FloatArray, *, with_scale: bool = False
) -> tuple[FloatArray, FloatArray, float]:
    """Least-squares similarity ``target ≈ s R source + t`` of paired points.

    Args:
        source: ``(K, d)`` points (d = 2 or 3), e.g. estimated positions.
        target: ``(K, d)`` the points they should land on, e.g. reference positions.
        with_scale: also estimate the scale ``s`` (else ``s = 1``: SE(d)).

    Returns:
        ``(R, t, s)``: ``(d, d)`` rotation (det +1), ``(d,)`` translation, scale.

    Raises:
        InvalidArgumentError: shapes differ, fewer than 2 points, or non-finite values.
    """
    src = np.asarray(source, dtype=np.float64)
    dst = np.asarray(target, dtype=np.float64)
    if src.shape != dst.shape or src.ndim != 2 or src.shape[0] < 2:
        raise InvalidArgumentError(
            f"source and target must be paired (K, d) arrays with K ≥ 2, got {src.shape} "
            f"and {dst.shape}")
    if not (np.all(np.isfinite(src)) and np.all(np.isfinite(dst))):
        raise InvalidArgumentError("source and target must be finite")
    mu_s, mu_d = src.mean(axis=0), dst.mean(axis=0)
    xs, xd = src - mu_s, dst - mu_d
    cov = xd.T @ xs / len(src)
    u, sing, vt = np.linalg.svd(cov)
    fix = np.eye(src.shape[1])
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        fix[-1, -1] = -1.0  # a reflection would fit better: take the best rotation instead
    rot = u @ fix @ vt
    scale = 1.0
    if with_scale:
        var = float(np.mean(np.sum(xs**2, axis=1)))
        scale = float(np.trace(np.diag(sing) @ fix) / var) if var > 0 else 1.0
    t = mu_d - scale * rot @ mu_s
    return rot, t, scale


def ate_rmse(estimate: FloatArray, reference: FloatArray, *, align: bool = False) -> float:
    """RMS position error of ``(K, 3)`` planar poses against ``(K, 3)`` reference poses, m.

    ``align=True``: after the SE(2) Umeyama alignment of the estimated positions onto the
    reference (the TUM / ``evo -a`` definition); else as given.
    """
    est = np.asarray(estimate, dtype=np.float64)[:, :2]
    ref = np.asarray(reference, dtype=np.float64)[:, :2]
    if est.shape != ref.shape:
        raise InvalidArgumentError(f"estimate {est.shape} and reference {ref.shape} must pair")
    if align:
        rot, t, _ = umeyama_alignment(est, ref)
        est = est @ rot.T + t
    return float(np.sqrt(np.mean(np.sum((est - ref) ** 2, axis=1))))


def relative_pose_errors(
    estimate: FloatArray, reference: FloatArray, rows: FloatArray | None = None
) -> tuple[FloatArray, FloatArray]:
    """Per-pair translation [m] and rotation [rad] errors of consecutive entries of ``rows``.

    ``rows`` (default: every pose) are indices into both ``(K, 3)`` arrays; pair ``(a, b)``
    compares ``est_a⁻¹ ⊕ est_b`` with ``ref_a⁻¹ ⊕ ref_b``.
    """
    est = np.asarray(estimate, dtype=np.float64)
    ref = np.asarray(reference, dtype=np.float64)
    idx = np.arange(len(est)) if rows is None else np.asarray(rows, dtype=np.int64)
    et, er = [], []
    for a, b in itertools.pairwise(idx):
        err = between(between(ref[a], ref[b]), between(est[a], est[b]))
        et.append(math.hypot(err[0], err[1]))
        er.append(abs(float(err[2])))
    return np.asarray(et, dtype=np.float64), np.asarray(er, dtype=np.float64)


def relative_errors(
    estimate: FloatArray, reference: FloatArray, rows: FloatArray
) -> tuple[float, float]:
    """Mean translation [m] and rotation [rad] error over consecutive pairs of ``rows``."""
    et, er = relative_pose_errors(estimate, reference, rows)
    if et.size == 0:
        return float("nan"), float("nan")
    return float(np.mean(et)), float(np.mean(er))

"""Optimality criteria of a pose covariance (Kiefer 1974; Carrillo et al. 2012).

For an ℓ×ℓ covariance Σ with eigenvalues λ₁ … λ_ℓ (all > 0), Kiefer's family
``f_p(Σ) = ((1/ℓ) Σ λ_i^p)^(1/p)`` gives, as used by the paper's reward (eq. 1):

- D-optimality (p → 0): ``exp((1/ℓ) Σ log λ_i) = det(Σ)^(1/ℓ)`` — geometric mean,
- A-optimality (p = 1): ``(1/ℓ) Σ λ_i = trace(Σ)/ℓ`` — arithmetic mean,
- E-optimality (p → ∞): ``max λ_i`` — the largest axis.

All three have the units of Σ's entries (for a mixed x, y, θ covariance the units mix; the
criteria are used as scalars, as in the paper). Inputs are symmetrised; a matrix that is not
square, holds NaN/inf, is grossly asymmetric or is not positive definite raises
:class:`pulslam.errors.InvalidArgumentError`. D-optimality is invariant to a rotation of the
frame the covariance is expressed in, so a local-frame (GTSAM tangent space) and a
world-frame covariance give the same value.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import ArrayLike

from pulslam.errors import InvalidArgumentError
from pulslam.types import FloatArray, Pose

_ASYMMETRY_RTOL = 1e-6
"""Largest accepted |Σ − Σᵀ| relative to max |Σ| (round-off, not a wrong matrix)."""


@numba.njit(cache=True)
def _spd_log_det(m: FloatArray, rtol: float) -> tuple[int, float]:
    """Cholesky of the symmetrised ``m``: ``(status, log det)``.

    status 0 = symmetric positive definite, 1 = NaN/inf, 2 = asymmetric beyond ``rtol``,
    3 = not positive definite.
    """
    n = m.shape[0]
    scale = 0.0
    for i in range(n):
        for j in range(n):
            if not math.isfinite(m[i, j]):
                return 1, 0.0
            scale = max(scale, abs(m[i, j]))
    for i in range(n):
        for j in range(i + 1, n):
            if abs(m[i, j] - m[j, i]) > rtol * scale + 1e-300:
                return 2, 0.0
    low = np.zeros((n, n))
    log_det = 0.0
    for j in range(n):
        d = m[j, j]
        for k in range(j):
            d -= low[j, k] * low[j, k]
        if not d > 0.0:
            return 3, 0.0
        low[j, j] = math.sqrt(d)
        log_det += math.log(d)
        for i in range(j + 1, n):
            v = 0.5 * (m[i, j] + m[j, i])
            for k in range(j):
                v -= low[i, k] * low[j, k]
            low[i, j] = v / low[j, j]
    return 0, log_det


def _checked(cov: ArrayLike, name: str = "covariance") -> tuple[FloatArray, float]:
    """``(matrix, log det)`` of a valid covariance, else :class:`InvalidArgumentError`."""
    m = np.asarray(cov, dtype=np.float64)
    if m.ndim != 2 or m.shape[0] != m.shape[1] or m.shape[0] == 0:
        raise InvalidArgumentError(f"{name} must be a square (ℓ, ℓ) matrix, got shape {m.shape}")
    status, log_det = _spd_log_det(m, _ASYMMETRY_RTOL)
    if status == 1:
        raise InvalidArgumentError(f"{name} holds NaN or inf: {m.tolist()}")
    if status == 2:
        raise InvalidArgumentError(f"{name} is not symmetric: {m.tolist()}")
    if status == 3:
        smallest = float(np.linalg.eigvalsh(0.5 * (m + m.T))[0])
        raise InvalidArgumentError(
            f"{name} is not positive definite (smallest eigenvalue {smallest:.3g}): {m.tolist()}"
        )
    return m, log_det


def is_spd(cov: FloatArray) -> bool:
    """``True`` when ``cov`` is a finite, symmetric (to round-off) positive definite matrix."""
    m = np.asarray(cov, dtype=np.float64)
    if m.ndim != 2 or m.shape[0] != m.shape[1] or m.shape[0] == 0:
        return False
    return _spd_log_det(m, _ASYMMETRY_RTOL)[0] == 0


def d_optimality(cov: ArrayLike) -> float:
    """D-optimality ``exp((1/ℓ) Σ log λ_i(Σ))`` of an (ℓ, ℓ) positive definite covariance."""
    m, log_det = _checked(cov)
    return math.exp(log_det / m.shape[0])


def a_optimality(cov: ArrayLike) -> float:
    """A-optimality ``(1/ℓ) Σ λ_i(Σ) = trace(Σ)/ℓ`` of an (ℓ, ℓ) positive definite covariance."""
    m, _ = _checked(cov)
    return float(np.trace(m)) / m.shape[0]


def e_optimality(cov: ArrayLike) -> float:
    """E-optimality ``max λ_i(Σ)`` of an (ℓ, ℓ) positive definite covariance."""
    m, _ = _checked(cov)
    return float(np.linalg.eigvalsh(0.5 * (m + m.T))[-1])


def position_std(cov: ArrayLike) -> float:
    """Std along the largest axis of the x-y block of a pose covariance, m (0 if degenerate)."""
    m = np.asarray(cov, dtype=np.float64)
    return math.sqrt(max(float(np.linalg.eigvalsh(m[:2, :2])[-1]), 0.0))


def heading_std(cov: ArrayLike) -> float:
    """Std of the heading of a pose covariance, rad (0 if degenerate)."""
    return math.sqrt(max(float(np.asarray(cov, dtype=np.float64)[2, 2]), 0.0))


def graph_d_optimality(log_det_information: float, n_poses: int, dim: int = 3) -> float:
    """Whole-graph D-optimality from the log-determinant of the graph's information matrix.

    With Λ the (n·dim)×(n·dim) information matrix of all poses (Σ = Λ⁻¹), Kiefer's D-criterion
    of the joint covariance is ``exp(−log det Λ / (n·dim))`` (Placed & Castellanos use the
    same normalisation); nothing is inverted.

    Args:
        log_det_information: ``log det Λ`` (natural log), finite.
        n_poses: number of poses n in the graph, ≥ 1.
        dim: degrees of freedom per pose (3 for SE(2)).
    """
    if not math.isfinite(log_det_information):
        raise InvalidArgumentError(
            f"log det of the information matrix must be finite, got {log_det_information!r}"
        )
    if n_poses < 1 or dim < 1:
        raise InvalidArgumentError(f"need n_poses ≥ 1 and dim ≥ 1, got {n_poses}, {dim}")
    return float(math.exp(-log_det_information / (n_poses * dim)))


def se2_adjoint(pose: ArrayLike) -> FloatArray:
    """``(3, 3)`` adjoint of SE(2) ``pose`` = ``(x, y, θ)`` (as GTSAM ``Pose2.AdjointMap``).

    Maps a tangent vector ``(vx, vy, ω)`` at ``pose``'s local frame to its parent frame.
    """
    x, y, th = (float(v) for v in np.asarray(pose, dtype=np.float64)[:3])
    c, s = math.cos(th), math.sin(th)
    return np.array([[c, -s, y], [s, c, -x], [0.0, 0.0, 1.0]], dtype=np.float64)


def local_to_world_covariance(pose: Pose, cov: ArrayLike) -> FloatArray:
    """Rotate a local-frame (right-perturbation) pose covariance into world axes.

    For ``pose ⊕ Exp(ξ)`` with ``ξ ~ N(0, Σ)`` the world-frame error of ``(x, y, θ)`` is, to
    first order, ``blockdiag(R(θ), 1) ξ``; this is what to draw as an ellipse on a map.

    Args:
        pose: ``(3,)`` world pose ``(x, y, θ)``.
        cov: ``(3, 3)`` covariance in the robot's local frame.
    """
    th = float(pose[2])
    c, s = math.cos(th), math.sin(th)
    r = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], dtype=np.float64)
    m = np.asarray(cov, dtype=np.float64)
    return r @ m @ r.T

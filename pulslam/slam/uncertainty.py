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

import numpy as np
from numpy.typing import ArrayLike

from pulslam.errors import InvalidArgumentError
from pulslam.types import FloatArray, Pose

_ASYMMETRY_RTOL = 1e-6
"""Largest accepted |Σ − Σᵀ| relative to max |Σ| (round-off, not a wrong matrix)."""


def _checked_eigenvalues(cov: ArrayLike, name: str = "covariance") -> FloatArray:
    m = np.asarray(cov, dtype=np.float64)
    if m.ndim != 2 or m.shape[0] != m.shape[1] or m.shape[0] == 0:
        raise InvalidArgumentError(f"{name} must be a square (ℓ, ℓ) matrix, got shape {m.shape}")
    if not np.all(np.isfinite(m)):
        raise InvalidArgumentError(f"{name} holds NaN or inf: {m.tolist()}")
    scale = float(np.max(np.abs(m)))
    if float(np.max(np.abs(m - m.T))) > _ASYMMETRY_RTOL * scale + 1e-300:
        raise InvalidArgumentError(f"{name} is not symmetric: {m.tolist()}")
    eig = np.linalg.eigvalsh(0.5 * (m + m.T))
    if not eig[0] > 0.0:
        raise InvalidArgumentError(
            f"{name} is not positive definite (smallest eigenvalue {eig[0]:.3g}): {m.tolist()}"
        )
    return eig


def d_optimality(cov: ArrayLike) -> float:
    """D-optimality ``exp((1/ℓ) Σ log λ_i(Σ))`` of an (ℓ, ℓ) positive definite covariance."""
    eig = _checked_eigenvalues(cov)
    return float(math.exp(float(np.mean(np.log(eig)))))


def a_optimality(cov: ArrayLike) -> float:
    """A-optimality ``(1/ℓ) Σ λ_i(Σ) = trace(Σ)/ℓ`` of an (ℓ, ℓ) positive definite covariance."""
    return float(np.mean(_checked_eigenvalues(cov)))


def e_optimality(cov: ArrayLike) -> float:
    """E-optimality ``max λ_i(Σ)`` of an (ℓ, ℓ) positive definite covariance."""
    return float(_checked_eigenvalues(cov)[-1])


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

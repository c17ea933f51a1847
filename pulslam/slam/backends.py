"""Grid-building SLAM backends: the shared base class, ``odometry`` and ``oracle``.

Every backend builds its occupancy grid the same way: :class:`GridBackend` integrates each
scan into an :class:`~pulslam.slam.grid.OccupancyGrid` at the pose the subclass estimated,
keeps the trajectory and answers :meth:`GridBackend.d_optimality`. Subclasses implement
:meth:`GridBackend._start` (the covariance at reset) and :meth:`GridBackend._step` (the pose
update).

Covariance frame: every covariance here is that of a right perturbation, ``pose ⊕ Exp(ξ)``
with ``ξ = (δx, δy, δθ)`` in the robot's local frame — GTSAM's ``Pose2`` tangent space, so
the ``gtsam`` backend's marginals and these are directly comparable. Use
:func:`pulslam.slam.uncertainty.local_to_world_covariance` for world-frame ellipses.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import ArrayLike

from pulslam.errors import InvalidArgumentError, SlamError
from pulslam.slam.base import Estimate, register_backend
from pulslam.slam.config import SlamConfig
from pulslam.slam.grid import OccupancyGrid
from pulslam.slam.uncertainty import d_optimality, is_spd
from pulslam.types import FloatArray, Odometry, Pose, Scan, compose, wrap_angle


def _as_pose(pose: ArrayLike, what: str) -> Pose:
    p = np.asarray(pose, dtype=np.float64)
    if p.shape != (3,):
        p = p.reshape(-1)
    if p.shape != (3,) or not math.isfinite(float(p[0]) + float(p[1]) + float(p[2])):
        raise InvalidArgumentError(f"{what} must be a finite (x, y, theta) pose, got {pose!r}")
    theta = float(p[2])
    if not -math.pi < theta <= math.pi:  # wrap only when needed: keeps in-range θ bit-exact
        theta = float(wrap_angle(theta))
    return np.array([p[0], p[1], theta], dtype=np.float64)


def propagate_covariance(cov: FloatArray, delta: Pose, delta_cov: FloatArray) -> FloatArray:
    """First-order covariance of ``pose ⊕ delta`` (dead reckoning, one step).

    With ``pose = p̂ ⊕ Exp(ξ)``, ``ξ ~ N(0, Σ)`` and ``delta = û ⊕ Exp(η)``, ``η ~ N(0, Q)``
    (both local-frame, as GTSAM's ``BetweenFactorPose2`` noise), the new pose is
    ``p̂ ⊕ û ⊕ Exp(Ad(û⁻¹) ξ + η)`` to first order, so::

        Σ' = F Σ Fᵀ + G Q Gᵀ,   F = Ad(û⁻¹),  G = I₃.

    This equals GTSAM's marginal of the last pose of a prior + between-factor chain.

    Args:
        cov: ``(3, 3)`` covariance Σ of the pose before the motion (local frame).
        delta: ``(3,)`` motion û ``(dx, dy, dθ)`` in the frame of the pose before it.
        delta_cov: ``(3, 3)`` covariance Q of ``delta`` (local frame of the pose after it).
    """
    return _propagate(
        np.asarray(cov, dtype=np.float64),
        float(delta[0]),
        float(delta[1]),
        float(delta[2]),
        np.asarray(delta_cov, dtype=np.float64),
    )


@numba.njit(cache=True)
def _propagate(cov: FloatArray, dx: float, dy: float, dtheta: float, q: FloatArray) -> FloatArray:
    # F = Ad(u⁻¹) = [[c, s, s·dx − c·dy], [−s, c, c·dx + s·dy], [0, 0, 1]] for u = (dx, dy, dθ).
    c, s = math.cos(dtheta), math.sin(dtheta)
    f = np.array(
        [[c, s, s * dx - c * dy], [-s, c, c * dx + s * dy], [0.0, 0.0, 1.0]], dtype=np.float64
    )
    fc = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            for k in range(3):
                fc[i, j] += f[i, k] * cov[k, j]
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(i, 3):
            v = 0.0
            for k in range(3):
                v += fc[i, k] * f[j, k]
            v += 0.5 * (q[i, j] + q[j, i])
            out[i, j] = v
            out[j, i] = v
    return out


class GridBackend:
    """Base class of backends that map with an :class:`OccupancyGrid`.

    Args:
        config: SLAM settings (``grid`` section builds the grid; ``odometry`` gives the
            covariance at reset); ``None`` = defaults.
        rng: accepted so every backend can be built alike; unused by deterministic backends.

    Subclass contract: ``_start(pose) -> (3, 3) covariance`` and
    ``_step(scan, odometry, true_pose) -> Estimate``; the base then integrates ``scan`` at the
    returned pose, records ``extras["new_area"]`` (m² newly known) and ``extras["known_area"]``
    and appends the pose to the trajectory. A subclass that moves past poses (loop closure)
    may overwrite rows through :meth:`_set_trajectory` and rebuild the map with
    :meth:`rebuild_grid`.
    """

    def __init__(
        self, config: SlamConfig | None = None, *, rng: np.random.Generator | None = None
    ) -> None:
        self.config = SlamConfig() if config is None else config
        self.rng = rng
        self._grid = OccupancyGrid.from_config(self.config.grid)
        self._trajectory: FloatArray = np.zeros((0, 3), dtype=np.float64)
        self._n_poses = 0
        self._estimate: Estimate | None = None
        self._d_opt: float | None = None

    # ------------------------------------------------------------------------------ hooks
    def _start(self, pose: Pose) -> FloatArray:
        """Covariance ``(3, 3)`` of the pose given to :meth:`reset`."""
        cfg = self.config.odometry
        return np.diag(
            [cfg.initial_sigma_xy**2, cfg.initial_sigma_xy**2, cfg.initial_sigma_theta**2]
        )

    def _step(self, scan: Scan, odometry: Odometry, true_pose: Pose | None) -> Estimate:
        """Estimate the pose at which ``scan`` was taken (the base integrates it afterwards)."""
        raise NotImplementedError

    # ----------------------------------------------------------------------------- protocol
    def reset(self, pose: ArrayLike, scan: Scan | None = None) -> Estimate:
        """Start a session at world ``pose`` with an empty grid centred on it.

        Args:
            pose: ``(3,)`` world pose ``(x, y, θ)``; trajectory row 0.
            scan: optional scan taken at ``pose``, integrated into the new grid.
        """
        p = _as_pose(pose, "reset pose")
        self._grid = OccupancyGrid.from_config(self.config.grid, centre=p[:2])
        self._trajectory = np.zeros((1024, 3), dtype=np.float64)
        self._n_poses = 0
        self._append(p)
        cov = np.asarray(self._start(p), dtype=np.float64)
        new_area = self._grid.integrate(scan, p) if scan is not None else 0.0
        self._estimate = Estimate(
            pose=p,
            covariance=cov,
            extras={"new_area": new_area, "known_area": self._grid.known_area},
        )
        self._d_opt = None
        return self._estimate

    def update(self, scan: Scan, odometry: Odometry, true_pose: Pose | None = None) -> Estimate:
        """Consume one scan and the odometry since the previous one; see the protocol."""
        if self._estimate is None:
            raise SlamError(f"{type(self).__name__}.update() called before reset(pose)")
        r, a = np.shape(scan.ranges), np.shape(scan.angles)
        if r != a or len(r) != 1:  # refuse before any state changes
            raise InvalidArgumentError(f"scan ranges {r} and angles {a} must be equal (N,) arrays")
        est = self._step(scan, odometry, true_pose)
        est.extras["new_area"] = self._grid.integrate(scan, est.pose)
        est.extras["known_area"] = self._grid.known_area
        self._append(est.pose)
        self._estimate = est
        self._d_opt = None
        return est

    def trajectory(self) -> FloatArray:
        """``(K, 3)`` pose estimate at reset and after every update (a copy)."""
        return self._trajectory[: self._n_poses].copy()

    @property
    def grid(self) -> OccupancyGrid:
        """The occupancy grid built from the scans at the estimated poses."""
        return self._grid

    @property
    def estimate(self) -> Estimate:
        """The latest :class:`Estimate` (from :meth:`reset` or :meth:`update`)."""
        if self._estimate is None:
            raise SlamError(f"{type(self).__name__} has no estimate before reset(pose)")
        return self._estimate

    def d_optimality(self) -> float:
        """D-optimality ``det(Σ)^(1/3)`` of the latest pose covariance (cached per update)."""
        if self._d_opt is None:
            self._d_opt = d_optimality(self.estimate.covariance)
        return self._d_opt

    # ---------------------------------------------------------------------------- helpers
    def rebuild_grid(self, scans: list[Scan], poses: ArrayLike) -> float:
        """Clear the grid and integrate ``scans[k]`` at ``poses[k]`` again; return known m²."""
        self._grid.clear()
        self._grid.integrate_many(scans, poses)
        return self._grid.known_area

    def _append(self, pose: Pose) -> None:
        if self._n_poses == self._trajectory.shape[0]:
            # Doubling keeps appends amortised O(1) on long drives.
            grown = np.zeros((max(1024, 2 * self._n_poses), 3), dtype=np.float64)
            grown[: self._n_poses] = self._trajectory[: self._n_poses]
            self._trajectory = grown
        self._trajectory[self._n_poses] = pose
        self._n_poses += 1

    def _set_trajectory(self, rows: ArrayLike, poses: ArrayLike) -> None:
        """Overwrite trajectory rows ``rows`` (indices) with ``poses`` ``(len(rows), 3)``."""
        idx = np.asarray(rows, dtype=np.int64)
        if idx.size and (idx.min() < 0 or idx.max() >= self._n_poses):
            raise InvalidArgumentError(f"trajectory rows must be in [0, {self._n_poses})")
        self._trajectory[idx] = np.asarray(poses, dtype=np.float64).reshape(-1, 3)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(poses={self._n_poses}, grid={self._grid!r})"


def _odometry_ok(odometry: Odometry) -> bool:
    delta = np.asarray(odometry.delta, dtype=np.float64)
    cov = np.asarray(odometry.covariance, dtype=np.float64)
    return (
        delta.shape == (3,)
        and cov.shape == (3, 3)
        and math.isfinite(float(delta[0]) + float(delta[1]) + float(delta[2]))
        and is_spd(cov)
    )


class _DeadReckoning:
    """Pose and first-order covariance integrated from odometry increments."""

    def __init__(self, pose: Pose, cov: FloatArray, inflation: float) -> None:
        self.pose = pose
        self.cov = cov
        self.inflation = inflation
        self.last_q: FloatArray | None = None

    def step(self, odometry: Odometry) -> bool:
        """Apply one increment; ``False`` when it was invalid (replaced by an inflated no-op)."""
        if _odometry_ok(odometry):
            delta = np.asarray(odometry.delta, dtype=np.float64)
            q = np.asarray(odometry.covariance, dtype=np.float64)
            self.last_q = q
            self.cov = propagate_covariance(self.cov, delta, q)
            self.pose = compose(self.pose, delta)
            return True
        # A NaN/garbage increment: assume no motion, but grow the uncertainty a lot.
        base = self.last_q if self.last_q is not None else self.cov
        self.cov = self.cov + self.inflation * base
        return False


@register_backend("odometry")
class OdometryBackend(GridBackend):
    """Dead reckoning: pose ← pose ⊕ odometry, covariance propagated to first order.

    ``Σ ← Ad(u⁻¹) Σ Ad(u⁻¹)ᵀ + Q`` in the robot's local frame (see
    :func:`propagate_covariance`); the scan is only used for the map. An increment with a
    non-finite delta or a non-PD covariance is replaced by zero motion with
    ``invalid_inflation`` × the last valid Q added; ``Estimate.degraded`` is then ``True``
    and ``status`` ``"odometry_invalid"``.
    """

    def __init__(
        self, config: SlamConfig | None = None, *, rng: np.random.Generator | None = None
    ) -> None:
        super().__init__(config, rng=rng)
        self._dr: _DeadReckoning | None = None

    def _start(self, pose: Pose) -> FloatArray:
        cov = super()._start(pose)
        self._dr = _DeadReckoning(pose, cov, self.config.odometry.invalid_inflation)
        return cov

    def _step(self, scan: Scan, odometry: Odometry, true_pose: Pose | None) -> Estimate:
        assert self._dr is not None  # set by reset, which update() requires
        ok = self._dr.step(odometry)
        return Estimate(
            pose=self._dr.pose.copy(),
            covariance=self._dr.cov.copy(),
            degraded=not ok,
            status="ok" if ok else "odometry_invalid",
        )


@register_backend("oracle")
class OracleBackend(GridBackend):
    """The simulator's true pose; maps with a perfectly localised robot.

    ``update`` requires ``true_pose``. Reported covariance (``oracle.covariance``):

    - ``"constant"`` (default): ``diag(σ_xy², σ_xy², σ_θ²)`` at every step, so
      :meth:`d_optimality` is the constant ``(σ_xy⁴ σ_θ²)^(1/3)`` and the reward's f(Σ) term
      carries no information — the baseline "uncertainty does not matter";
    - ``"odometry"``: the first-order dead-reckoning covariance of the odometry received so
      far (as :class:`OdometryBackend` reports; it only grows), with the true pose.
    """

    def __init__(
        self, config: SlamConfig | None = None, *, rng: np.random.Generator | None = None
    ) -> None:
        super().__init__(config, rng=rng)
        self._dr: _DeadReckoning | None = None

    def _constant(self) -> FloatArray:
        cfg = self.config.oracle
        return np.diag([cfg.sigma_xy**2, cfg.sigma_xy**2, cfg.sigma_theta**2])

    def _start(self, pose: Pose) -> FloatArray:
        if self.config.oracle.covariance == "constant":
            return self._constant()
        cov = super()._start(pose)
        self._dr = _DeadReckoning(pose, cov, self.config.odometry.invalid_inflation)
        return cov

    def _step(self, scan: Scan, odometry: Odometry, true_pose: Pose | None) -> Estimate:
        if true_pose is None:
            raise InvalidArgumentError(
                "the 'oracle' backend needs the simulator's true pose: "
                "update(scan, odometry, true_pose=...)"
            )
        pose = _as_pose(true_pose, "oracle true_pose")
        if self._dr is None:
            return Estimate(pose=pose, covariance=self._constant())
        ok = self._dr.step(odometry)
        return Estimate(
            pose=pose,
            covariance=self._dr.cov.copy(),
            degraded=not ok,
            status="ok" if ok else "odometry_invalid",
        )

"""Planar scan matching with a covariance estimated from the scan geometry.

Frames and conventions: a *source* point set ``(N, 2)`` in the frame of the scan being
registered, a *target* point set ``(M, 2)`` in the reference frame, and an initial guess
``(3,)`` = the pose of the source frame expressed in the target frame (``x``, ``y`` [m],
``theta`` [rad]). A :class:`MatchResult` gives the refined pose in the same convention and a
``(3, 3)`` covariance in the *local* (right-perturbation) tangent space of that pose, the
convention of ``gtsam.BetweenFactorPose2`` noise models: ``T = T̂ ⊕ ξ``, ``ξ ~ N(0, Σ)``.

Matchers:

* :class:`KissIcpMatcher` (``kiss_icp``, the default): KISS-ICP's robust point-to-point ICP on
  the 2D points lifted to z = 0 (no deskewing), followed by a few point-to-line Gauss–Newton
  steps. The covariance is the point-to-line Hessian at convergence, ``Σ = s·σ̂²·H⁻¹`` with
  ``σ̂²`` the residual variance and ``s`` = ``covariance_scale``. The point-to-point Hessian
  of the issue text has an isotropic translation block (``Σ Jᵀ J = N·I``) whatever the
  geometry, so it cannot make a corridor uncertain along its axis; the point-to-line Hessian
  (the "Hessian method" of Bengtsson & Baerveldt 2003) can, and is used instead.
* :class:`Open3dMatcher` (``open3d``, extra ``pulslam[open3d]``): Open3D point-to-point ICP,
  covariance from ``get_information_matrix_from_point_clouds`` scaled by the residual variance.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from pulslam.errors import InvalidArgumentError
from pulslam.slam.config import MatcherConfig
from pulslam.slam.line_target import (
    LineTarget,
    clean_points,
    combine_targets,
    faces_viewpoint,
    prepare_line_target,
    rotate_vectors,
    transform_points,
    visible_neighbour,
)
from pulslam.slam.uncertainty import heading_std, position_std
from pulslam.types import FloatArray, Pose, compose, wrap_angle

__all__ = ["KissIcpMatcher", "LineTarget", "MatchResult", "Open3dMatcher", "ScanMatcher",
           "clean_points", "combine_targets", "covariance_from_hessian", "faces_viewpoint",
           "make_matcher", "matrix_to_pose", "point_to_line_refine", "pose_to_matrix",
           "prepare_line_target", "rotate_vectors", "transform_points"]


@dataclass(frozen=True)
class MatchResult:
    """Outcome of one registration.

    Attributes:
        delta: ``(3,)`` pose of the source frame in the target frame (x, y [m], theta [rad]).
        covariance: ``(3, 3)`` covariance of ``delta`` in its local tangent space.
        fitness: fraction of source points with an inlier correspondence, in [0, 1].
        rmse: RMS point-to-line residual of the inliers, m.
        n_inliers: number of inlier correspondences.
        converged: ``True`` when the match passed the fitness / residual / sanity checks.
        status: ``"ok"``, ``"too_few_points"``, ``"diverged"`` or ``"poor_fit"``.
    """

    delta: Pose
    covariance: FloatArray
    fitness: float
    rmse: float
    n_inliers: int
    converged: bool
    status: str


@runtime_checkable
class ScanMatcher(Protocol):
    """Registers a source point set to a target point set."""

    def prepare(self, points: FloatArray) -> LineTarget:
        """Pre-process a target point set ``(M, 2)`` once (down-sampling, normals)."""
        ...

    def match(
        self, source: FloatArray, target: FloatArray | LineTarget, initial_guess: Pose,
        guess_covariance: FloatArray | None = None,
    ) -> MatchResult:
        """Pose of ``source``'s frame in ``target``'s frame, starting from ``initial_guess``.

        ``target`` is a point set ``(M, 2)`` or a :class:`LineTarget` prepared by the matcher.
        ``guess_covariance``: ``(3, 3)`` how uncertain the guess is (a matcher may start from
        more than one pose when it is large; ``None`` = a good guess).
        """
        ...


def pose_to_matrix(pose: Pose) -> FloatArray:
    """``(4, 4)`` homogeneous transform of a planar pose lifted to 3D (z = 0)."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    mat = np.eye(4)
    mat[0, 0], mat[0, 1], mat[1, 0], mat[1, 1] = c, -s, s, c
    mat[0, 3], mat[1, 3] = pose[0], pose[1]
    return mat


def matrix_to_pose(mat: FloatArray) -> Pose:
    """Planar pose ``(3,)`` of a ``(4, 4)`` transform (yaw from the rotation's first column)."""
    return np.array([mat[0, 3], mat[1, 3], np.arctan2(mat[1, 0], mat[0, 0])], dtype=np.float64)


@dataclass(frozen=True)
class _LineFit:
    pose: Pose
    hessian: FloatArray
    residual_var: float
    fitness: float
    rmse: float
    n_inliers: int


def point_to_line_refine(
    source: FloatArray,
    target: LineTarget,
    guess: Pose,
    *,
    iterations: int,
    max_correspondence: float,
    inlier_distance: float,
    sigma: FloatArray | None = None,
    min_cosine: float | None = None,
) -> _LineFit:
    """Gauss–Newton on point-to-line residuals ``nᵀ(R p + t − m)`` with right perturbations.

    Args:
        source: ``(N, 2)`` source points (source frame).
        target: the prepared target (reference frame).
        guess: ``(3,)`` initial pose of the source frame in the reference frame.
        iterations: Gauss–Newton steps (0 = only evaluate at ``guess``).
        max_correspondence: nearest-neighbour search radius, m.
        inlier_distance: a residual counts as an inlier when ``|r| ≤ max(inlier_distance,
            3 σ_i)``, m.
        sigma: ``(N,)`` prior standard deviation of each residual, m (range noise model);
            ``None`` = ``inlier_distance / 2`` for all.
        min_cosine: with an oriented target, a source point corresponds to the nearest of its
            few nearest target points that faces the source's sensor (:func:`faces_viewpoint`
            at the current pose); ``None`` = the nearest, whichever side it was seen from.

    Each step minimises ``Σ ρ(r_i / σ_i)`` (Cauchy ρ, scale 2) over the inliers. Returns the
    refined pose, the information ``H = Σ Jᵢᵀ Jᵢ / σ_i²`` of the inliers at the final pose
    (local tangent space, order x, y, theta), the normalised residual variance
    ``Σ (r_i/σ_i)² / (n − 3)``, fitness and the inliers' RMS residual in metres.
    """
    pose = np.asarray(guess, dtype=np.float64).copy()
    n_src = len(source)
    sig = (np.full(n_src, 0.5 * inlier_distance) if sigma is None
           else np.asarray(sigma, dtype=np.float64))
    band = np.maximum(inlier_distance, 3.0 * sig)
    empty = len(target.points) == 0 or target.tree is None
    done = False
    for step in range(iterations + 1):
        moved = transform_points(pose, source)
        if empty:
            dist = np.full(n_src, np.inf)
            idx = np.zeros(n_src, dtype=np.int64)
            normal = np.zeros((n_src, 2))
            m = np.zeros((n_src, 2))
        elif min_cosine is None or not target.oriented:
            dist, idx = target.tree.query(moved, k=1, distance_upper_bound=max_correspondence)
            idx = np.where(np.isfinite(dist), idx, 0)
            normal = target.normals[idx]
            m = target.points[idx]
        else:
            dist, idx = visible_neighbour(target, moved, pose, max_correspondence, min_cosine)
            normal = target.normals[idx]
            m = target.points[idx]
        found = np.isfinite(dist)
        r = np.einsum("ij,ij->i", normal, moved - m)
        inl = found & (np.abs(r) <= band)
        c, s = np.cos(pose[2]), np.sin(pose[2])
        # n^T R [I, perp(p)]: rotate the normal into the source frame.
        nl = np.column_stack((c * normal[:, 0] + s * normal[:, 1],
                              -s * normal[:, 0] + c * normal[:, 1]))
        jac = np.column_stack((nl[:, 0], nl[:, 1],
                               -nl[:, 0] * source[:, 1] + nl[:, 1] * source[:, 0]))
        j_in, r_in, s_in = jac[inl], r[inl], sig[inl]
        if done or step == iterations or len(r_in) < 3:
            break
        u = r_in / s_in
        w = 1.0 / (s_in**2 * (1.0 + (0.5 * u) ** 2))
        hess = (j_in * w[:, None]).T @ j_in
        grad = (j_in * w[:, None]).T @ r_in
        try:
            xi = -np.linalg.solve(hess + 1e-9 * np.eye(3), grad)
        except np.linalg.LinAlgError:
            break
        pose = compose(pose, xi)
        # After a negligible step, one more pass evaluates the residuals at the final pose.
        done = bool(np.hypot(xi[0], xi[1]) < 1e-6 and abs(xi[2]) < 1e-7)
    n_in = int(inl.sum())
    info = (j_in / s_in[:, None] ** 2).T @ j_in
    dof = max(n_in - 3, 1)
    var = float(np.sum((r_in / s_in) ** 2) / dof) if n_in else float("inf")
    rmse = float(np.sqrt(np.mean(r_in**2))) if n_in else float("inf")
    return _LineFit(pose=pose, hessian=info, residual_var=var,
                    fitness=n_in / max(n_src, 1), rmse=rmse, n_inliers=n_in)


def covariance_from_hessian(
    hessian: FloatArray,
    residual_var: float,
    *,
    scale: float,
    min_sigma_xy: float,
    min_sigma_theta: float,
    max_sigma: float,
) -> FloatArray:
    """``Σ = scale·σ²·H⁻¹`` with each eigen-variance capped at ``max_sigma²`` and a floor.

    Directions the geometry does not constrain (a corridor's axis: a near-zero eigenvalue of
    ``H``) get the cap rather than an infinite variance; the diagonal floor
    ``diag(min_sigma_xy², min_sigma_xy², min_sigma_theta²)`` is added afterwards.
    """
    h = 0.5 * (hessian + hessian.T)
    lam, vec = np.linalg.eigh(h)
    var_cap = max_sigma**2
    with np.errstate(divide="ignore"):
        var = np.where(lam > 0, scale * residual_var / np.maximum(lam, 1e-300), var_cap)
    var = np.minimum(var, var_cap)
    cov = (vec * var) @ vec.T
    cov += np.diag([min_sigma_xy**2, min_sigma_xy**2, min_sigma_theta**2])
    return 0.5 * (cov + cov.T)


def _failed(guess: Pose, status: str, max_sigma: float) -> MatchResult:
    return MatchResult(delta=np.asarray(guess, dtype=np.float64).copy(),
                       covariance=np.eye(3) * max_sigma**2, fitness=0.0, rmse=float("inf"),
                       n_inliers=0, converged=False, status=status)


class KissIcpMatcher:
    """KISS-ICP registration of 2D scans lifted to z = 0, with a point-to-line covariance.

    Args:
        config: the matcher section (:class:`~pulslam.slam.config.MatcherConfig`; its field
            docs are the reference): voxel size (the source is down-sampled at half of it),
            the range window applied to both point sets, KISS-ICP's iteration cap (run in
            chunks of 5, stopped when a chunk moves the pose by < ``chunk_tolerance``) and
            kernel, the inlier and fit thresholds, the covariance floor / cap / scale (see
            :func:`covariance_from_hessian`), the range noise model ``σ(r) = √(floor² +
            (fraction·r)²)`` that weights residuals by ``1 / (2 σ(r)²)``, and the target
            normals' neighbourhood. ``None`` = defaults.
    """

    def __init__(self, config: MatcherConfig | None = None) -> None:
        cfg = config or MatcherConfig()
        from kiss_icp.registration import Registration

        if cfg.max_range <= cfg.min_range:
            raise InvalidArgumentError(
                f"matcher needs max_range > min_range, got [{cfg.min_range}, {cfg.max_range}]"
            )
        self.config = cfg
        # Read on every match: plain attributes, their values (and defaults) from the config.
        self.voxel_size, self.min_range, self.max_range = (cfg.voxel_size, cfg.min_range,
                                                           cfg.max_range)
        self._min_cosine = cfg.visibility_cosine if cfg.visible_faces else None
        self.max_correspondence, self.kernel = cfg.max_correspondence, cfg.kernel
        self.refine_iterations, self.inlier_distance = cfg.refine_iterations, cfg.inlier_distance
        self.min_points, self.min_fitness, self.max_rmse = (cfg.min_points, cfg.min_fitness,
                                                            cfg.max_rmse)
        self.min_sigma_xy, self.min_sigma_theta = cfg.min_sigma_xy, cfg.min_sigma_theta
        self.max_sigma, self.covariance_scale = cfg.max_sigma, cfg.covariance_scale
        self.range_sigma_floor = cfg.range_sigma_floor
        self.range_sigma_fraction = cfg.range_sigma_fraction
        self.normal_neighbours, self.normal_radius = cfg.normal_neighbours, cfg.normal_radius
        self.max_iterations, self.chunk_tolerance = cfg.max_iterations, cfg.chunk_tolerance
        self.coarse_voxel, self.coarse_heading_sigmas = cfg.coarse_voxel, cfg.coarse_heading_sigmas
        self._chunk = min(5, cfg.max_iterations)
        self._registration = Registration(
            max_num_iterations=self._chunk, convergence_criterion=cfg.convergence,
            max_num_threads=1,
        )

    @classmethod
    def from_config(cls, config: MatcherConfig) -> KissIcpMatcher:
        """Build from a :class:`MatcherConfig` (same as the constructor)."""
        return cls(config)

    def _downsample(self, points: FloatArray) -> FloatArray:
        """One point per ``voxel_size / 2`` voxel (KISS-ICP's voxel filter), ``(M', 2)``."""
        from kiss_icp.voxelization import voxel_down_sample

        pts3 = np.column_stack((points, np.zeros(len(points))))
        return np.asarray(voxel_down_sample(pts3, 0.5 * self.voxel_size))[:, :2].copy()

    def _kiss_align(self, source: FloatArray, target: FloatArray, guess: Pose,
                    coarse: float = 0.0, heading_bound: float = np.inf) -> Pose | None:
        from kiss_icp.mapping import VoxelHashMap
        from kiss_icp.voxelization import voxel_down_sample

        lifted = np.column_stack((source, np.zeros(len(source))))
        tgt3 = np.column_stack((target, np.zeros(len(target))))
        src3 = voxel_down_sample(lifted, 0.5 * self.voxel_size)
        vmap = VoxelHashMap(voxel_size=self.voxel_size, max_distance=1e9,
                            max_points_per_voxel=20)
        vmap.add_points(tgt3)
        # KISS-ICP runs to its iteration cap when its criterion is strict, so iterate in short
        # chunks and stop once a chunk barely moves the pose (most matches: one or two).
        mat = pose_to_matrix(guess)
        if coarse > 0.0:
            # KISS-ICP looks for a neighbour in the 27 voxels around a point only: a pose
            # off by more than about a voxel finds no pairs. A coarse map first widens that.
            cmap = VoxelHashMap(voxel_size=coarse, max_distance=1e9, max_points_per_voxel=20)
            cmap.add_points(tgt3)
            cm = self._kiss_stage(voxel_down_sample(lifted, 0.5 * coarse), cmap, mat,
                                  3.0 * coarse, coarse)
            if cm is not None:
                # Keep its heading only: far returns fix the heading even on coarse voxels,
                # while along a direction the walls leave flat (a corridor's axis) the coarse
                # pass slides, and the fine pass would not bring the position back.
                # A turn beyond the guess's own bound is an aliased fit on the coarse voxels.
                start, turned = matrix_to_pose(mat), matrix_to_pose(cm)
                if abs(wrap_angle(turned[2] - start[2])) <= heading_bound:
                    mat = pose_to_matrix(np.array([start[0], start[1], turned[2]]))
        fine = self._kiss_stage(src3, vmap, mat, self.max_correspondence, self.kernel)
        if fine is None:
            return None
        mat = fine
        # Out-of-plane motion means the 6-DoF solve left the plane: treat as diverged.
        if abs(mat[2, 3]) > 0.05 or abs(mat[2, 2]) < np.cos(np.radians(2.0)):
            return None
        return matrix_to_pose(mat)

    def _kiss_stage(self, src3: FloatArray, vmap: object, mat: FloatArray, max_corr: float,
                    kernel: float) -> FloatArray | None:
        """KISS-ICP from ``mat`` on ``vmap`` in chunks until a chunk barely moves the pose;
        ``None`` when it leaves the finite numbers."""
        done = 0
        while done < self.max_iterations:
            prev = mat
            mat = np.asarray(self._registration.align_points_to_map(
                points=src3, voxel_map=vmap, initial_guess=prev,
                max_correspondance_distance=max_corr, kernel=kernel,
            ), dtype=np.float64)
            done += self._chunk
            if not np.all(np.isfinite(mat)):
                return None
            step = np.linalg.solve(prev, mat)
            if np.hypot(step[0, 3], step[1, 3]) < self.chunk_tolerance and abs(step[1, 0]) < (
                    self.chunk_tolerance):
                break
        return mat

    def prepare(self, points: FloatArray) -> LineTarget:
        """Down-sample a target point set ``(M, 2)`` and estimate its line normals.

        Prepare each keyframe's scan once and combine prepared scans with
        :func:`combine_targets`: matching against a :class:`LineTarget` skips this work.
        """
        tgt = self._downsample(clean_points(points, 0.0, np.inf))
        if len(tgt) == 0:
            return LineTarget(np.zeros((0, 2)), np.zeros((0, 2)), None, tgt)
        return prepare_line_target(tgt, neighbours=self.normal_neighbours,
                                   radius=self.normal_radius)

    def match(
        self, source: FloatArray, target: FloatArray | LineTarget, initial_guess: Pose,
        guess_covariance: FloatArray | None = None,
    ) -> MatchResult:
        """Register ``source`` (its frame) to ``target`` (reference frame); see module doc.

        With ``coarse_voxel`` and a ``guess_covariance`` under which the guess may move the
        source's points (3 σ at their median range) farther than the fine search reaches (one
        ``voxel_size``), KISS-ICP first aligns on ``coarse_voxel`` voxels; the fine alignment
        starts from the guess's position and that heading, when it lies within
        ``coarse_heading_sigmas`` σθ of the guess's (else from the guess).

        ``target`` is a point set ``(M, 2)`` or a prepared :class:`LineTarget`; a point set is
        taken as seen from its frame's origin (a scan in its own frame). With
        ``visible_faces`` (the default) a target point whose surface faces away from the guess's
        sensor position is left out of the ICP, and the point-to-line pass pairs each source
        point with the nearest target surface that faces it.
        """
        guess = np.asarray(initial_guess, dtype=np.float64)
        if guess.shape != (3,) or not np.all(np.isfinite(guess)):
            raise InvalidArgumentError(f"initial_guess must be 3 finite numbers, got {guess!r}")
        src = clean_points(source, self.min_range, self.max_range)
        prepared = target if isinstance(target, LineTarget) else self.prepare(target)
        if prepared.tree is None and len(prepared.points):
            prepared = combine_targets([(np.zeros(3), prepared)])
        tgt = prepared.all_points if prepared.all_points is not None else prepared.points
        if self._min_cosine is not None and prepared.oriented and prepared.all_normals is not None:
            tgt = tgt[faces_viewpoint(tgt, prepared.all_normals, guess[:2], self._min_cosine)]
        if len(src) < self.min_points or len(tgt) < self.min_points:
            return _failed(guess, "too_few_points", self.max_sigma)
        coarse, bound = self._coarse_plan(src, guess_covariance)
        aligned = self._kiss_align(src, tgt, guess, coarse=coarse, heading_bound=bound)
        if aligned is None:
            return _failed(guess, "diverged", self.max_sigma)
        return self._finish(src, prepared, aligned)

    def _coarse_plan(self, src: FloatArray,
                     guess_covariance: FloatArray | None) -> tuple[float, float]:
        """``(voxel size, heading bound)`` of the coarse first alignment (``(0, inf)`` = none;
        see :meth:`match`).

        The guess may move a point at the scan's median range ``r`` by
        ``d = 3 (σ_xy + σθ r)``; KISS-ICP finds pairs about one voxel away. When ``d`` exceeds
        ``voxel_size``, the coarse map's voxels are ``coarse_voxel`` large, and its heading is
        kept within ``coarse_heading_sigmas`` σθ of the guess's.
        """
        if self.coarse_voxel <= 0.0 or guess_covariance is None or len(src) == 0:
            return 0.0, np.inf
        sigma_theta = heading_std(guess_covariance)
        reach = float(np.median(np.hypot(src[:, 0], src[:, 1])))
        if 3.0 * (position_std(guess_covariance) + sigma_theta * reach) <= self.voxel_size:
            return 0.0, np.inf
        return self.coarse_voxel, self.coarse_heading_sigmas * sigma_theta

    def _finish(self, src: FloatArray, line_target: LineTarget, aligned: Pose) -> MatchResult:
        # Both scans see a wall with the range noise of the source point's range: √2 σ(r).
        rng = np.hypot(src[:, 0], src[:, 1])
        sigma = np.sqrt(2.0 * (self.range_sigma_floor**2
                               + (self.range_sigma_fraction * rng) ** 2))
        fit = point_to_line_refine(
            src, line_target, aligned, iterations=self.refine_iterations,
            max_correspondence=self.max_correspondence, inlier_distance=self.inlier_distance,
            sigma=sigma, min_cosine=self._min_cosine,
        )
        if fit.n_inliers < max(3, self.min_points // 2) or not np.all(np.isfinite(fit.pose)):
            return _failed(aligned, "diverged", self.max_sigma)
        cov = covariance_from_hessian(
            fit.hessian, fit.residual_var, scale=self.covariance_scale,
            min_sigma_xy=self.min_sigma_xy, min_sigma_theta=self.min_sigma_theta,
            max_sigma=self.max_sigma,
        )
        ok = fit.fitness >= self.min_fitness and fit.rmse <= self.max_rmse
        pose = np.array([fit.pose[0], fit.pose[1], wrap_angle(fit.pose[2])])
        return MatchResult(delta=pose, covariance=cov, fitness=fit.fitness, rmse=fit.rmse,
                           n_inliers=fit.n_inliers, converged=ok,
                           status="ok" if ok else "poor_fit")


class Open3dMatcher:
    """Open3D point-to-point ICP (optional extra ``pulslam[open3d]``).

    The covariance is the inverse of the planar block (tx, ty, yaw) of Open3D's
    ``get_information_matrix_from_point_clouds`` (6×6, order rx, ry, rz, tx, ty, tz) after
    marginalising the out-of-plane directions, times the residual variance, plus the floor
    of :func:`covariance_from_hessian`. Fitness and RMSE are Open3D's.
    """

    def __init__(self, config: MatcherConfig | None = None) -> None:
        cfg = config or MatcherConfig()
        try:
            import open3d  # noqa: F401
        except (ImportError, OSError) as err:
            raise ImportError(
                "the 'open3d' scan matcher needs the optional extra: pip install 'pulslam[open3d]'"
                " (and the system library libusb-1.0-0)"
            ) from err
        self.config = cfg  # KISS-ICP-only fields are ignored
        self.max_correspondence, self.max_iterations = cfg.max_correspondence, cfg.max_iterations
        self.min_range, self.max_range = cfg.min_range, cfg.max_range
        self.min_points = cfg.min_points
        self.min_fitness, self.max_rmse = cfg.min_fitness, cfg.max_rmse
        self.min_sigma_xy, self.min_sigma_theta = cfg.min_sigma_xy, cfg.min_sigma_theta
        self.max_sigma, self.covariance_scale = cfg.max_sigma, cfg.covariance_scale

    @classmethod
    def from_config(cls, config: MatcherConfig) -> Open3dMatcher:
        """Build from a :class:`MatcherConfig` (same as the constructor)."""
        return cls(config)

    def prepare(self, points: FloatArray) -> LineTarget:
        """Wrap a point set for :func:`combine_targets` (Open3D needs no normals)."""
        pts = clean_points(points, 0.0, np.inf)
        return LineTarget(pts, np.zeros((len(pts), 2)), None, pts)

    def match(
        self, source: FloatArray, target: FloatArray | LineTarget, initial_guess: Pose,
        guess_covariance: FloatArray | None = None,
    ) -> MatchResult:
        """Register ``source`` to ``target`` with Open3D ICP; see the class doc
        (``guess_covariance`` is not used)."""
        import open3d as o3d

        guess = np.asarray(initial_guess, dtype=np.float64)
        src = clean_points(source, self.min_range, self.max_range)
        if isinstance(target, LineTarget):
            target = target.all_points if target.all_points is not None else target.points
        tgt = clean_points(target, 0.0, np.inf)
        if len(src) < self.min_points or len(tgt) < self.min_points:
            return _failed(guess, "too_few_points", self.max_sigma)
        reg = o3d.pipelines.registration
        pc_s = o3d.geometry.PointCloud(
            o3d.utility.Vector3dVector(np.column_stack((src, np.zeros(len(src))))))
        pc_t = o3d.geometry.PointCloud(
            o3d.utility.Vector3dVector(np.column_stack((tgt, np.zeros(len(tgt))))))
        result = reg.registration_icp(
            pc_s, pc_t, self.max_correspondence, pose_to_matrix(guess),
            reg.TransformationEstimationPointToPoint(),
            reg.ICPConvergenceCriteria(max_iteration=self.max_iterations),
        )
        mat = np.asarray(result.transformation, dtype=np.float64)
        if not np.all(np.isfinite(mat)) or len(result.correspondence_set) < 3:
            return _failed(guess, "diverged", self.max_sigma)
        info6 = np.asarray(reg.get_information_matrix_from_point_clouds(
            pc_s, pc_t, self.max_correspondence, mat), dtype=np.float64)
        keep, drop = [3, 4, 2], [0, 1, 5]
        a = info6[np.ix_(keep, keep)]
        b = info6[np.ix_(keep, drop)]
        c = info6[np.ix_(drop, drop)]
        info3 = a - b @ np.linalg.pinv(c) @ b.T
        rmse = float(result.inlier_rmse)
        cov = covariance_from_hessian(
            info3, max(rmse, 1e-6) ** 2, scale=self.covariance_scale,
            min_sigma_xy=self.min_sigma_xy, min_sigma_theta=self.min_sigma_theta,
            max_sigma=self.max_sigma,
        )
        ok = result.fitness >= self.min_fitness and rmse <= self.max_rmse
        return MatchResult(delta=matrix_to_pose(mat), covariance=cov,
                           fitness=float(result.fitness), rmse=rmse,
                           n_inliers=len(result.correspondence_set), converged=ok,
                           status="ok" if ok else "poor_fit")


def make_matcher(config: MatcherConfig | None = None) -> ScanMatcher:
    """The matcher named by ``config.kind`` (``kiss_icp`` default, ``open3d`` optional)."""
    cfg = config or MatcherConfig()
    if cfg.kind == "open3d":
        return Open3dMatcher.from_config(cfg)
    return KissIcpMatcher.from_config(cfg)

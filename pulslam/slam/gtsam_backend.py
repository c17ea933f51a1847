"""The default SLAM backend: scan-matching odometry + GTSAM iSAM2 pose graph + loop closure.

One update, as data (all poses world frame, covariances local frame as GTSAM's Pose2):

1. The odometry increment is composed onto ``rel``, the motion since the newest keyframe,
   and its covariance propagated to first order. Between keyframes the estimate is
   ``keyframe ⊕ rel`` with ``Σ = Ad(rel⁻¹) Σ_kf Ad(rel⁻¹)ᵀ + Σ_rel`` — no optimisation.
2. When ``rel`` exceeds ``keyframe_distance`` or ``keyframe_rotation`` (or the newest
   keyframe has no usable scan yet) a keyframe is made: its scan is matched against the
   local map of the last ``submap_keyframes`` keyframes with scans (in the frame of the
   newest of them, the *reference*), starting from the odometry prediction. A match that
   converged and agrees with odometry (squared Mahalanobis distance ≤
   ``max_odometry_mahalanobis``) adds a scan-match between factor; the odometry between
   factor is added as well (``use_odometry_factor``). Without a match only the odometry
   factor enters, its covariance inflated by ``degraded_inflation``.
3. iSAM2 gets only the new factors; the keyframe's marginal covariance is read once.
4. Loop closure (every ``every``-th keyframe): candidates near the estimate
   (:mod:`pulslam.slam.loop_closure`), verified by matching; accepted closures are robust
   factors. If a closure moves any keyframe by more than ``reintegrate_threshold`` the grid
   is rebuilt from the stored keyframe scans and the trajectory rows are moved with their
   keyframes.

Bad input never stops the backend: a scan with too few valid returns (NaN, all ``inf``,
fewer than ``min_points``), a diverging or inconsistent match, an invalid odometry increment
or a GTSAM indeterminant-system error all fall back to odometry with inflated covariance,
with ``Estimate.degraded = True`` and ``status`` naming the reason (``scan_invalid``,
``matcher_diverged``, ``odometry_invalid``, ``optimizer_failed``).

If even the fallback update fails and the pose graph cannot be rebuilt (it is
:attr:`~pulslam.slam.pose_graph.PoseGraph.broken`), no GTSAM error leaves :meth:`update`:
the backend dead-reckons on odometry from the last good keyframe (covariance inflated by
``degraded_inflation``, ``status = "optimizer_failed"``) and at every keyframe-worthy motion
restarts the graph at the dead-reckoned pose with a prior of the dead-reckoned covariance
(:meth:`~pulslam.slam.pose_graph.PoseGraph.restart`); once that succeeds SLAM resumes, with
loop closures and re-use limited to the keyframes of the new graph.

Odometry covariances may carry ``inf`` variances on the diagonal, meaning "no information on
this axis": the odometry factor's information is then zero there (GTSAM raises an
indeterminant-system error if nothing else constrains that axis, which triggers the
fallback with ``unknown_axis_sigma`` in place of the missing variance).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pulslam.errors import InvalidArgumentError, SlamError
from pulslam.slam.backends import GridBackend, inverse_pose, propagate_covariance
from pulslam.slam.base import Estimate, register_backend
from pulslam.slam.config import SlamConfig
from pulslam.slam.loop_closure import LoopClosureDetector
from pulslam.slam.matching import (
    LineTarget,
    ScanMatcher,
    clean_points,
    combine_targets,
    make_matcher,
)
from pulslam.slam.pose_graph import PoseGraph
from pulslam.slam.uncertainty import graph_d_optimality, se2_adjoint
from pulslam.types import FloatArray, Odometry, Pose, Scan, between, compose

UNKNOWN_AXIS_SIGMA = 1.0
"""Std (m or rad) substituted for an ``inf`` odometry variance when GTSAM needs a value."""


@dataclass
class _Keyframe:
    points: FloatArray | None  # (M, 2) float64 robot-frame points, None = no usable scan
    scan: Scan | None  # kept for re-integrating the grid
    row: int  # trajectory row of this keyframe
    target: LineTarget | None = None  # the matcher's prepared points, keyframe frame


def _split_odometry_cov(cov: FloatArray) -> tuple[FloatArray, FloatArray] | None:
    """``(finite covariance, unknown-axis mask)`` of an odometry covariance, or ``None``.

    ``inf`` diagonal entries (with zero off-diagonals in their rows) mark axes without
    information; they are set to 0 in the returned covariance and flagged in the mask.
    """
    c = np.asarray(cov, dtype=np.float64)
    if c.shape != (3, 3):
        return None
    if np.isfinite(c).all():
        c = 0.5 * (c + c.T)
        # Sylvester's criterion: all leading principal minors positive.
        m1 = c[0, 0]
        m2 = c[0, 0] * c[1, 1] - c[0, 1] * c[1, 0]
        if m1 > 0 and m2 > 0 and np.linalg.det(c) > 0:
            return c, np.zeros(3, dtype=bool)
        return None
    unknown = np.isinf(np.diag(c)) & (np.diag(c) > 0)
    finite = c.copy()
    for a in np.flatnonzero(unknown):
        off = np.delete(finite[a], a)
        if np.any(off != 0) or np.any(np.delete(finite[:, a], a) != 0):
            return None
        finite[a, a] = 0.0
    if not np.all(np.isfinite(finite)):
        return None
    known = ~unknown
    sub = 0.5 * (finite + finite.T)[np.ix_(known, known)]
    if sub.size:
        try:
            np.linalg.cholesky(sub)
        except np.linalg.LinAlgError:
            return None
    return 0.5 * (finite + finite.T), unknown


@register_backend("gtsam")
class GtsamBackend(GridBackend):
    """Scan matching (KISS-ICP) + iSAM2 pose graph + loop closure + occupancy grid.

    Args:
        config: SLAM settings (sections ``matcher``, ``pose_graph``, ``loop_closure``,
            ``grid``, ``odometry``); ``None`` = defaults.
        rng: unused (the backend is deterministic); accepted like every backend.
        matcher: a :class:`~pulslam.slam.matching.ScanMatcher` to use instead of the one
            ``config.matcher`` names.
    """

    def __init__(
        self,
        config: SlamConfig | None = None,
        *,
        rng: np.random.Generator | None = None,
        matcher: ScanMatcher | None = None,
    ) -> None:
        super().__init__(config, rng=rng)
        self._matcher = matcher if matcher is not None else make_matcher(self.config.matcher)
        self._detector = LoopClosureDetector(self.config.loop_closure)
        self._init_state()

    def _init_state(self) -> None:
        pg = self.config.pose_graph
        self._graph = PoseGraph(
            pg.relinearize_threshold, pg.relinearize_skip, pg.wildfire_threshold,
            large_graph_nodes=pg.large_graph_keyframes,
            large_thresholds=(pg.large_relinearize_threshold, pg.large_wildfire_threshold))
        self._keyframes: list[_Keyframe] = []
        self._kf_poses = np.zeros((256, 3))
        self._kf_cov = np.eye(3)
        self._rel = np.zeros(3)
        self._rel_cov = np.zeros((3, 3))
        self._rel_unknown = np.zeros(3, dtype=bool)
        self._row_kf = np.zeros(1024, dtype=np.int64)
        self._row_rel = np.zeros((1024, 3))
        self._n_rows = 0
        self._loops = 0
        self._rejected = 0
        self._degraded_keyframes = 0
        self._has_scan = np.zeros(256, dtype=bool)
        self._grid_poses = np.zeros((256, 3))  # pose each keyframe scan was last integrated at
        self._last_full_refresh = 0
        self._stale = False  # keyframe poses / trajectory rows lag iSAM2 after small closures
        # Trajectory rows are moved onto refreshed keyframe poses only when someone asks for
        # them: (row count, keyframe poses) of the latest full refresh, or None.
        self._row_move: tuple[int, FloatArray] | None = None
        self._scan_reach = 0.0  # largest range_max of the keyframe scans
        self._anchor = 0  # keyframe that ``rel`` starts from (the newest, or a re-used one)
        self._linked: set[tuple[int, int]] = set()  # keyframe pairs joined by a re-use factor
        self._base = 0  # first keyframe in the live pose graph (moves when it is restarted)
        self._lost = False  # the graph is broken: dead reckoning until a restart succeeds
        self._restarts = 0

    # ------------------------------------------------------------------ properties
    @property
    def pose_graph(self) -> PoseGraph:
        """The underlying :class:`~pulslam.slam.pose_graph.PoseGraph` (keyframe nodes)."""
        return self._graph

    @property
    def n_keyframes(self) -> int:
        """Number of keyframes (nodes of the pose graph)."""
        return len(self._keyframes)

    def keyframe_poses(self) -> FloatArray:
        """``(K, 3)`` current keyframe pose estimates (world frame)."""
        if self._stale:
            self._full_refresh()
        return self._kf_poses[: len(self._keyframes)].copy()

    def trajectory(self) -> FloatArray:
        """``(K, 3)`` best estimate of every update's pose (rows move with their keyframes).

        Small loop closures leave older rows to be refreshed lazily: asking for the
        trajectory first copies every keyframe estimate from iSAM2 (O(n)).
        """
        if self._stale:
            self._full_refresh()
        self._apply_row_move()
        return super().trajectory()

    def keyframe_rows(self) -> FloatArray:
        """``(K,) int64`` trajectory row of each keyframe."""
        return np.array([kf.row for kf in self._keyframes], dtype=np.int64)

    def graph_log_det_information(self) -> float:
        """``log det Λ`` of the whole pose graph (see :meth:`PoseGraph.log_det_information`)."""
        return self._graph.log_det_information()

    def graph_d_optimality(self) -> float:
        """Whole-trajectory D-optimality ``exp(−log det Λ / 3K)`` over the K keyframes."""
        return graph_d_optimality(self.graph_log_det_information(), self.n_keyframes, 3)

    # ------------------------------------------------------------------ session
    def reset(self, pose: Pose, scan: Scan | None = None) -> Estimate:
        """Start at world ``pose`` (keyframe 0); ``scan``, if given, is keyframe 0's scan."""
        est = super().reset(pose, scan)
        if scan is not None:
            pts = self._scan_points(scan)
            if pts is not None:
                self._keyframes[0].points = pts
                self._keyframes[0].scan = scan
                self._keyframes[0].target = self._matcher.prepare(pts)
                self._mark_scan(0, scan)
        return est

    def _start(self, pose: Pose) -> FloatArray:
        self._init_state()
        pg = self.config.pose_graph
        prior = np.diag([pg.prior_sigma_xy**2, pg.prior_sigma_xy**2, pg.prior_sigma_theta**2])
        self._graph.add_pose(0, pose)
        self._graph.add_prior(0, pose, prior)
        self._graph.update()
        self._keyframes.append(_Keyframe(points=None, scan=None, row=0))
        self._kf_poses[0] = pose
        self._kf_cov = self._graph.marginal_covariance(0)
        self._record_row(0, np.zeros(3))
        return self._kf_cov.copy()

    # ------------------------------------------------------------------ bookkeeping
    def _record_row(self, kf: int, rel: Pose) -> None:
        if self._n_rows == self._row_kf.shape[0]:
            n = 2 * self._n_rows
            self._row_kf = np.resize(self._row_kf, n)
            rel_grown = np.zeros((n, 3))
            rel_grown[: self._n_rows] = self._row_rel[: self._n_rows]
            self._row_rel = rel_grown
        self._row_kf[self._n_rows] = kf
        self._row_rel[self._n_rows] = rel
        self._n_rows += 1

    def _set_kf_pose(self, i: int, pose: Pose) -> None:
        if i >= self._kf_poses.shape[0]:
            grown = np.zeros((2 * self._kf_poses.shape[0], 3))
            grown[: self._kf_poses.shape[0]] = self._kf_poses
            self._kf_poses = grown
            self._has_scan = np.concatenate((self._has_scan, np.zeros_like(self._has_scan)))
            self._grid_poses = np.concatenate((self._grid_poses, np.zeros_like(self._grid_poses)))
        self._kf_poses[i] = pose

    def _mark_scan(self, j: int, scan: Scan) -> None:
        """Keyframe ``j`` keeps ``scan`` for matching and map re-integration."""
        self._has_scan[j] = True
        self._scan_reach = max(self._scan_reach, float(scan.range_max))

    def _scan_points(self, scan: Scan) -> FloatArray | None:
        try:
            pts = scan.points()
        except (ValueError, IndexError, TypeError):
            return None
        m = self.config.matcher
        pts = clean_points(pts, m.min_range, m.max_range)
        return pts if len(pts) >= m.min_points else None

    # ------------------------------------------------------------------ the update
    def _step(self, scan: Scan, odometry: Odometry, true_pose: Pose | None) -> Estimate:
        status = "ok"
        degraded = False
        delta = np.asarray(odometry.delta, dtype=np.float64).reshape(-1)
        split = _split_odometry_cov(odometry.covariance)
        if delta.shape != (3,) or not np.all(np.isfinite(delta)) or split is None:
            # Garbage increment: no motion, but inflate the uncertainty.
            delta = np.zeros(3)
            base = self._rel_cov if np.any(self._rel_cov) else self._kf_cov
            q = self.config.pose_graph.degraded_inflation * base
            unknown = np.zeros(3, dtype=bool)
            status, degraded = "odometry_invalid", True
        else:
            q, unknown = split
        self._rel_cov = propagate_covariance(self._rel_cov, delta, q)
        self._rel_unknown |= unknown
        self._rel = compose(self._rel, delta)

        n_kf = len(self._keyframes)
        last = self._keyframes[self._anchor]
        moved = math.hypot(self._rel[0], self._rel[1]) >= self.config.pose_graph.keyframe_distance
        turned = abs(self._rel[2]) >= self.config.pose_graph.keyframe_rotation
        points = None
        if moved or turned or last.points is None:
            points = self._scan_points(scan)
        make_kf = moved or turned or (last.points is None and points is not None)
        extras: dict[str, float] = {}
        if make_kf and not self._lost and points is not None and self._try_reuse(points):
            make_kf = False
        if make_kf:
            if self._lost:
                made = self._try_restart(scan, points)
                kf_status, kf_degraded = "optimizer_failed", True
            else:
                kf_status, kf_degraded, extras, made = self._add_keyframe(scan, points)
            if kf_degraded:
                degraded = True
                status = kf_status if status == "ok" else status
            make_kf = made
        if self._lost:
            degraded, status = True, "optimizer_failed"
        extras["graph_restarts"] = float(self._restarts)
        if make_kf:
            pose = self._kf_poses[n_kf].copy()
            cov = self._kf_cov.copy()
            self._record_row(n_kf, np.zeros(3))
            kf_id = n_kf
        else:
            kf_id = self._anchor
            pose = compose(self._kf_poses[kf_id], self._rel)
            cov = self._dead_reckoned_cov()
            self._record_row(kf_id, self._rel.copy())
        return Estimate(
            pose=pose, covariance=cov, keyframe_id=kf_id, is_keyframe=make_kf,
            loop_closures=self._loops, rejected_loop_closures=self._rejected,
            degraded=degraded, status=status, extras=extras,
        )

    def _dead_reckoned_cov(self) -> FloatArray:
        """Covariance of ``anchor ⊕ rel``; ``rel``'s part inflated while the graph is lost."""
        ad = se2_adjoint(inverse_pose(self._rel))
        rel_cov = self._rel_cov * (self.config.pose_graph.degraded_inflation if self._lost
                                   else 1.0)
        cov = ad @ self._kf_cov @ ad.T + rel_cov
        if np.any(self._rel_unknown):
            cov = cov + np.diag(np.where(self._rel_unknown, UNKNOWN_AXIS_SIGMA**2, 0.0))
        return 0.5 * (cov + cov.T)

    def _lose_graph(self) -> None:
        """The graph is broken: dead-reckon from the anchor until a restart succeeds.

        The keyframe poses keep their last copied estimates (a broken iSAM2 is not asked
        again); the trajectory rows are moved onto them.
        """
        self._lost = True
        if self._stale:
            self._row_move = None  # superseded: every row is moved onto the current poses
            self._move_rows(self._n_rows, self._kf_poses)
            self._stale = False

    def _try_restart(self, scan: Scan, points: FloatArray | None) -> bool:
        """A fresh pose graph whose first node is a new keyframe at the dead-reckoned pose.

        Its prior is the dead-reckoned pose and covariance, so the uncertainty carries over.
        Returns whether it worked (else the backend keeps dead-reckoning).
        """
        j = len(self._keyframes)
        pose = compose(self._kf_poses[self._anchor], self._rel)
        cov = self._dead_reckoned_cov() + 1e-12 * np.eye(3)
        try:
            self._graph.restart(j, pose, cov, self._kf_poses[:j])
            kf_cov = self._graph.marginal_covariance(j)
        except (SlamError, InvalidArgumentError):
            return False
        self._restarts += 1
        self._lost = False
        self._base = j
        self._keyframes.append(_Keyframe(
            points=points, scan=scan if points is not None else None, row=self._n_rows,
            target=self._matcher.prepare(points) if points is not None else None))
        self._set_kf_pose(j, pose)
        self._grid_poses[j] = pose
        if points is not None:  # a new index: _has_scan[j] is still False
            self._mark_scan(j, scan)
        self._anchor = j
        self._kf_cov = kf_cov
        self._rel = np.zeros(3)
        self._rel_cov = np.zeros((3, 3))
        self._rel_unknown = np.zeros(3, dtype=bool)
        self._degraded_keyframes += 1
        return True

    def _reference(self) -> int | None:
        """The keyframe to match against: the anchor, if it has a scan."""
        return self._anchor if self._keyframes[self._anchor].points is not None else None

    def _local_map(self, ref: int, count: int) -> LineTarget:
        """Up to ``count`` keyframe scans ending at ``ref``, combined in ``ref``'s frame."""
        parts = []
        ref_pose = self._kf_poses[ref]
        i = ref
        while i >= 0 and len(parts) < count:
            kf = self._keyframes[i]
            if kf.target is not None:
                parts.append((between(ref_pose, self._kf_poses[i]), kf.target))
            i -= 1
        return combine_targets(parts)

    def _try_reuse(self, points: FloatArray) -> bool:
        """Re-anchor on an old keyframe where the robot is back instead of adding a node.

        An old keyframe (≥ ``min_separation`` keyframes older than the newest) within
        ``reuse_distance`` / ``reuse_rotation`` of the predicted pose whose map the scan
        matches (loop-closure verification, and a correction of the prediction below
        ``reuse_max_correction``) becomes the anchor: ``rel`` restarts from the
        match. The first time two keyframes are joined this way a robust factor links them
        (the anchor's odometry composed with the inverse match). The graph then grows with
        the explored area, not with time.
        """
        pg = self.config.pose_graph
        if not pg.reuse_keyframes:
            return False
        last = len(self._keyframes) - 1 - self.config.loop_closure.min_separation
        if last < 0:
            return False
        i = self._anchor
        pred = compose(self._kf_poses[i], self._rel)
        # A box test first: on a 10,000-keyframe graph the exact distances and angle
        # differences of every keyframe would cost more than the rest of the update.
        r = pg.reuse_distance
        xy = self._kf_poses[self._base : last + 1, :2]
        near = np.flatnonzero((np.abs(xy[:, 0] - pred[0]) <= r)
                              & (np.abs(xy[:, 1] - pred[1]) <= r)) + self._base
        if near.size == 0:
            return False
        d = self._kf_poses[near] - pred
        dist = np.hypot(d[:, 0], d[:, 1])
        dth = np.abs(np.angle(np.exp(1j * d[:, 2])))
        ok = (dist <= r) & (dth <= pg.reuse_rotation) & self._has_scan[near]
        if not np.any(ok):
            return False
        c = int(near[ok][np.argmin(dist[ok])])
        guess = between(self._kf_poses[c], pred)
        result = self._matcher.match(points, self._candidate_map(c), guess)
        verdict = self._detector.verify(result, guess)
        if not verdict.accepted or verdict.correction > pg.reuse_max_correction:
            return False
        if c != i and (min(i, c), max(i, c)) not in self._linked:
            m_inv = inverse_pose(result.delta)
            meas = compose(self._rel, m_inv)
            ad = se2_adjoint(result.delta)
            cov = ad @ (self._rel_cov + result.covariance) @ ad.T
            cov = 0.5 * (cov + cov.T) + 1e-12 * np.eye(3)
            lc = self.config.loop_closure
            self._graph.add_between(i, c, meas, cov, kind="loop", robust=lc.robust_kernel,
                                    kernel_width=lc.kernel_width)
            try:
                self._graph.update()
            except SlamError:
                if self._graph.broken:
                    self._lose_graph()
                return False
            self._linked.add((min(i, c), max(i, c)))
            self._loops += 1
            self._stale = True
            self._kf_poses[c] = self._graph.estimate(c)
        self._anchor = c
        self._rel = result.delta.copy()
        self._rel_cov = result.covariance.copy()
        self._rel_unknown = np.zeros(3, dtype=bool)
        self._kf_cov = self._graph.marginal_covariance(c)
        return True

    def _add_keyframe(
        self, scan: Scan, points: FloatArray | None
    ) -> tuple[str, bool, dict[str, float], bool]:
        """Add keyframe ``j``; returns ``(status, degraded, extras, made)``.

        ``made`` is ``False`` only when the graph broke and could not be restarted: the
        update is then dead-reckoned (see the module docstring).
        """
        pg = self.config.pose_graph
        j = len(self._keyframes)
        i = self._anchor
        prev_pose = self._kf_poses[i]
        guess_pose = compose(prev_pose, self._rel)
        status, degraded = "ok", False
        extras: dict[str, float] = {}
        ref = self._reference()
        match_delta = match_cov = None
        if points is None:
            status, degraded = "scan_invalid", True
        elif ref is not None:
            pred, pred_cov = self._rel.copy(), self._rel_cov  # ref is the anchor i
            target = self._local_map(ref, pg.submap_keyframes)
            result = self._matcher.match(points, target, pred)
            extras["match_fitness"] = result.fitness
            extras["match_rmse"] = result.rmse
            if result.converged:
                d = between(pred, result.delta)
                s = pred_cov + result.covariance
                s = s + np.diag(np.where(self._rel_unknown, UNKNOWN_AXIS_SIGMA**2, 0.0))
                try:
                    m2 = float(d @ np.linalg.solve(s, d))
                except np.linalg.LinAlgError:
                    m2 = float("inf")
                extras["match_mahalanobis"] = m2
                if m2 <= pg.max_odometry_mahalanobis:
                    match_delta, match_cov = result.delta, result.covariance
                    guess_pose = compose(self._kf_poses[ref], result.delta)
                else:
                    status, degraded = "matcher_diverged", True
            else:
                status, degraded = "matcher_diverged", True

        self._graph.add_pose(j, guess_pose)
        self._add_odometry_factor(i, j, inflate=match_delta is None and ref is not None)
        if match_delta is not None:
            assert ref is not None and match_cov is not None
            self._graph.add_between(ref, j, match_delta, match_cov, kind="match")
            assert points is not None
            self._extra_matches(ref, j, points, guess_pose)
        try:
            self._graph.update()
        except SlamError:
            status, degraded = "optimizer_failed", True
            if not self._fallback_keyframe(i, j, compose(prev_pose, self._rel)):
                # Even odometry alone cannot be solved: start a fresh graph here (or keep
                # dead-reckoning until that works) instead of letting the error escape.
                self._lose_graph()
                return status, degraded, extras, self._try_restart(scan, points)
        if degraded:
            self._degraded_keyframes += 1

        self._keyframes.append(_Keyframe(
            points=points, scan=scan if points is not None else None, row=self._n_rows,
            target=self._matcher.prepare(points) if points is not None else None))
        self._set_kf_pose(j, self._graph.estimate(j))
        self._grid_poses[j] = self._kf_poses[j]  # the base class integrates the scan here
        if points is not None:  # a new index: _has_scan[j] is still False
            self._mark_scan(j, scan)
        self._kf_poses[i] = self._graph.estimate(i)
        self._anchor = j
        self._kf_cov = self._graph.marginal_covariance(j)
        self._rel = np.zeros(3)
        self._rel_cov = np.zeros((3, 3))
        self._rel_unknown = np.zeros(3, dtype=bool)

        cfg = self.config.loop_closure
        if cfg.enabled and points is not None and j % cfg.every == 0:
            self._try_loop_closure(j, points)
        return status, degraded, extras, True

    def _fallback_keyframe(self, i: int, j: int, guess: Pose) -> bool:
        """Node ``j`` with only the inflated odometry factor; ``False`` if GTSAM fails."""
        if self._graph.broken:
            return False
        try:
            self._graph.add_pose(j, guess)
            self._add_odometry_factor(i, j, inflate=True, fill_unknown=True)
            self._graph.update()
        except SlamError:
            return False
        return True

    def _extra_matches(self, ref: int, j: int, points: FloatArray, pose: Pose) -> None:
        """Match keyframe ``j`` to each of ``extra_match_keyframes`` older scans alone."""
        count = self.config.pose_graph.extra_match_keyframes
        k = ref - 1
        while count > 0 and k >= self._base:
            kf = self._keyframes[k]
            if kf.target is not None:
                count -= 1
                guess = between(self._kf_poses[k], pose)
                result = self._matcher.match(points, combine_targets([(np.zeros(3), kf.target)]),
                                             guess)
                corr = between(guess, result.delta)
                if result.converged and math.hypot(corr[0], corr[1]) < 0.2:
                    self._graph.add_between(k, j, result.delta, result.covariance, kind="match")
            k -= 1

    def _add_odometry_factor(
        self, i: int, j: int, *, inflate: bool, fill_unknown: bool = False
    ) -> None:
        pg = self.config.pose_graph
        if not pg.use_odometry_factor and not inflate and not fill_unknown:
            return
        cov = self._rel_cov * (pg.degraded_inflation if inflate else 1.0)
        unknown = self._rel_unknown
        if fill_unknown and np.any(unknown):
            cov = cov + np.diag(np.where(unknown, UNKNOWN_AXIS_SIGMA**2, 0.0))
            unknown = np.zeros(3, dtype=bool)
        if np.any(unknown):
            known = ~unknown
            info = np.zeros((3, 3))
            sub = cov[np.ix_(known, known)]
            info[np.ix_(known, known)] = np.linalg.inv(sub + 1e-12 * np.eye(len(sub)))
            self._graph.add_between(i, j, self._rel, information=info, kind="odometry")
        else:
            self._graph.add_between(i, j, self._rel, cov + 1e-12 * np.eye(3), kind="odometry")

    def _refresh_recent(self, j: int, back: int = 1) -> None:
        for k in range(max(0, j - back), j):
            self._kf_poses[k] = self._graph.estimate(k)

    def _refresh_all(self) -> float:
        """Copy every keyframe estimate from iSAM2; return the largest translation moved."""
        n = len(self._keyframes)
        new = self._graph.estimates()[:n]
        old = self._kf_poses[:n]
        moved = float(np.max(np.hypot(new[:, 0] - old[:, 0], new[:, 1] - old[:, 1])))
        self._kf_poses[:n] = new
        return moved

    def _try_loop_closure(self, j: int, points: FloatArray) -> None:
        cfg = self.config.loop_closure
        usable = self._has_scan[: j + 1].copy()
        usable[: self._base] = False  # keyframes before a graph restart are no longer nodes
        cands = self._detector.candidates(j, self._kf_poses[j], self._kf_cov,
                                          self._kf_poses[: j + 1], usable)
        accepted = False
        largest = 0.0
        for cand in cands:
            target = self._candidate_map(cand.index)
            predicted = between(self._kf_poses[cand.index], self._kf_poses[j])
            result = self._matcher.match(points, target, predicted)
            verdict = self._detector.verify(result, predicted)
            if not verdict.accepted:
                self._rejected += 1
                continue
            self._graph.add_between(cand.index, j, result.delta, result.covariance, kind="loop",
                                    robust=cfg.robust_kernel, kernel_width=cfg.kernel_width)
            try:
                self._graph.update()
            except SlamError:
                self._rejected += 1
                if self._graph.broken:
                    # Keyframe j was committed: re-anchor a fresh graph on it.
                    self._restart_at(j)
                    return
                continue
            self._loops += 1
            accepted = True
            largest = max(largest, verdict.correction)
        if not accepted:
            return
        pg = self.config.pose_graph
        # A closure that barely corrects the prediction moves only nearby poses: refreshing
        # the recent keyframes is enough (O(1)); larger corrections, and every
        # ``full_refresh_every`` keyframes, copy all estimates and move the trajectory (O(n)).
        if largest > pg.refresh_threshold or j - self._last_full_refresh >= pg.full_refresh_every:
            self._full_refresh()
        else:
            self._set_kf_pose(j, self._graph.estimate(j))
            self._refresh_recent(j)
            self._stale = True
        self._kf_cov = self._graph.marginal_covariance(j)

    def _restart_at(self, j: int) -> None:
        """Restart the broken graph at existing keyframe ``j`` (its pose and covariance)."""
        try:
            self._graph.restart(j, self._kf_poses[j], self._kf_cov + 1e-12 * np.eye(3),
                                self._kf_poses[:j])
        except (SlamError, InvalidArgumentError):
            self._lose_graph()
            return
        self._restarts += 1
        self._base = j

    def _full_refresh(self) -> None:
        """Copy all keyframe estimates, move the trajectory rows, re-integrate if needed."""
        moved = self._refresh_all()
        self._last_full_refresh = len(self._keyframes) - 1
        self._stale = False
        # Only the latest refresh decides the rows recorded before it, so moving them (O(rows),
        # the longest part of a refresh) waits until the trajectory is read.
        self._row_move = (self._n_rows, self._kf_poses[: len(self._keyframes)].copy())
        if moved > self.config.pose_graph.reintegrate_threshold:
            self._reintegrate()

    def _candidate_map(self, c: int) -> LineTarget:
        """Scans of keyframes ``c−m … c+m`` (those with points) combined in ``c``'s frame."""
        parts = []
        m = self.config.loop_closure.map_keyframes
        for k in range(max(0, c - m), min(len(self._keyframes), c + m + 1)):
            kf = self._keyframes[k]
            if kf.target is not None:
                parts.append((between(self._kf_poses[c], self._kf_poses[k]), kf.target))
        return combine_targets(parts)

    def _apply_row_move(self) -> None:
        """Move the rows recorded before the latest full refresh onto its keyframe poses."""
        if self._row_move is not None:
            self._move_rows(*self._row_move)
            self._row_move = None

    def _move_rows(self, n: int, kf_poses: FloatArray) -> None:
        """Rows ``0 … n−1`` := their keyframe's pose in ``kf_poses`` ⊕ their offset."""
        kf = self._row_kf[:n]
        base = kf_poses[kf]
        rel = self._row_rel[:n]
        c, s = np.cos(base[:, 2]), np.sin(base[:, 2])
        rows = np.column_stack((
            base[:, 0] + c * rel[:, 0] - s * rel[:, 1],
            base[:, 1] + s * rel[:, 0] + c * rel[:, 1],
            np.angle(np.exp(1j * (base[:, 2] + rel[:, 2]))),
        ))
        # The row of the update in progress is appended by the base class afterwards.
        self._set_trajectory(np.arange(n), rows)

    def _reintegrate(self) -> None:
        """Re-integrate keyframe scans at their new poses after a closure moved them.

        Only the region that the scans of moved keyframes reach (at their old and new poses)
        is rebuilt, from every keyframe scan that reaches it, when that region covers less
        than ``region_rebuild_fraction`` of the grid; otherwise the whole grid. A keyframe
        counts as moved when its position plus its heading times the scan reach changed by
        more than half of ``reintegrate_threshold`` since its scan was integrated. This keeps
        a closure's cost proportional to the area it corrects, not to the map.
        """
        n = len(self._keyframes)
        ids = np.flatnonzero(self._has_scan[:n])
        if ids.size == 0:
            return
        new, old = self._kf_poses[ids], self._grid_poses[ids]
        grid = self.grid
        reach = self._scan_reach
        if grid.max_range is not None:
            reach = min(reach, grid.max_range)
        dth = np.abs(np.angle(np.exp(1j * (new[:, 2] - old[:, 2]))))
        shift = np.hypot(new[:, 0] - old[:, 0], new[:, 1] - old[:, 1]) + reach * dth
        moved = shift > 0.5 * self.config.pose_graph.reintegrate_threshold
        if not np.any(moved):
            return
        pts = np.vstack((new[moved, :2], old[moved, :2]))
        box = (pts[:, 0].min() - reach, pts[:, 0].max() + reach,
               pts[:, 1].min() - reach, pts[:, 1].max() + reach)
        gx0, gx1, gy0, gy1 = grid.extent
        share = ((min(box[1], gx1) - max(box[0], gx0)) * (min(box[3], gy1) - max(box[2], gy0))
                 / ((gx1 - gx0) * (gy1 - gy0)))
        if share >= self.config.pose_graph.region_rebuild_fraction:
            self.rebuild_grid([self._keyframes[i].scan for i in ids], new)  # type: ignore[misc]
            self._grid_poses[:n] = self._kf_poses[:n]
            return
        near = ((new[:, 0] >= box[0] - reach) & (new[:, 0] <= box[1] + reach)
                & (new[:, 1] >= box[2] - reach) & (new[:, 1] <= box[3] + reach))
        grid.rebuild_region([self._keyframes[i].scan for i in ids[near]],  # type: ignore[misc]
                            new[near], box)
        self._grid_poses[ids[moved]] = new[moved]

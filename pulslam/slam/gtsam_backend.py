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

import numpy as np

from pulslam.slam.backends import propagate_covariance
from pulslam.slam.base import Estimate, register_backend
from pulslam.slam.config import SlamConfig
from pulslam.slam.gtsam_closures import ClosureSearch
from pulslam.slam.gtsam_graph import UNKNOWN_AXIS_SIGMA, GraphKeeping
from pulslam.slam.gtsam_keyframes import Keyframe, KeyframeStore
from pulslam.slam.gtsam_places import place_search_state
from pulslam.slam.loop_closure import LoopClosureDetector
from pulslam.slam.loop_search import WindowSearch
from pulslam.slam.matching import ScanMatcher, make_matcher
from pulslam.slam.pose_graph import PoseGraph
from pulslam.slam.uncertainty import graph_d_optimality
from pulslam.types import FloatArray, Odometry, Pose, Scan, compose

__all__ = ["UNKNOWN_AXIS_SIGMA", "GtsamBackend"]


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
class GtsamBackend(ClosureSearch, GraphKeeping, KeyframeStore):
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
        self._keyframes: list[Keyframe] = []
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
        self._links: list[tuple[int, int, float]] = []  # (i, j, travel m) of the graph
        self._odometer = np.zeros(256)  # distance driven when each keyframe was made, m
        self._travel_cache: tuple[int, FloatArray] | None = None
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
        self._window = WindowSearch(self.config.loop_closure)
        self._closure_log: list[dict[str, object]] = []
        self._window_searches = 0
        self._recent_closures: list[float] = []  # odometer (m) of recent accepted gated closures
        self._contradicted: list[float] = []  # odometer (m) of closures the innovation gate refused
        self._places, self._pool = place_search_state(self.config.loop_closure)

    @property
    def pose_graph(self) -> PoseGraph:
        """The underlying :class:`~pulslam.slam.pose_graph.PoseGraph` (keyframe nodes)."""
        return self._graph

    def trajectory(self) -> FloatArray:
        """``(K, 3)`` best estimate of every update's pose (rows move with their keyframes).

        Small loop closures leave older rows to be refreshed lazily: asking for the
        trajectory first copies every keyframe estimate from iSAM2 (O(n)).
        """
        if self._stale:
            self._full_refresh()
        self._apply_row_move()
        return super().trajectory()

    def graph_log_det_information(self) -> float:
        """``log det Λ`` of the whole pose graph (see :meth:`PoseGraph.log_det_information`)."""
        return self._graph.log_det_information()

    def graph_d_optimality(self) -> float:
        """Whole-trajectory D-optimality ``exp(−log det Λ / 3K)`` over the K keyframes."""
        return graph_d_optimality(self.graph_log_det_information(), self.n_keyframes, 3)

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
        self._keyframes.append(Keyframe(points=None, scan=None, row=0))
        self._kf_poses[0] = pose
        self._kf_cov = self._graph.marginal_covariance(0)
        self._record_row(0, np.zeros(3))
        return self._kf_cov.copy()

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

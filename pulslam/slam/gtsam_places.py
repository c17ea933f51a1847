"""Place closures of the ``gtsam`` backend: the place search beyond the gate's reach.

Every keyframe is described by a place descriptor (2-D Scan Context of its local map,
:mod:`pulslam.slam.place_recognition`); the old keyframes beyond the gate's travel bound
(:meth:`PlaceClosures._trusted`) are searched by it, whatever the estimate says. The best
match is verified by correlative + ICP matching from the descriptor's hypothesis (same
place, its yaw) and the usual checks, and then waits in the consistency pool (PCM,
:mod:`pulslam.slam.closure_consistency`): such closures enter the graph only as a group of
mutually consistent ones; Gaussian factors. The pool also takes window matches
(``consistency_window``) and gated closures that complete a waiting group.

The helpers the gated and window searches (:class:`~pulslam.slam.gtsam_closures.ClosureSearch`)
share with the place search — the closure log, the closures' covariance, the travel bound —
live here too, at the base of the chain.
"""

from __future__ import annotations

import math

import numpy as np

from pulslam.errors import SlamError
from pulslam.slam.closure_consistency import ClosureHypothesis, ConsistencyModel, ConsistencyPool
from pulslam.slam.config import LoopClosureConfig
from pulslam.slam.correlative import RIVAL_SEPARATION, CorrelativeResult, correlative_match
from pulslam.slam.gtsam_keyframes import GtsamState
from pulslam.slam.line_target import rotate_vectors
from pulslam.slam.loop_closure import Verdict
from pulslam.slam.loop_search import ambiguity_verdict, graph_travel, widen_along_axis
from pulslam.slam.place_recognition import PlaceIndex
from pulslam.slam.uncertainty import heading_std
from pulslam.types import FloatArray, Pose, between


def place_search_state(config: LoopClosureConfig) -> tuple[PlaceIndex, ConsistencyPool]:
    """A fresh descriptor index and consistency pool for the ``loop_closure`` settings."""
    model = ConsistencyModel(chi2=config.consistency_chi2, sigma_base=config.consistency_sigma,
                             sigma_drift=config.consistency_drift)
    return (PlaceIndex(config.place_rings, config.place_sectors, config.place_radius),
            ConsistencyPool(model, config.consistency_min_group, config.consistency_min_span,
                            config.consistency_horizon, config.consistency_dominance,
                            config.consistency_retrace_slack, config.consistency_informative))


class PlaceClosures(GtsamState):
    """Place-recognition closures: descriptor search, verification, the consistency pool."""

    def _try_place_closure(self, j: int, points: FloatArray, searching: bool) -> float:
        """Describe keyframe ``j``; if ``searching``, look for its place among old keyframes.

        Only keyframes beyond the gate's travel bound (:meth:`_trusted`) are searched: nearer
        ones are the gate's. The best descriptor match is verified by a correlative search
        around the descriptor's hypothesis (same place, its yaw), ICP and the usual checks,
        must correct the estimate by less than ``window_base + place_max_drift · travel``,
        and then waits in the consistency pool for a group. Returns the largest correction
        (m) of the closures added, 0 when none was.
        """
        cfg = self.config.loop_closure
        desc = self._places.describe(self._candidate_points(j, cfg.place_map_keyframes))
        for h in self._pool.expire(float(self._odometer[j])):
            self._rejected += 1
            self._mark(h.source, {(h.keyframe, h.candidate)}, "rejected", "no_group")
        self._drop_stale()
        if not searching:
            self._places.add(j, desc)
            return 0.0
        last = j - cfg.min_separation
        eligible = np.zeros(j + 1, dtype=bool)
        if last >= self._base:
            eligible[self._base : last + 1] = self._has_scan[self._base : last + 1]
            eligible &= ~self._trusted(j)
        matches = self._places.query(desc, eligible, cfg.place_candidates,
                                     cfg.place_max_distance) if np.any(eligible) else []
        self._places.add(j, desc)
        if not matches:
            return 0.0
        return self._verify_place(j, points, matches[0].keyframe, matches[0].yaw,
                                  matches[0].distance)

    def _verify_place(self, j: int, points: FloatArray, c: int, yaw: float,
                      distance: float) -> float:
        """Geometric check of a descriptor match ``c`` → ``j``; pool it; add a released group."""
        cfg = self.config.loop_closure
        hypothesis = np.array([0.0, 0.0, yaw])
        found = correlative_match(points, self._candidate_points(c, cfg.window_map_keyframes),
                                  hypothesis, window_xy=cfg.place_window,
                                  window_theta=cfg.place_window_theta)
        predicted = between(self._kf_poses[c], self._kf_poses[j])
        if found.score < cfg.window_min_score:
            return 0.0  # no overlap worth an ICP: the descriptor was wrong (not logged)
        result = self._matcher.match(points, self._candidate_map(c, cfg.window_map_keyframes),
                                     found.pose)
        verdict = self._detector.verify(result, found.pose)
        step = between(found.pose, result.delta)
        shift = between(predicted, result.delta)
        correction = math.hypot(shift[0], shift[1])
        travel = float(self._travel_to(j)[c])
        if verdict.accepted and (math.hypot(step[0], step[1]) > cfg.place_window
                                 or abs(step[2]) > cfg.place_window_theta):
            verdict = Verdict(False, "window", verdict.correction)  # ICP left the window
        elif verdict.accepted and correction > cfg.window_base + cfg.place_max_drift * travel:
            verdict = Verdict(False, "drift", verdict.correction)
        elif verdict.accepted and abs(shift[2]) > self._place_heading_bound(c):
            verdict = Verdict(False, "heading", verdict.correction)  # a symmetric place
        kind = ambiguity_verdict(found, cfg.place_max_ambiguity, cfg.axial_closures)
        if verdict.accepted and kind == "ambiguous":
            verdict = Verdict(False, "ambiguous", verdict.correction)  # a corridor's next door
        if not verdict.accepted:
            self._rejected += 1
            self._log_closure(j, c, "place", "rejected", verdict.reason, correction, distance,
                              delta=result.delta, ambiguity=found.ambiguity,
                              heading_correction=shift[2])
            return 0.0
        cov, axis = self._axial_cov(self._closure_cov(result.covariance), found, result.delta,
                                    c, kind == "axial")
        self._log_closure(j, c, "place", "pending", "ok", correction, distance,
                          delta=result.delta, ambiguity=found.ambiguity, covariance=cov,
                          heading_correction=shift[2], axial=(found, axis))
        return self._pool_closure(
            ClosureHypothesis(j, c, result.delta, cov, float(self._odometer[j]), "place",
                              distance), correction)

    def _place_heading_bound(self, c: int) -> float:
        """Largest heading correction a place closure to keyframe ``c`` may make, rad.

        ``place_heading_sigmas · (σθ_j + σθ_c)`` from the marginals of the current keyframe and
        of ``c`` (their sum bounds the std of the relative heading whatever their
        correlation), at least ``place_heading_floor``. Measured on the Infinite Corridor:
        right place closures turn the estimate by ≤ 2.1 of these σ, with the odometry's
        drift doubled too; the wrong ones an 8 m laser let through turn it by π/2 or π
        (≥ 12 σ).
        """
        cfg = self.config.loop_closure
        if cfg.place_heading_sigmas <= 0.0:
            return math.inf
        try:
            sigma_c = heading_std(self._graph.marginal_covariance(c))
        except SlamError:
            return math.inf
        return max(cfg.place_heading_floor,
                   cfg.place_heading_sigmas * (heading_std(self._kf_cov) + sigma_c))

    def _drop_stale(self) -> None:
        """Empty the pool if the graph was restarted under it (its keyframes left the graph)."""
        if any(min(h.candidate, h.keyframe) < self._base for h in self._pool.pool):
            for h in self._pool.clear():
                self._rejected += 0 if h.committed else 1
                self._mark(h.source, {(h.keyframe, h.candidate)}, "rejected", "restart")

    def _pool_closure(self, hypothesis: ClosureHypothesis, correction: float) -> float:
        """Put a verified closure in the consistency pool; add the group it completes, if any."""
        self._drop_stale()
        group, rejected = self._pool.add(hypothesis, self._kf_poses, self._odometer)
        for h in rejected:
            self._rejected += 1
            self._mark(h.source, {(h.keyframe, h.candidate)}, "rejected", "inconsistent")
        if not group:
            return 0.0
        return self._add_group(group, group[-1].keyframe, correction)

    def _add_group(self, group: list[ClosureHypothesis], j: int, correction: float) -> float:
        """Add mutually confirmed closures (Gaussian factors); returns the correction or 0."""
        for h in group:
            # Gaussian, not robust: after a long drift a true closure's residual is many σ.
            self._graph.add_between(h.candidate, h.keyframe, h.delta,
                                    h.covariance + 1e-12 * np.eye(3), kind="loop")
        try:
            self._graph.update(extra_iterations=2)
        except SlamError:
            self._rejected += len(group)
            for h in group:
                self._mark(h.source, {(h.keyframe, h.candidate)}, "rejected", "optimizer")
            if self._graph.broken:
                self._restart_at(j)
            return 0.0
        self._loops += len(group)
        self._links.extend((h.candidate, h.keyframe, 0.0) for h in group)
        for h in group:
            self._mark(h.source, {(h.keyframe, h.candidate)}, "accepted", "ok")
        self._window.closed()
        return max(correction, self.config.pose_graph.refresh_threshold * 2)

    def _mark(self, source: str, keys: set[tuple[int, int]], outcome: str, reason: str) -> None:
        """Set the outcome of the pending logged ``source`` matches ``(keyframe, candidate)``."""
        for rec in self._closure_log:
            if (rec["source"] == source and rec["outcome"] == "pending"
                    and (rec["keyframe"], rec["candidate"]) in keys):
                rec["outcome"], rec["reason"] = outcome, reason

    # Shared with the gated and window searches of ClosureSearch.

    def _log_closure(self, j: int, c: int, source: str, outcome: str, reason: str,
                     correction: float, score: float | None = None,
                     delta: Pose | None = None, ambiguity: float | None = None,
                     covariance: FloatArray | None = None, row: int | None = None,
                     fitness: float | None = None, nis: float | None = None,
                     heading_correction: float | None = None,
                     axial: tuple[CorrelativeResult, FloatArray | None] | None = None,
                     ) -> None:
        rec: dict[str, object] = {"keyframe": j, "candidate": c,
                                  "row": self._keyframes[j].row if row is None else row,
                                  "candidate_row": self._keyframes[c].row, "source": source,
                                  "outcome": outcome, "reason": reason,
                                  "correction_m": round(float(correction), 4)}
        if delta is not None:
            rec["delta"] = [round(float(v), 5) for v in delta]
        if covariance is not None:
            rec["covariance"] = [[float(v) for v in r] for r in np.asarray(covariance)]
        if score is not None:
            rec["score"] = round(float(score), 4)
        if ambiguity is not None:
            rec["ambiguity"] = round(float(ambiguity), 4)
        if fitness is not None:
            rec["fitness"] = round(float(fitness), 4)
        if nis is not None:
            rec["nis"] = round(float(nis), 4)
        if heading_correction is not None:
            rec["heading_correction_rad"] = round(float(heading_correction), 5)
        if axial is not None and axial[1] is not None:
            found, axis = axial
            rec["axis"] = [round(float(v), 4) for v in axis]
            rec["axial_extent_m"] = round(max(float(found.axis_extent), RIVAL_SEPARATION), 3)
            rec["lateral_ambiguity"] = round(float(found.lateral_ambiguity), 4)
        self._closure_log.append(rec)

    def _closure_cov(self, covariance: FloatArray) -> FloatArray:
        """A closure match's covariance: the matcher's × ``loop_closure.covariance_scale``.

        Scans of one place taken minutes apart from other viewpoints disagree more than
        consecutive scans: the matcher's covariance, calibrated on consecutive pairs, is
        over-confident for them (``benchmarks/nees.py``).
        """
        return self.config.loop_closure.covariance_scale * np.asarray(covariance)

    def _axial_cov(self, cov: FloatArray, found: CorrelativeResult, delta: Pose, c: int,
                   axial: bool) -> tuple[FloatArray, FloatArray | None]:
        """An axial match's covariance widened along its axis, and the axis (world frame).

        The widening is ``axial_sigma`` (large): the match does not tell where along the axis
        the keyframe is — the ridge may reach beyond the window, and a closure weighted by the
        ridge's extent still pulls the estimate towards the wrong door. A unique match is
        returned unchanged, with no axis.
        """
        if not axial or found.axis is None:
            return cov, None
        widened, _ = widen_along_axis(cov, found.axis, self.config.loop_closure.axial_sigma,
                                      delta)
        return widened, rotate_vectors(float(self._kf_poses[c][2]), found.axis)[0]

    def _trusted(self, j: int) -> FloatArray:
        """``(j+1,) bool``: keyframes close enough to ``j`` in travel for a local search.

        A keyframe whose drift bound (``window_base + window_drift · travel``) exceeds
        ``gate_window_max`` (at most ``window_max``) may be metres from where the estimate
        puts it; a match found by ICP near the estimate (a corridor's next door) would lock
        that drift in. Such keyframes are left to the window search, which searches the whole
        bound and wants a second, agreeing match. The odometer gives an upper
        bound of the travel; the graph search runs only when that bound is not enough.
        """
        cfg = self.config.loop_closure
        n = j + 1
        if not cfg.window_search:
            return np.ones(n, dtype=bool)
        limit = ((min(cfg.gate_window_max, cfg.window_max) - cfg.window_base)
                 / max(cfg.window_drift, 1e-12))
        odometer = self._odometer[:n]
        if odometer[j] - odometer[0] <= limit:
            return np.ones(n, dtype=bool)
        return self._travel_to(j) <= limit

    def _travel_to(self, j: int) -> FloatArray:
        """``(j+1,)`` shortest travel (m) from each keyframe to ``j`` through the graph.

        Odometry links weigh the distance driven, loop closures and re-use links nothing:
        the drift between two keyframes is bounded by the travel that separates them.
        Unconnected keyframes (before a graph restart) are ``inf`` away.
        """
        if self._travel_cache is not None and self._travel_cache[0] == j:
            return self._travel_cache[1]
        travel = graph_travel(self._links, j)
        self._travel_cache = (j, travel)
        return travel
